"""The board's markers found, at their true corners, in sharp and motion-blurred phone
photos (pile_drake.vision.marker_detection, marker_corners_refine, motion_deblur)."""

import cv2
import numpy as np
import pytest

from pile_drake.vision.marker_corners_refine import black_growth, fit_edges, marker_bits
from pile_drake.vision.marker_detection import MIN_BLUR, find_markers
from pile_drake.vision.marker_layout import MarkerLayout
from pile_drake.vision.motion_deblur import line_kernel, measure_blur, wiener_deblur
from pile_drake.vision.phone_photo import render_phone_photo
from pile_drake.vision.phone_photo_scene import CarrotPile, MarkerSetup, PhoneCamera, PhoneScene

pytest.importorskip("skimage")  # the `test` extra: the renderer's table and grain are real photos

LAYOUT = MarkerLayout()
EMPTY = CarrotPile(n_carrots=0)  # the markers are what matters; an empty board renders faster
# Measured over blur angles 0-135 degrees and three seeds at 1280 x 960: sharp photos
# <= 0.26 px, 7 px of blur <= 0.34 px (ArUco's own: 0.5-0.7 px and 2-4 px)
SHARP_BOUND_PX, BLURRED_BOUND_PX = 0.35, 0.5


def corner_errors(photo, found) -> dict[int, float]:
    """Per marker found, the largest distance (px) of its corners from the true ones."""
    return {
        i: float(np.linalg.norm(c - photo.project(photo.marker_corners[i]), axis=1).max()) for i, c in found.items()
    }


@pytest.fixture(scope="module")
def sharp():
    return render_phone_photo(PhoneScene(carrots=EMPTY))


@pytest.fixture(scope="module")
def shaken():
    """The phone moved 7 px up the frame while the shutter was open: ArUco alone reads
    only the two near markers."""
    return render_phone_photo(PhoneScene(carrots=EMPTY, camera=PhoneCamera(motion_blur_px=7.0, motion_blur_deg=90)))


@pytest.fixture(scope="module")
def shaken_hand():
    """Shaken along a diagonal, with a hand over marker 0."""
    scene = PhoneScene(
        carrots=EMPTY,
        markers=MarkerSetup(hidden_markers=[0]),
        camera=PhoneCamera(motion_blur_px=7.0, motion_blur_deg=135),
        seed=3,
    )
    return render_phone_photo(scene)


def test_a_sharp_photos_corners_are_a_third_of_a_pixel_from_the_truth(sharp):
    found = find_markers(sharp.rgb)
    assert sorted(found) == [0, 1, 2, 3]
    assert max(corner_errors(sharp, found).values()) < SHARP_BOUND_PX


def test_a_shaken_photo_shows_all_four_markers_at_their_corners(shaken):
    found = find_markers(shaken.rgb)
    assert sorted(found) == [0, 1, 2, 3]
    assert max(corner_errors(shaken, found).values()) < BLURRED_BOUND_PX


def test_undoing_the_blur_invents_no_hidden_marker(shaken_hand):
    found = find_markers(shaken_hand.rgb)
    assert sorted(found) == [1, 2, 3]
    assert max(corner_errors(shaken_hand, found).values()) < BLURRED_BOUND_PX


def test_a_marker_seen_twice_is_an_error(sharp):
    corners = sharp.project(sharp.marker_corners[3])
    (x0, y0), (x1, y1) = np.floor(corners.min(axis=0)).astype(int) - 12, np.ceil(corners.max(axis=0)).astype(int) + 12
    photo = sharp.rgb.copy()
    # a second print of marker 3 laid on the middle of the board
    h, w = y1 - y0, x1 - x0
    cy, cx = photo.shape[0] // 2, photo.shape[1] // 2
    photo[cy : cy + h, cx : cx + w] = sharp.rgb[y0:y1, x0:x1]
    with pytest.raises(ValueError, match="marker 3 is seen twice"):
        find_markers(photo)


def drawn_marker(marker_id=2, cell=20, length=0.0, angle_deg=0.0):
    """(uint8 sRGB grey, corners) of a marker drawn upright with a 3-cell white margin,
    printed black 0.03 and white 0.85 in linear light, blurred there by a line kernel."""
    side = 6 * cell
    image = cv2.aruco.generateImageMarker(LAYOUT.aruco_dictionary(), marker_id, side, borderBits=1)
    image = cv2.copyMakeBorder(image, 3 * cell, 3 * cell, 3 * cell, 3 * cell, cv2.BORDER_CONSTANT, value=255)
    light = np.where(image > 127, 0.85, 0.03).astype(np.float32)
    if length > 0:
        light = cv2.filter2D(light, -1, line_kernel(length, np.radians(angle_deg)), borderType=cv2.BORDER_REPLICATE)
    srgb = np.where(light <= 0.0031308, 12.92 * light, 1.055 * light ** (1 / 2.4) - 0.055)
    a, b = 3 * cell - 0.5, 3 * cell + side - 0.5  # the black square's edges, between pixels
    return np.round(255 * srgb).astype(np.uint8), np.array([[a, a], [b, a], [b, b], [a, b]])


@pytest.mark.parametrize("length, angle_deg", [(6.0, 30.0), (9.0, 120.0)])
def test_the_blur_is_measured_on_a_found_marker(length, angle_deg):
    gray, corners = drawn_marker(length=length, angle_deg=angle_deg)
    measured, angle = measure_blur(gray, {2: corners}, LAYOUT.aruco_dictionary())
    assert measured == pytest.approx(length, abs=0.6)
    assert abs((np.degrees(angle) - angle_deg + 90) % 180 - 90) < 6


def test_a_sharp_marker_shows_no_blur_to_undo():
    gray, corners = drawn_marker()
    assert measure_blur(gray, {2: corners}, LAYOUT.aruco_dictionary())[0] < MIN_BLUR


def test_undoing_the_blur_gives_the_cells_their_contrast_back():
    gray, corners = drawn_marker(cell=8, length=8.0, angle_deg=90.0)
    detector = cv2.aruco.ArucoDetector(LAYOUT.aruco_dictionary())

    def ids(image):
        found = detector.detectMarkers(image)[1]
        return [] if found is None else found.ravel().tolist()

    assert ids(gray) == []  # a blur as long as a cell: unreadable
    assert ids(wiener_deblur(gray, 8.0, np.radians(90.0))) == [2]


def test_edges_blurred_in_linear_light_cross_half_way_at_the_true_corners():
    gray, corners = drawn_marker(length=7.0, angle_deg=60.0)
    edges = fit_edges(
        gray, corners + [[1.5, -1.0], [-0.5, 1.2], [1.0, 0.8], [-1.3, -0.4]], marker_bits(LAYOUT.aruco_dictionary(), 2)
    )
    assert np.abs(edges.corners() - corners).max() < 0.1
    assert abs(black_growth([edges])) < 0.1  # nothing grew the black: no correction


def test_a_drawing_blurred_after_its_srgb_encoding_grows_black_and_is_corrected():
    gray, corners = drawn_marker()
    blurred = cv2.GaussianBlur(gray, (0, 0), 1.5)  # on the sRGB values, as a naive resampler does
    edges = fit_edges(blurred, corners, marker_bits(LAYOUT.aruco_dictionary(), 2))
    grown = np.abs(edges.corners() - corners).max()
    growth = black_growth([edges])
    assert grown > 0.4 and growth > 0.4  # the linear-light half-way point lies in the white
    assert np.abs(edges.corners(growth) - corners).max() < 0.15

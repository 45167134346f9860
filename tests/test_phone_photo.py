"""Phone photos of the cutting board (pile_drake.vision.phone_photo): what a photo shows
lies where its truth says (the markers found by ArUco, their edges measured in linear
light, the carrots), the truth is self-consistent, and the scene's options change the
photo as a phone's would."""

import dataclasses

import cv2
import numpy as np
import pytest

from pile_drake.pile.board import Board
from pile_drake.pile.shapes import polygon_area
from pile_drake.vision.marker_detection import find_markers
from pile_drake.vision.phone_photo import render_phone_photo
from pile_drake.vision.phone_photo_isp import lens_map
from pile_drake.vision.phone_photo_looks import srgb_to_linear
from pile_drake.vision.phone_photo_scene import CarrotPile, Light, MarkerSetup, PhoneCamera, PhoneScene
from pile_drake.vision.photo import carrot_mask

pytest.importorskip("skimage")  # the `test` extra: the table and grain are real photos

SHARP = PhoneCamera(noise=0.0, sharpen=0.0, jpeg_quality=None)  # un-noised, lossless: geometry is measurable
SMALL = PhoneCamera(image_size=(320, 240))
FEW = CarrotPile(n_carrots=30)  # the small photos' pile: the same code, less of it


@pytest.fixture(scope="module")
def sharp():
    """The default scene (pale board 3 cm thick on the printed sheet), photographed sharp."""
    return render_phone_photo(PhoneScene(camera=SHARP))


@pytest.fixture(scope="module")
def turned():
    """An empty walnut board; the sheet laid a quarter turn round, marker 1 glued back
    turned, marker 2 under a hand; the phone turned a little since it was calibrated."""
    markers = MarkerSetup(sheet_turn_deg=90, turned_markers={1: 90}, hidden_markers=[2])
    camera = dataclasses.replace(SHARP, moved_deg=(2.0, -1.5))
    return render_phone_photo(PhoneScene(wood="dark", carrots=CarrotPile(n_carrots=0), markers=markers, camera=camera))


@pytest.fixture(scope="module")
def small():
    return render_phone_photo(PhoneScene(camera=SMALL, carrots=FEW))


def linear_grey(rgb):
    return srgb_to_linear(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)).astype(np.float32)


def edge_offsets_px(photo, corners_B):
    """Signed distance (px, + outwards) from where ``project`` puts each edge midpoint of
    a marker (4, 3) to where the photo's black-to-white step crosses half way, in linear
    light (where a blurred step's half-way point is the edge itself)."""
    image = linear_grey(photo.rgb)
    centre = corners_B.mean(axis=0)
    out = []
    for k in range(4):
        mid = 0.5 * (corners_B[k] + corners_B[(k + 1) % 4])
        normal = (mid - centre) / np.linalg.norm(mid - centre)
        t = np.linspace(-0.006, 0.006, 601)  # inside the black border to inside the white margin (m)
        uv = photo.project(mid + t[:, None] * normal).astype(np.float32)
        values = cv2.remap(image, uv[:, :1], uv[:, 1:], cv2.INTER_CUBIC).ravel()
        half = 0.5 * (np.median(values[:100]) + np.median(values[-100:]))
        i = int(np.argmax(values > half))
        t_cross = t[i - 1] + (half - values[i - 1]) / (values[i] - values[i - 1]) * (t[1] - t[0])
        uv_cross, uv_mid = photo.project(np.array([mid + t_cross * normal, mid]))
        out.append(np.sign(t_cross) * np.linalg.norm(uv_cross - uv_mid))
    return np.array(out)


def test_the_same_scene_gives_the_same_photo_bit_for_bit(small):
    again = render_phone_photo(PhoneScene(camera=SMALL, carrots=FEW))
    assert np.array_equal(again.rgb, small.rgb) and again.jpeg_bytes == small.jpeg_bytes
    other = render_phone_photo(PhoneScene(camera=SMALL, carrots=FEW, seed=1))
    assert np.abs(other.rgb.astype(int) - small.rgb).mean() > 1.0


def test_jpeg_bytes_decode_to_the_photo(small):
    assert small.jpeg_bytes[:2] == b"\xff\xd8"
    decoded = cv2.cvtColor(cv2.imdecode(np.frombuffer(small.jpeg_bytes, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    assert np.array_equal(decoded, small.rgb)


def test_the_lens_map_agrees_with_opencv_projection():
    """The renderer draws a point where the undistorted pinhole puts it and the lens map
    carries it to the photo: there it must be where cv2.projectPoints says."""
    camera = PhoneCamera(distortion=(-0.12, 0.03, 0.001, -0.0005, 0.002))
    K, distortion = camera.camera_matrix, np.array(camera.distortion)
    map_x, map_y = lens_map(K, distortion, camera.image_size)
    rng = np.random.default_rng(0)
    rays = np.column_stack([rng.uniform(-0.7, 0.7, 3000), rng.uniform(-0.52, 0.52, 3000), np.ones(3000)])
    uv = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), K, distortion)[0].reshape(-1, 2)
    inside = (uv[:, 0] > 0) & (uv[:, 0] < 1279) & (uv[:, 1] > 0) & (uv[:, 1] < 959)
    uv, rays = uv[inside], rays[inside]
    pinhole = rays @ K.T
    pinhole = pinhole[:, :2] / pinhole[:, 2:]
    (c, r), (fc, fr) = np.floor(uv.T).astype(int), uv.T - np.floor(uv.T)

    def bilinear(m):
        return (
            m[r, c] * (1 - fc) * (1 - fr)
            + m[r, c + 1] * fc * (1 - fr)
            + m[r + 1, c] * (1 - fc) * fr
            + m[r + 1, c + 1] * fc * fr
        )

    err = np.hypot(bilinear(map_x) - pinhole[:, 0], bilinear(map_y) - pinhole[:, 1])
    assert len(err) > 2000 and err.max() < 0.01
    assert np.abs(pinhole - uv).max() > 20  # the lens distorts: the check is not of an identity


def test_marker_edges_lie_where_project_puts_them_on_the_sheet_under_a_thick_board(sharp):
    assert sharp.marker_plane_height == -0.03
    for marker_id, corners in sharp.marker_corners.items():
        assert np.all(corners[:, 2] == -0.03)
        assert np.abs(edge_offsets_px(sharp, corners)).max() < 0.1, marker_id
    # the sheet's plane, not the board's top: at z = 0 the markers would be pixels away
    on_top = sharp.project(sharp.marker_corners[0] + [0.0, 0.0, 0.03])
    assert np.linalg.norm(on_top - sharp.project(sharp.marker_corners[0]), axis=1).min() > 5


def test_aruco_finds_every_marker_at_its_true_corners(sharp):
    found = find_markers(sharp.rgb)
    assert sorted(found) == [0, 1, 2, 3]
    for marker_id, corners in found.items():
        truth = sharp.project(sharp.marker_corners[marker_id])
        # ArUco's sub-pixel corners sit a little inside a square seen through the sRGB
        # curve (~0.3 px even in an ideal synthetic photo); the centre carries no such bias
        assert np.linalg.norm(corners - truth, axis=1).max() < 0.8
        assert np.linalg.norm(corners.mean(axis=0) - truth.mean(axis=0)) < 0.15
    # far-left is marker 0 (up and left in the photo), near-right marker 2
    assert found[0].mean(axis=0)[1] < found[2].mean(axis=0)[1] and found[0].mean(axis=0)[0] < found[2].mean(axis=0)[0]


def test_a_turned_sheet_moves_marker_0_to_another_corner(sharp, turned):
    found = find_markers(turned.rgb)
    moved = turned.marker_corners[0].mean(axis=0)
    assert np.allclose(moved[:2], [-0.31, -0.31])  # a quarter turn counterclockwise: far-left to near-left
    assert np.linalg.norm(found[0].mean(axis=0) - turned.project(turned.marker_corners[0]).mean(axis=0)) < 0.15
    assert np.linalg.norm(found[0].mean(axis=0) - sharp.project(sharp.marker_corners[0]).mean(axis=0)) > 100


def test_a_marker_glued_back_turned_shows_its_corners_turned(turned):
    found = find_markers(turned.rgb)
    truth = turned.project(turned.marker_corners[1])
    assert np.linalg.norm(found[1] - truth, axis=1).max() < 0.8
    # ArUco reports its corners in the marker's own order: turned, they are not the
    # square's top-left first
    unturned = turned.project(turned.marker_corners[1][[3, 0, 1, 2]])
    assert np.linalg.norm(found[1] - unturned, axis=1).min() > 20


def test_a_moved_phone_sees_the_markers_where_its_new_pose_puts_them(turned):
    found = find_markers(turned.rgb)
    for marker_id in found:
        now = turned.project(turned.marker_corners[marker_id])
        rvec = cv2.Rodrigues(turned.X_CB_before_move[:3, :3])[0]
        before = cv2.projectPoints(
            turned.marker_corners[marker_id],
            rvec,
            turned.X_CB_before_move[:3, 3],
            turned.camera_matrix,
            turned.distortion,
        )[0].reshape(-1, 2)
        assert np.linalg.norm(found[marker_id].mean(axis=0) - now.mean(axis=0)) < 0.15
        assert np.linalg.norm(now - before, axis=1).min() > 20  # the calibration's pose is stale by that much


def test_a_hidden_marker_is_not_detected(turned):
    found = find_markers(turned.rgb)
    assert sorted(found) == [0, 1, 3]


def test_the_true_pile_image_holds_the_footprints_area(sharp):
    assert len(sharp.carrot_polygons) == 90 == len(sharp.carrot_heights)
    assert np.all(np.abs(sharp.carrot_heights / 0.015 - 1) <= 0.15)
    area = sum(polygon_area(p) for p in sharp.carrot_polygons)
    image = sharp.pile_image(32)
    assert image.shape == (32, 32) and image.max() <= 1.0
    assert image.sum() * Board().pixel_size(32) ** 2 == pytest.approx(area, rel=1e-3)


def test_carrots_are_in_the_photo_where_the_truth_puts_them(sharp):
    tops = np.array([[*p.mean(axis=0), h] for p, h in zip(sharp.carrot_polygons, sharp.carrot_heights)])
    u, v = np.round(sharp.project(tops)).astype(int).T
    hsv = cv2.cvtColor(sharp.rgb, cv2.COLOR_RGB2HSV)[v, u]
    orange = (hsv[:, 0] * 2 >= 5) & (hsv[:, 0] * 2 <= 45) & (hsv[:, 1] > 0.5 * 255)
    assert orange.mean() > 0.9
    board_points = sharp.board_top_pixels(np.array([[0.2, -0.2], [-0.2, -0.2]]))
    hsv_board = cv2.cvtColor(sharp.rgb, cv2.COLOR_RGB2HSV)[*np.round(board_points[:, ::-1].T).astype(int)]
    assert np.all(hsv_board[:, 1] < 0.45 * 255)  # the bare board there is pale wood, not carrot


def test_the_empty_board_has_no_orange(sharp, turned):
    assert turned.carrot_polygons == [] and turned.pile_image(32).sum() == 0
    assert carrot_mask(turned.rgb).sum() == 0
    assert carrot_mask(sharp.rgb).sum() > 5000  # the same threshold sees a pile


def board_hsv(photo):
    """HSV (0..1) of the photo at board-top points at least 3 cm from every carrot."""
    g = np.linspace(-0.22, 0.22, 23)
    xy = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    centres = np.array([p.mean(axis=0) for p in photo.carrot_polygons]).reshape(-1, 2)
    if len(centres):
        xy = xy[np.min(np.linalg.norm(xy[:, None] - centres[None], axis=-1), axis=1) > 0.03]
    u, v = np.round(photo.board_top_pixels(xy)).astype(int).T
    hsv = cv2.cvtColor(photo.rgb, cv2.COLOR_RGB2HSV)[v, u].astype(float)
    return hsv / [180.0, 255.0, 255.0]


def test_dark_wood_is_darker_and_more_saturated_than_pale(sharp, turned):
    pale, dark = board_hsv(sharp), board_hsv(turned)
    assert len(pale) > 100 and len(dark) > 400
    assert 0.2 < np.median(pale[:, 1]) < 0.4 and np.median(pale[:, 2]) > 0.7
    assert np.median(dark[:, 2]) < 0.5 * np.median(pale[:, 2])
    assert np.median(dark[:, 1]) > np.median(pale[:, 1]) + 0.25
    # walnut's dark grain: saturated where it is darkest (a pale board's never is)
    darkest = dark[:, 2] < np.percentile(dark[:, 2], 10)
    assert np.median(dark[darkest, 1]) > 0.68 > np.percentile(pale[:, 1], 99)


def test_exposure_scales_linear_light():
    lossless = dataclasses.replace(SMALL, noise=0.0, sharpen=0.0, jpeg_quality=None)
    full = render_phone_photo(PhoneScene(camera=lossless, carrots=FEW))
    half = render_phone_photo(PhoneScene(camera=lossless, carrots=FEW, light=Light(exposure=0.5)))
    a, b = srgb_to_linear(full.rgb), srgb_to_linear(half.rgb)
    unclipped = (a > 0.05) & (a < 0.95)
    assert unclipped.mean() > 0.5
    assert np.median(b[unclipped] / a[unclipped]) == pytest.approx(0.5, abs=0.01)
    assert np.abs(b - 0.5 * a)[unclipped].max() < 0.01  # 8-bit steps only


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: PhoneScene(wood="oak"), "PhoneScene.wood"),
        (lambda: PhoneScene(table="marble"), "PhoneScene.table"),
        (lambda: MarkerSetup(sheet_turn_deg=45), "sheet_turn_deg"),
        (lambda: MarkerSetup(turned_markers={7: 90}), "turned_markers"),
        (lambda: MarkerSetup(hidden_markers=[9]), "hidden_markers"),
        (lambda: MarkerSetup(placement="taped"), "placement"),
        (lambda: PhoneCamera(image_size=(1280,)), "image_size"),
        (lambda: PhoneCamera(distortion=(0.1, 0.0)), "distortion"),
        (lambda: PhoneCamera(jpeg_quality=0), "jpeg_quality"),
        (lambda: PhoneCamera(tilt_deg=80.0), "tilt_deg"),
        (lambda: Light(white_balance="sunset"), "white_balance"),
        (lambda: CarrotPile(n_carrots=-1), "n_carrots"),
        (lambda: PhoneScene(board_thickness=-0.01), "board_thickness"),
    ],
)
def test_a_bad_scene_is_a_one_line_value_error(make, words):
    with pytest.raises(ValueError, match=words) as err:
        make()
    assert "\n" not in str(err.value)

"""Phone photos of the ChArUco sheet (pile_drake.vision.phone_photo_charuco): the corners
are found where the truth puts them, and the intrinsics calibrated from eight views are
those of the phone that took the board's photos, out to where the board's markers lie."""

import cv2
import numpy as np
import pytest

from pile_drake.vision.charuco import CharucoSpec, calibrate_intrinsics, detect_charuco
from pile_drake.vision.phone_photo_charuco import (
    CHARUCO_VIEWS,
    TABLE_TILT_DEG,
    board_pose,
    paper_corners,
    render_charuco_photo,
    table_pose,
)
from pile_drake.vision.phone_photo_scene import PhoneCamera, PhoneScene, camera_poses, scene_marker_corners

pytest.importorskip("skimage")  # the `test` extra: the table is a real photo

SPEC = CharucoSpec()
CAMERA = PhoneCamera()  # the board photos' phone: 1280 x 960, barrel lens, noise, sharpening, JPEG 90
EXACT = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-14)


@pytest.fixture(scope="module")
def photos():
    return [render_charuco_photo(CAMERA, SPEC, view) for view in range(8)]


def test_the_detector_finds_most_corners_within_half_a_pixel_of_the_truth(photos):
    for view, photo in enumerate(photos):
        corners, ids = detect_charuco(photo.rgb, SPEC)
        truth = dict(zip(photo.ids.tolist(), photo.corners))
        assert set(ids.tolist()) <= set(truth), f"view {view}: a corner found that is not in the image"
        assert len(ids) >= 0.9 * len(truth), f"view {view}: {len(ids)} of {len(truth)} corners found"
        errors = np.linalg.norm(corners - np.array([truth[i] for i in ids.tolist()]), axis=1)
        # a small steep board in a corner of the barrel lens bends its squares: a corner or two ~0.5 px off
        assert np.mean(errors < 0.5) >= 0.95 and errors.max() < 1.0, f"view {view}: {np.sort(errors)[-3:]} px"
        assert errors.mean() < 0.15, f"view {view}: {errors.mean():.3f} px on average"


def test_the_views_reach_every_corner_of_the_image(photos):
    """Distortion is measured where it is large: some chessboard corner near each image corner."""
    w, h = CAMERA.image_size
    seen = np.vstack([p.corners for p in photos])
    for corner in ([0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]):
        assert np.linalg.norm(seen - corner, axis=1).min() < 0.2 * w, f"no corner near image corner {corner}"


def test_eight_views_calibrate_the_phone_that_photographs_the_board(photos):
    intrinsics, reports = calibrate_intrinsics([p.rgb for p in photos], SPEC)
    assert all(r.used for r in reports)
    K, D = CAMERA.camera_matrix, np.asarray(CAMERA.distortion)
    assert abs(intrinsics.camera_matrix[0, 0] / K[0, 0] - 1) < 0.01
    assert abs(intrinsics.camera_matrix[1, 1] / K[1, 1] - 1) < 0.01
    # the board photo's marker corners, where the true lens puts them, undistorted by each
    # camera onto its own pinhole image: what the board's calibration reads them as
    scene = PhoneScene(camera=CAMERA)
    X_CB, _ = camera_poses(scene)
    z = scene.marker_plane_height
    corners = np.vstack([np.column_stack([c, np.full(4, z)]) for c in scene_marker_corners(scene).values()])
    uv, _ = cv2.projectPoints(corners, cv2.Rodrigues(X_CB[:3, :3])[0], X_CB[:3, 3], K, D)
    true = cv2.undistortPoints(uv, K, D, None, None, K, EXACT).reshape(-1, 2)
    Kc, Dc = intrinsics.camera_matrix, intrinsics.distortion
    measured = cv2.undistortPoints(uv, Kc, Dc, None, None, Kc, EXACT).reshape(-1, 2)
    assert np.linalg.norm(measured - true, axis=1).max() < 0.5
    # and the lens was measured, not assumed away: without distortion they lie pixels off
    pinhole = cv2.undistortPoints(uv, Kc, np.zeros(5), None, None, Kc).reshape(-1, 2)
    assert np.linalg.norm(pinhole - true, axis=1).max() > 5


def test_the_sheet_lies_on_the_table_or_stands_on_its_edge():
    for view in CHARUCO_VIEWS:
        X_CB = board_pose(CAMERA, SPEC, view)
        X_CT, propped = table_pose(X_CB, SPEC, view)
        paper_z = paper_corners(SPEC, np.linalg.inv(X_CT) @ X_CB)[:, 2]
        assert propped == (view.tilt_deg > TABLE_TILT_DEG)
        assert paper_z.min() > -1e-9 and paper_z.min() < 1e-3  # on the table, never under it
        assert (np.ptp(paper_z) > 0.01) == propped  # a lying sheet is flat on it
        normal = X_CB[:3, 2]  # into the sheet: the printed face looks back at the phone
        assert np.degrees(np.arccos(normal[2])) == pytest.approx(view.tilt_deg, abs=1e-6)


def test_the_same_view_gives_the_same_photo_bit_for_bit():
    small = PhoneCamera(image_size=(320, 240))
    first, again = (render_charuco_photo(small, SPEC, 1) for _ in range(2))
    assert first.jpeg_bytes == again.jpeg_bytes and np.array_equal(first.corners, again.corners)
    other = render_charuco_photo(small, SPEC, 1, seed=1)
    assert other.jpeg_bytes != first.jpeg_bytes and np.array_equal(other.corners, first.corners)


@pytest.mark.parametrize(
    "args, words",
    [
        ((CAMERA, SPEC, len(CHARUCO_VIEWS)), "view must be an integer in"),
        ((CAMERA, SPEC, True), "view must be an integer in"),
        ((CAMERA, SPEC, 0, -1), "seed must be a non-negative integer"),
        (("phone", SPEC, 0), "camera must be a PhoneCamera"),
        ((CAMERA, None, 0), "spec must be a CharucoSpec"),
    ],
)
def test_bad_arguments_are_one_line_value_errors(args, words):
    with pytest.raises(ValueError, match=words) as err:
        render_charuco_photo(*args)
    assert "\n" not in str(err.value)

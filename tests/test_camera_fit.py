"""The camera fitted to the markers (pile_drake.vision.camera_fit, through calibrate): the
three planes of a thick board, the lens estimated where no intrinsics are given, and how
sure the fit says it is."""

import numpy as np
import pytest
from phone_photos import board_error_mm, empty

from pile_drake.vision.calibration import calibrate
from pile_drake.vision.camera_fit import fit_board_camera
from pile_drake.vision.intrinsics import CameraIntrinsics
from pile_drake.vision.marker_layout import MarkerLayout, marker_corners


@pytest.fixture(scope="module")
def board():
    return empty("pale")


def corners_of(photo):
    truth = marker_corners(MarkerLayout())
    xy = np.concatenate([truth[i] for i in range(4)])
    return xy, np.concatenate([photo.project(photo.marker_corners[i]) for i in range(4)])


def test_without_intrinsics_the_markers_measure_focal_length_and_barrel_distortion(board):
    cal = calibrate(board.rgb, marker_height=board.marker_plane_height)
    assert cal.intrinsics_source == "estimated"
    assert abs(cal.camera_matrix[0, 0] / board.camera_matrix[0, 0] - 1) < 0.02
    assert abs(cal.distortion[0] - board.distortion[0]) < 0.02  # k1, the barrel
    mean, worst = board_error_mm(cal, board)
    assert mean < 1.0 and worst < 2.0  # the aims: 2 mm mean, 4 mm max
    assert 0 < cal.board_uncertainty_mm < 2.0 and 0 < cal.focal_std_px < 0.05 * cal.camera_matrix[0, 0]


def test_the_markers_plane_is_not_the_boards_top(board):
    """Calibrated as if the sheet lay on the board's top, a 3 cm board reads 1-2 cm off."""
    right = calibrate(board.rgb, marker_height=board.marker_plane_height)
    wrong = calibrate(board.rgb, marker_height=0.0)
    assert board_error_mm(wrong, board)[1] > 10 * board_error_mm(right, board)[1]
    assert board_error_mm(wrong, board)[0] > 5.0


def test_given_intrinsics_give_the_pose_by_pnp_and_the_best_board(board):
    K = CameraIntrinsics(board.camera_matrix, board.distortion, tuple(board.scene.camera.image_size))
    cal = calibrate(board.rgb, marker_height=board.marker_plane_height, intrinsics=K)
    assert cal.intrinsics_source == "given" and cal.board_pose is not None
    assert board_error_mm(cal, board)[0] < 0.2
    assert board_error_mm(cal, board, z=0.015)[0] < 0.2  # the carrots' top plane as well


def test_exact_corners_fit_exactly_and_noise_is_reported_as_uncertainty(board):
    xy, px = corners_of(board)
    size = tuple(board.scene.camera.image_size)
    exact = fit_board_camera(xy, px, board.marker_plane_height, size, 1.0)
    assert exact.source == "estimated" and exact.fit.rms_px < 0.05
    noisy = fit_board_camera(
        xy, px + np.random.default_rng(0).normal(0, 0.5, px.shape), board.marker_plane_height, size, 2.0
    )
    assert noisy.uncertainty_mm > exact.uncertainty_mm


def test_a_plane_no_camera_took_falls_back_to_its_homography():
    """A picture warped by an arbitrary homography (no pinhole with a centred principal
    point): the plane's own homography is kept, its planes one height step apart."""
    xy, _ = corners_of(empty("pale"))
    H = np.array([[900.0, 150.0, 500.0], [-40.0, -700.0, 380.0], [0.1, 0.6, 1.0]])
    p = np.column_stack([xy, np.ones(len(xy))]) @ H.T
    fit = fit_board_camera(xy, p[:, :2] / p[:, 2:], 0.0, (1024, 768), 1.0)
    assert fit.source in ("homography", "assumed") and fit.fit.rms_px < 1e-4

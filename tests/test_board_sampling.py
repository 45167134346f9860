"""A photo read on the board's planes (pile_drake.vision.board_sampling): each fine sample
shows the photo where the calibration projects its board point, lens included; large
photos are reduced first."""

import numpy as np
import pytest
from phone_photos import empty

from pile_drake.vision.board_sampling import BoardSampler, fine_grid_points
from pile_drake.vision.calibration import calibrate
from pile_drake.vision.intrinsics import CameraIntrinsics


@pytest.fixture(scope="module")
def calibrated():
    board = empty("pale")
    K = CameraIntrinsics(board.camera_matrix, board.distortion, tuple(board.scene.camera.image_size))
    return board, calibrate(board.rgb, marker_height=board.marker_plane_height, intrinsics=K)


def test_fine_grid_points_follow_the_board_convention():
    from pile_drake.pile.board import Board

    pts = fine_grid_points(Board(0.5), 4)
    assert np.allclose(pts[0, 0], [-0.1875, 0.1875]) and np.allclose(pts[3, 3], [0.1875, -0.1875])


def test_each_sample_is_the_photo_at_its_board_point(calibrated):
    board, cal = calibrated
    sampler = BoardSampler(cal, 32, 8, (0.0,))
    assert sampler.scale == 1.0 and sampler.sees_whole_board(*cal.image_size)
    samples = sampler.sample(board.rgb)[0.0]
    pts = fine_grid_points(cal.board, 256).reshape(-1, 2)
    pick = np.random.default_rng(0).choice(len(pts), 50, replace=False)
    uv = board.board_top_pixels(pts[pick])  # where the true camera sees them
    photo = board.rgb[np.round(uv[:, 1]).astype(int), np.round(uv[:, 0]).astype(int)].astype(int)
    got = samples.reshape(-1, 3)[pick].astype(int)
    assert np.median(np.abs(got - photo)) < 12  # the same place of the photo (texture varies per pixel)


def test_a_large_photo_is_reduced_to_about_two_pixels_per_sample(calibrated):
    _, cal = calibrated
    import dataclasses

    H = cal.homography.copy()
    big = dataclasses.replace(cal, homography=np.diag([4.0, 4.0, 1.0]) @ H, image_size=(4096, 3072), distortion=None)
    sampler = BoardSampler(big, 32, 8, (0.0,))
    assert sampler.scale < 0.5 and sampler.reduced_size[0] < 2100
    out = sampler.sample(np.zeros((3072, 4096, 3), np.uint8))
    assert out[0.0].shape == (256, 256, 3)


def test_bad_supersample_is_refused(calibrated):
    with pytest.raises(ValueError, match="supersample"):
        BoardSampler(calibrated[1], 32, 0)

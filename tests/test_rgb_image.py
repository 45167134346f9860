"""The Drake-free colour-threshold and board-homography core."""

import cv2
import numpy as np
import pytest

from pile_drake.pile.board import Board
from pile_drake.vision.photo import PileImageFromRgb, board_to_pixel_homography, carrot_mask, intrinsic_matrix
from pile_drake.vision.raster import PileRasterizer

CARROT, BOARD, RIM, GREY = (242, 115, 13), (237, 224, 199), (140, 102, 64), (150, 150, 155)


def swatch(*colors):
    return np.array([colors], dtype=np.uint8)


def test_mask_keeps_lit_carrot_and_rejects_board_rim_greys_and_dark_sides():
    shaded = tuple(int(0.6 * c) for c in CARROT)
    dark_side = tuple(int(0.2 * c) for c in CARROT)
    m = carrot_mask(swatch(CARROT, shaded, BOARD, RIM, GREY, dark_side, (0, 0, 0)))
    assert m.tolist() == [[1, 1, 0, 0, 0, 0, 0]]
    rgba = np.concatenate([swatch(CARROT, BOARD), np.full((1, 2, 1), 255, np.uint8)], axis=2)
    assert carrot_mask(rgba).tolist() == [[1, 0]]


@pytest.mark.parametrize(
    "bad", [np.zeros((4, 4), np.uint8), np.zeros((4, 4, 3), np.float32), np.zeros((4, 4, 2), np.uint8)]
)
def test_mask_rejects_what_is_not_a_colour_image(bad):
    with pytest.raises(ValueError, match="uint8 colour image"):
        carrot_mask(bad)


def look_at(eye, target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0)):
    """4 x 4 X_CB of a camera at ``eye`` (in B) looking at ``target``."""
    z = np.subtract(target, eye).astype(float)
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    R_BC = np.column_stack([x, np.cross(z, x), z])
    X_BC = np.eye(4)
    X_BC[:3, :3], X_BC[:3, 3] = R_BC, eye
    return np.linalg.inv(X_BC)


def photograph(truth_fine: np.ndarray, board: Board, K, X_CB, size):
    """A synthetic photo: the board's fine carrot mask seen through the camera, carrots
    orange on a pale board (the inverse warp of what the converter does)."""
    fine = truth_fine.shape[0]
    s = board.side / fine
    fine_to_board = np.array([[s, 0, -board.half + 0.5 * s], [0, -s, board.half - 0.5 * s], [0, 0, 1]])
    H = board_to_pixel_homography(K, X_CB) @ fine_to_board
    seen = cv2.warpPerspective(truth_fine.astype(np.float32), H, size, flags=cv2.INTER_LINEAR)
    img = np.where(seen[..., None] > 0.5, np.array(CARROT, np.uint8), np.array(BOARD, np.uint8))
    return img.astype(np.uint8)


@pytest.mark.parametrize("eye", [(0.0, 0.0, 1.0), (0.6, -0.5, 0.8), (-0.3, 0.7, 0.6)])
def test_homography_recovers_the_raster_image_from_any_camera_pose(pile100, eye):
    physics, state = pile100
    board = physics.params.board
    raster = PileRasterizer(physics.shapes, board, 32).render(physics.layout.carrot_poses(state))
    truth_fine = PileRasterizer(physics.shapes, board, 512).render(physics.layout.carrot_poses(state))
    K = intrinsic_matrix(800, 800, 1.0)
    X_CB = look_at(eye)
    photo = photograph(truth_fine, board, K, X_CB, (800, 800))
    to_image = PileImageFromRgb(K, X_CB, board, 32, plane_height=0.0)
    assert to_image.sees_whole_board(800, 800)
    image = to_image(photo)
    assert image.shape == (32, 32) and image.dtype == np.float32
    assert np.abs(image - raster).mean() < 0.03
    assert abs(image.sum() - raster.sum()) < 0.05 * raster.sum()


def test_project_maps_board_centre_to_the_principal_point_straight_down():
    K = intrinsic_matrix(640, 480, 0.8)
    conv = PileImageFromRgb(K, look_at((0.0, 0.0, 1.0)), Board(), 16, plane_height=0.0)
    np.testing.assert_allclose(conv.project(np.zeros(2)), [319.5, 239.5], atol=1e-9)
    # +x of the board is to the right of the image, +y is up (smaller rows)
    right, far = conv.project(np.array([[0.1, 0.0], [0.0, 0.1]]))
    assert right[0] > 319.5 and abs(right[1] - 239.5) < 1e-9
    assert far[1] < 239.5 and abs(far[0] - 319.5) < 1e-9
    assert not PileImageFromRgb(K, look_at((0.0, 0.0, 0.3)), Board(), 16).sees_whole_board(640, 480)


def test_a_board_behind_the_camera_is_not_seen():
    K = intrinsic_matrix(640, 640, 1.0)
    X_CB = look_at((0.0, 0.0, 1.0), target=(0.0, 0.0, 2.0))
    assert not PileImageFromRgb(K, X_CB, Board(), 16).sees_whole_board(640, 640)

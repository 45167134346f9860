import cv2
import numpy as np
import pytest

from pile_drake.pile.board import Board
from pile_drake.task.targets import SHAPES, TargetSet, fill_scale, make_target

BOARD = Board(0.5)


@pytest.mark.parametrize("name", SHAPES)
def test_builtin_shapes_zero_inside_positive_outside(name):
    target = make_target(name, BOARD)
    D = target.distance_map(32)
    mask = target.mask(32)
    assert mask.any() and (~mask).any()
    assert np.all(D[mask] == 0) and np.all(D[~mask] > 0)
    # the board corner is outside every default target
    assert target.distance_at(np.array([0.24, 0.24])) > 0.05


def test_norms_measure_corner_distance():
    target = make_target("square", BOARD)  # [-0.1, 0.1]^2
    pt = np.array([0.16, 0.13])  # off the corner by (0.06, 0.03)
    tol = 2 * BOARD.side / 1000
    assert target.distance_at(pt, 1) == pytest.approx(0.09, abs=tol)
    assert target.distance_at(pt, 2) == pytest.approx(np.hypot(0.06, 0.03), abs=tol)
    assert target.distance_at(pt, np.inf) == pytest.approx(0.06, abs=tol)
    with pytest.raises(ValueError, match="1, 2 or inf"):
        target.distance_map(32, 3)


def test_non_convex_shapes():
    L = make_target("L", BOARD)
    assert L.contains(np.array([-0.1, 0.1])) and L.contains(np.array([0.1, -0.1]))
    assert not L.contains(np.array([0.05, 0.05]))  # the missing quadrant
    ring = make_target("ring", BOARD)
    assert not ring.contains(np.array([0.0, 0.0])) and ring.contains(np.array([0.1, 0.0]))
    assert ring.distance_at(np.array([0.0, 0.0])) == pytest.approx(0.07, abs=1e-3)


def test_unknown_target_name():
    with pytest.raises(ValueError, match="unknown target 'hexagon'.*square"):
        make_target("hexagon", BOARD)


def test_mask_image_file(tmp_path):
    mask = np.zeros((100, 100), np.uint8)
    mask[:50, :50] = 255  # the far-left quarter of the board
    path = tmp_path / "quarter.png"
    cv2.imwrite(str(path), mask)
    target = make_target(str(path), BOARD)
    assert target.name == "quarter"
    assert target.contains(np.array([-0.2, 0.2])) and not target.contains(np.array([0.2, -0.2]))
    m32 = target.mask(32)
    assert m32[:16, :16].all() and not m32[16:, :].any()


def test_mask_errors(tmp_path):
    path = tmp_path / "wide.png"
    cv2.imwrite(str(path), np.full((40, 60), 255, np.uint8))
    with pytest.raises(ValueError, match="60x40 pixels; it must be square"):
        make_target(str(path), BOARD)
    empty = tmp_path / "empty.png"
    cv2.imwrite(str(empty), np.zeros((32, 32), np.uint8))
    with pytest.raises(ValueError, match="no target pixel"):
        make_target(str(empty), BOARD)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        make_target(str(tmp_path / "missing.png"), BOARD)
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not an image")
    with pytest.raises(ValueError, match="not a readable image"):
        make_target(str(junk), BOARD)
    with pytest.raises(ValueError, match="must be square"):
        TargetSet.from_mask(np.ones((10, 12)), BOARD)


@pytest.mark.parametrize("name", ["square", "circle", "L", "ring"])
def test_a_target_sized_to_a_pile_holds_it_at_the_stated_fill(name):
    board = Board()
    scale = fill_scale(name, 0.043, 0.6, board)  # 200 pieces' worth of carrot
    area = TargetSet.shape(name, board, scale).fine_mask.mean() * board.side**2
    assert area == pytest.approx(0.043 / 0.6, rel=0.01)


def test_a_sized_target_must_be_a_shape_and_fit_on_the_board():
    with pytest.raises(ValueError, match="does not fit on the 0.5 m board"):
        fill_scale("square", 0.2, 0.6)
    with pytest.raises(ValueError, match="must be a built-in shape"):
        fill_scale("target.png", 0.02, 0.6)
    with pytest.raises(ValueError, match="target fill must be in"):
        fill_scale("square", 0.02, 0.0)

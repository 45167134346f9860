import numpy as np
import pytest

from pile_drake.pile.board import Board, check_image, check_resolution


def test_pixel_orientation_reads_like_a_photo():
    board = Board(0.5)
    x, y = board.pixel_centers(4)
    # row 0 is the far (+y) edge, column 0 the -x edge
    assert y[0, 0] > 0 and x[0, 0] < 0
    assert y[-1, -1] < 0 and x[-1, -1] > 0
    assert np.isclose(x[0, 0], -0.25 + 0.0625) and np.isclose(y[0, 0], 0.25 - 0.0625)


def test_pixel_board_round_trip():
    board = Board(0.5)
    pts = np.random.default_rng(0).uniform(-0.25, 0.25, (50, 2))
    for n in (7, 32, 64):
        assert np.allclose(board.to_board(board.to_pixel(pts, n), n), pts)
    # the pixel centre of (r, c) maps to (c + 0.5, r + 0.5)
    x, y = board.pixel_centers(32)
    cr = board.to_pixel(np.stack([x, y], -1), 32)
    assert np.allclose(cr[3, 5], [5.5, 3.5])


def test_contains_and_margin():
    board = Board(0.5)
    assert board.contains([0.24, -0.24]) and not board.contains([0.26, 0.0])
    assert not board.contains([0.24, 0.0], margin=0.02)


@pytest.mark.parametrize("bad", [0, -1.0, float("nan")])
def test_bad_board_side(bad):
    with pytest.raises(ValueError, match="side"):
        Board(bad)


def test_check_image_errors():
    with pytest.raises(ValueError, match="square"):
        check_image(np.zeros((4, 5)))
    with pytest.raises(ValueError, match="resolution 16x16 but 32x32"):
        check_image(np.zeros((16, 16)), 32)
    img = np.zeros((8, 8))
    img[2, 2] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        check_image(img)
    with pytest.raises(ValueError, match="resolution"):
        check_resolution(2.5)

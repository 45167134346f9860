import numpy as np
import pytest

from pile_drake.pile.board import Board
from pile_drake.pile.params import PileParams
from pile_drake.pile.pymunk_engine import PilePhysics
from pile_drake.vision.raster import PileRasterizer, rasterize_polygons

BOARD = Board(0.5)


@pytest.mark.parametrize("n", [16, 32, 48, 64])
def test_image_mass_equals_carrot_area(pile100, n):
    physics, state = pile100
    image = PileRasterizer(physics.shapes, BOARD, n).render(physics.carrot_poses(state))
    assert image.shape == (n, n) and image.dtype == np.float32
    assert 0.0 <= image.min() and image.max() <= 1.0
    mass_area = image.sum() * BOARD.pixel_size(n) ** 2
    assert mass_area == pytest.approx(physics.shapes.areas.sum(), rel=2e-3)


def test_axis_aligned_square_is_exact_in_x_and_supersampled_in_y():
    sq = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])
    img = rasterize_polygons([sq], BOARD, 32, supersample=16)
    assert img.sum() * BOARD.pixel_size(32) ** 2 == pytest.approx(0.04, rel=5e-3)
    assert img[16, 16] == 1.0 and img[0, 0] == 0.0
    # the square's edge at x = 0.1 falls 0.4 of the way into column 22
    assert img[16, 22] == pytest.approx(0.4, abs=1e-6)


def test_orientation_matches_the_board_convention():
    tri = np.array([[0.15, 0.15], [0.2, 0.15], [0.2, 0.2]])  # far right corner
    img = rasterize_polygons([tri], BOARD, 10)
    r, c = np.unravel_index(np.argmax(img), img.shape)
    assert r <= 2 and c >= 7


def test_supersampling_converges():
    tri = np.array([[0.013, 0.011], [0.21, 0.05], [0.03, 0.2]])
    area = 0.5 * abs((0.21 - 0.013) * (0.2 - 0.011) - (0.03 - 0.013) * (0.05 - 0.011))
    errs = [abs(rasterize_polygons([tri], BOARD, 32, s).sum() * BOARD.pixel_size(32) ** 2 - area) for s in (1, 16)]
    assert errs[1] < errs[0] and errs[1] / area < 1e-3


def test_empty_pile_and_bad_arguments(pile100):
    assert rasterize_polygons([], BOARD, 8).sum() == 0
    physics, state = pile100
    r = PileRasterizer(physics.shapes, BOARD, 32)
    with pytest.raises(ValueError, match="poses for 100"):
        r.render(physics.carrot_poses(state)[:5])
    with pytest.raises(ValueError, match="supersample"):
        rasterize_polygons([], BOARD, 8, supersample=0)


def test_same_seed_same_images():
    imgs = []
    for _ in range(2):
        physics, state = PilePhysics.random(PileParams(count=60), 11)
        imgs.append(PileRasterizer(physics.shapes, BOARD, 32).render(physics.carrot_poses(state)))
    assert np.array_equal(imgs[0], imgs[1])

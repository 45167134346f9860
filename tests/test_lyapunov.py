import numpy as np
import pytest

from pile_drake.pile.board import Board
from pile_drake.task.lyapunov import LyapunovFunction
from pile_drake.task.targets import make_target

BOARD = Board(0.5)


@pytest.fixture(scope="module")
def lyap():
    return LyapunovFunction(make_target("square", BOARD), 32, 2)


def test_V_is_zero_exactly_when_all_mass_is_in_the_target(lyap):
    mask = lyap.target.mask(32)
    rng = np.random.default_rng(0)
    inside = np.where(mask, rng.uniform(0, 1, (32, 32)), 0).astype(np.float32)
    assert lyap.value(inside) == 0.0
    outside = inside.copy()
    r, c = np.argwhere(~mask)[0]
    outside[r, c] = 0.01
    assert lyap.value(outside) > 0


def test_V_is_mass_weighted_mean_distance(lyap):
    img = np.zeros((32, 32), np.float32)
    img[0, 0], img[16, 16] = 1.0, 3.0
    expected = (lyap.D[0, 0] * 1 + lyap.D[16, 16] * 3) / 4
    assert lyap.value(img) == pytest.approx(expected)
    # scaling the image does not change V; batches agree with single calls
    assert lyap.value(5 * img) == pytest.approx(expected)
    assert np.allclose(lyap.values(np.stack([img, 2 * img])), [expected, expected])


def test_empty_image_is_infinitely_bad(lyap):
    assert lyap.value(np.zeros((32, 32))) == float("inf")
    assert lyap.values(np.zeros((2, 32, 32)))[0] == float("inf")


def test_bad_images(lyap):
    with pytest.raises(ValueError, match="resolution 16x16 but 32x32"):
        lyap.value(np.zeros((16, 16)))
    bad = np.zeros((32, 32))
    bad[1, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        lyap.value(bad)
    with pytest.raises(ValueError, match=r"\(B, 32, 32\)"):
        lyap.values(np.zeros((32, 32)))


def test_ground_truth_metrics(lyap):
    poses = np.array([[0.0, 0.0, 0.0], [0.15, 0.0, 1.0], [0.0, -0.2, 0.0], [0.05, 0.05, 0.0]])
    assert lyap.coverage(poses) == 0.5
    assert lyap.true_value(poses) == pytest.approx((0.05 + 0.1) / 4, abs=1e-3)
    m = lyap.metrics(np.ones((32, 32)), poses)
    assert set(m) == {"V", "V_true", "coverage"}


def test_p_norms_order(lyap):
    maps = {p: LyapunovFunction(make_target("square", BOARD), 32, p).D for p in (1, 2, np.inf)}
    assert np.all(maps[1] >= maps[2] - 1e-9) and np.all(maps[2] >= maps[np.inf] - 1e-9)


def test_predicted_values_never_dip_below_zero():
    from pile_drake.task.lyapunov import ratio_values

    v = ratio_values(np.array([-6.8e-6, 0.5, 1.0]), np.array([1.0, 1.0, 0.0]))
    assert v[0] == 0.0 and v[1] == 0.5 and np.isinf(v[2])

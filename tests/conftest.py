import numpy as np
import pytest

from pile_drake.core.pile import PileParams, PilePhysics


@pytest.fixture(scope="session")
def small_pile():
    """A settled 40-piece pile: (physics, state)."""
    return PilePhysics.random(PileParams(count=40), 7)


@pytest.fixture(scope="session")
def pile100():
    return PilePhysics.random(PileParams(count=100), 0)


def polygon_contains(poly: np.ndarray, pt) -> bool:
    """Point-in-convex-polygon (counter-clockwise vertices)."""
    d = np.roll(poly, -1, axis=0) - poly
    rel = np.asarray(pt) - poly
    return bool(np.all(d[:, 0] * rel[:, 1] - d[:, 1] * rel[:, 0] >= -1e-12))

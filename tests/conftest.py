import pytest

from pile_drake.pile.params import PileParams
from pile_drake.pile.pymunk_engine import PilePhysics


@pytest.fixture(scope="session")
def small_pile():
    """A settled 40-piece pile: (physics, state)."""
    return PilePhysics.random(PileParams(count=40), 7)


@pytest.fixture(scope="session")
def pile100():
    return PilePhysics.random(PileParams(count=100), 0)

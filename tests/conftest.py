import os

import pytest

from pile_drake.pile.params import PileParams
from pile_drake.pile.pymunk_engine import PilePhysics


@pytest.fixture(scope="session", autouse=True)
def scorer_cache_of_the_session(tmp_path_factory):
    """Compiled scorers go to a folder of this session (and of the CLI processes the tests
    start, which inherit the environment), never to the user's ``~/.cache``."""
    before = os.environ.get("PILE_DRAKE_CACHE")
    os.environ["PILE_DRAKE_CACHE"] = str(tmp_path_factory.mktemp("pile_drake_cache"))
    yield
    if before is None:
        del os.environ["PILE_DRAKE_CACHE"]
    else:
        os.environ["PILE_DRAKE_CACHE"] = before


@pytest.fixture(scope="session")
def small_pile():
    """A settled 40-piece pile: (physics, state)."""
    return PilePhysics.random(PileParams(count=40), 7)


@pytest.fixture(scope="session")
def pile100():
    return PilePhysics.random(PileParams(count=100), 0)

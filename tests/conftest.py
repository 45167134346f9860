import os
from pathlib import Path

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


@pytest.fixture(scope="session", autouse=True)
def phone_photos_of_the_session(tmp_path_factory):
    """One folder for the rendered phone photos (tests/phone_photos.py) that every test
    process of this session shares: under xdist, the session's folder above the workers'."""
    base = tmp_path_factory.getbasetemp()
    session = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    os.environ["PILE_DRAKE_TEST_PHOTOS"] = str(session / "phone_photos")
    Path(os.environ["PILE_DRAKE_TEST_PHOTOS"]).mkdir(parents=True, exist_ok=True)


@pytest.fixture(scope="session")
def small_pile():
    """A settled 40-piece pile: (physics, state)."""
    return PilePhysics.random(PileParams(count=40), 7)


@pytest.fixture(scope="session")
def pile100():
    return PilePhysics.random(PileParams(count=100), 0)

"""Compiled scorers kept on disk (pile_drake.foresight.switched_linear.scorer_cache): a
model file's second compile is a load with the same scores; a damaged entry is compiled
again; the cache can be off or unwritable without changing a result."""

import logging
import threading
import time

import numpy as np
import pytest

from pile_drake.foresight.switched_linear import model as switched_linear
from pile_drake.foresight.switched_linear import scorer_cache
from pile_drake.foresight.switched_linear.adaptation import OnlineAdaptation
from pile_drake.foresight.switched_linear.model import SwitchedLinearModel
from pile_drake.pile.actions import ActionGridSpec
from pile_drake.pile.board import Board
from pile_drake.task.lyapunov import LyapunovFunction
from pile_drake.task.targets import make_target

BOARD = Board()
N = 16
LENGTHS = [0.05, 0.1]
GRID = ActionGridSpec(positions=3, headings=4, lengths=LENGTHS).build(BOARD)
OTHER_GRID = ActionGridSpec(positions=2, headings=3, lengths=LENGTHS).build(BOARD)


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    rng = np.random.default_rng(0)
    mats = np.abs(rng.normal(size=(2, N * N, N * N))) * (rng.uniform(size=(2, N * N, N * N)) < 0.01)
    path, _ = SwitchedLinearModel(mats + np.eye(N * N), LENGTHS, BOARD).save(tmp_path_factory.mktemp("m") / "m.npz")
    return path


@pytest.fixture(scope="module")
def lyapunov():
    return LyapunovFunction(make_target("circle", BOARD), N)


@pytest.fixture(scope="module")
def image():
    rng = np.random.default_rng(1)
    return (rng.uniform(size=(N, N)) * (rng.uniform(size=(N, N)) < 0.3)).astype(np.float32)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """The cache in a fresh folder, with a count of the scorers actually compiled."""
    monkeypatch.setenv("PILE_DRAKE_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(scorer_cache, "_warned", False)
    compiled = []
    real_init = switched_linear.CompiledScorer.__init__

    def counting_init(self, *args, **kwargs):
        compiled.append(1)
        real_init(self, *args, **kwargs)

    monkeypatch.setattr(switched_linear.CompiledScorer, "__init__", counting_init)
    return tmp_path / "cache" / "scorers", compiled


def scores(model_file, lyapunov, image, actions=GRID):
    """The scores of a freshly loaded model (its in-memory scorers are empty)."""
    return SwitchedLinearModel.load(model_file).compile(actions, lyapunov).scores(image)


def test_the_second_compile_is_a_load_with_bit_identical_scores(cache, model_file, lyapunov, image):
    folder, compiled = cache
    first = scores(model_file, lyapunov, image)
    assert len(compiled) == 1 and len(list(folder.glob("*.npy"))) == 1
    second = scores(model_file, lyapunov, image)
    assert len(compiled) == 1  # loaded, not compiled
    np.testing.assert_array_equal(second, first)
    fresh = switched_linear.CompiledScorer(SwitchedLinearModel.load(model_file), GRID, lyapunov)
    np.testing.assert_array_equal(first, fresh.scores(image))


@pytest.mark.parametrize("damage", ["truncate", "flip", "sidecar"])
def test_a_damaged_entry_is_compiled_again_and_rewritten(cache, model_file, lyapunov, image, damage):
    folder, compiled = cache
    first = scores(model_file, lyapunov, image)
    (npy,) = folder.glob("*.npy")
    if damage == "truncate":
        npy.write_bytes(npy.read_bytes()[:-100])
    elif damage == "flip":
        data = bytearray(npy.read_bytes())
        data[-7] ^= 0x40  # one bit of a weight: the file still loads
        npy.write_bytes(bytes(data))
    else:
        npy.with_suffix(".json").write_text("{not json")
    assert scorer_cache.load_weights(npy.stem, (N * N, 2 * len(GRID))) is None
    np.testing.assert_array_equal(scores(model_file, lyapunov, image), first)
    assert len(compiled) == 2
    assert scorer_cache.load_weights(npy.stem, (N * N, 2 * len(GRID))) is not None  # written anew


def test_off_writes_nothing(tmp_path, monkeypatch, model_file, lyapunov, image):
    monkeypatch.setenv("PILE_DRAKE_CACHE", "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert scorer_cache.cache_dir() is None
    first = scores(model_file, lyapunov, image)
    np.testing.assert_array_equal(scores(model_file, lyapunov, image), first)
    assert list(tmp_path.iterdir()) == []


def test_an_unwritable_folder_costs_only_a_warning_once(tmp_path, monkeypatch, caplog, model_file, lyapunov, image):
    (tmp_path / "a_file").write_text("")
    monkeypatch.setenv("PILE_DRAKE_CACHE", str(tmp_path / "a_file" / "cache"))  # under a file: not creatable
    monkeypatch.setattr(scorer_cache, "_warned", False)
    with caplog.at_level(logging.WARNING, logger=scorer_cache.__name__):
        first = scores(model_file, lyapunov, image)
        other = scores(model_file, lyapunov, image, OTHER_GRID)
    assert [r.levelno for r in caplog.records] == [logging.WARNING]
    assert "not cached" in caplog.records[0].getMessage()
    assert first.shape == (len(GRID),) and other.shape == (len(OTHER_GRID),)
    monkeypatch.setenv("PILE_DRAKE_CACHE", "off")
    np.testing.assert_array_equal(scores(model_file, lyapunov, image), first)


def test_two_grids_two_targets_and_two_blends_are_separate_entries(cache, model_file, lyapunov, image):
    folder, compiled = cache
    grid, other = scores(model_file, lyapunov, image), scores(model_file, lyapunov, image, OTHER_GRID)
    square = LyapunovFunction(make_target("square", BOARD), N)
    by_target = scores(model_file, square, image)
    paper = SwitchedLinearModel.load(model_file, blend="paper").compile(GRID, lyapunov).scores(image)
    assert len(list(folder.glob("*.npy"))) == 4 and len(compiled) == 4
    assert other.shape == (len(OTHER_GRID),) and not np.array_equal(by_target, grid)
    assert not np.array_equal(paper, grid)
    # Each loads its own.
    np.testing.assert_array_equal(scores(model_file, lyapunov, image, OTHER_GRID), other)
    np.testing.assert_array_equal(scores(model_file, square, image), by_target)
    np.testing.assert_array_equal(scores(model_file, lyapunov, image), grid)
    assert len(compiled) == 4


def test_models_in_memory_and_adapting_ones_compile_as_before(cache, model_file, lyapunov, image):
    folder, compiled = cache
    loaded = SwitchedLinearModel.load(model_file)
    fitted = SwitchedLinearModel(loaded.matrices, LENGTHS, BOARD)  # as a fit returns it: no file
    fitted.compile(GRID, lyapunov)
    adapted = OnlineAdaptation(loaded).model
    assert adapted.compile(GRID, lyapunov).updatable
    assert len(compiled) == 2 and not folder.exists()


def test_the_cache_folder_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.delenv("PILE_DRAKE_CACHE", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert scorer_cache.cache_dir() == tmp_path / "home" / ".cache" / "pile_drake" / "scorers"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert scorer_cache.cache_dir() == tmp_path / "xdg" / "pile_drake" / "scorers"
    monkeypatch.setenv("PILE_DRAKE_CACHE", str(tmp_path / "mine"))
    assert scorer_cache.cache_dir() == tmp_path / "mine" / "scorers"


def test_the_least_recently_used_entries_go_beyond_the_size_limit(cache, monkeypatch):
    folder, _ = cache
    weights = np.ones((4, 8), np.float32)
    monkeypatch.setattr(scorer_cache, "MAX_BYTES", 2 * (weights.nbytes + 128) + 10)  # two entries fit
    for i, key in enumerate("abc"):
        time.sleep(0.02)  # file times may be as coarse as the kernel's clock tick
        scorer_cache.store_weights(key, weights * i)
        if key == "b":
            time.sleep(0.02)
            np.testing.assert_array_equal(scorer_cache.load_weights("a", weights.shape), weights * 0)  # used again
    assert sorted(p.stem for p in folder.glob("*.npy")) == ["a", "c"]
    assert sorted(p.stem for p in folder.glob("*.json")) == ["a", "c"]


def test_writers_at_once_never_show_a_reader_a_wrong_entry(cache):
    """Several writers fill one entry while a reader reads it: every write succeeds (the
    writers' temporary files are their own) and every read is a miss or exactly the
    weights."""
    weights = np.arange(512 * 512, dtype=np.float32).reshape(512, 512)
    reads, stop = [], threading.Event()

    def write():
        for _ in range(10):
            scorer_cache.store_weights("k", weights)

    def read():
        while not stop.is_set():
            reads.append(scorer_cache.load_weights("k", weights.shape))

    reader = threading.Thread(target=read)
    reader.start()
    writers = [threading.Thread(target=write) for _ in range(3)]
    for w in writers:
        w.start()
    for w in writers:
        w.join()
    stop.set()
    reader.join()
    assert not scorer_cache._warned  # no write failed
    assert all(r is None or np.array_equal(r, weights) for r in reads)
    np.testing.assert_array_equal(scorer_cache.load_weights("k", weights.shape), weights)
    assert [p.name for p in cache[0].iterdir() if ".tmp" in p.name] == []

import numpy as np
import pytest
import zarr

from pile_drake.core import dataset as dataset_module
from pile_drake.core.collect import CollectConfig, make_sample, sample_pile_seed
from pile_drake.core.dataset import PushDataset, collect


def config(**kw):
    base = dict(kind="push-frame", samples=20, seed=3, resolution=16, chunk=5, carrots_min=20, carrots_max=40)
    base.update(kw)
    return CollectConfig(**base)


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    path = tmp_path_factory.mktemp("data") / "push.zarr"
    collect(config(), path, progress=False)
    return path


def test_store_layout_and_contents(store):
    data = PushDataset(store)
    assert data.complete and len(data) == 20 and data.resolution == 16
    a = data.arrays()
    assert a["before"].shape == (20, 16, 16) and a["before"].dtype == np.float32
    assert a["action"].shape == (20, 4)
    assert list(a["bin"]) == [i % 5 for i in range(20)]
    assert np.allclose(a["action"][:, 3], np.array([0.04, 0.08, 0.12, 0.16, 0.2])[a["bin"]])
    assert np.all((a["carrots"] >= 20) & (a["carrots"] <= 40))
    assert data.config == config()  # the generator's configuration is in the attributes
    g = zarr.open_group(str(store), mode="r")
    assert g["before"].chunks == (5, 16, 16)
    # the pairs show pushes: most change the image, mass is conserved on the board
    change = np.abs(a["after"] - a["before"]).sum(axis=(1, 2))
    assert np.mean(change > 0.1) > 0.5
    assert np.allclose(a["after"].sum(axis=(1, 2)), a["before"].sum(axis=(1, 2)), rtol=0.02)


def test_samples_are_deterministic_and_independent_of_workers(store, tmp_path):
    again = tmp_path / "again.zarr"
    collect(config(), again, workers=2, progress=False)
    a, b = PushDataset(store).arrays(), PushDataset(again).arrays()
    assert all(np.array_equal(a[k], b[k]) for k in a)
    s = make_sample(config(), 7)
    assert np.array_equal(s["before"], a["before"][7]) and s["pile_seed"] == sample_pile_seed(3, 7)
    other = make_sample(config(seed=4), 7)
    assert not np.array_equal(other["before"], s["before"])


def test_interrupted_collection_resumes_without_redoing_chunks(store, tmp_path, monkeypatch):
    path = tmp_path / "resume.zarr"

    class Interrupt(Exception):
        pass

    def stop_after_two(k):
        if stop_after_two.calls == 1:
            raise Interrupt
        stop_after_two.calls += 1

    stop_after_two.calls = 0
    with pytest.raises(Interrupt):
        collect(config(), path, progress=False, on_chunk=stop_after_two)
    partial = PushDataset(path)
    assert not partial.complete and len(partial) == 10
    computed = []
    real = dataset_module.make_chunk
    monkeypatch.setattr(dataset_module, "make_chunk", lambda job: computed.append(job[1]) or real(job))
    collect(config(), path, progress=False)
    assert sorted(computed) == [10, 15]  # only the two missing chunks
    a, b = PushDataset(store).arrays(), PushDataset(path).arrays()
    assert all(np.array_equal(a[k], b[k]) for k in a)


def test_random_kind_draws_grid_actions(tmp_path):
    path = tmp_path / "random.zarr"
    collect(config(kind="random", samples=10), path, progress=False)
    a = PushDataset(path).arrays()
    grid = config().action_grid.build(config().pile.board)
    for u in a["action"]:
        assert np.any(np.all(np.isclose(grid, u), axis=1))


def test_errors(store, tmp_path):
    with pytest.raises(ValueError, match="different configuration \\(seed differs\\)"):
        collect(config(seed=9), store, progress=False)
    with pytest.raises(FileNotFoundError):
        PushDataset(tmp_path / "missing.zarr")
    (tmp_path / "plain").mkdir()
    with pytest.raises(ValueError):
        PushDataset(tmp_path / "plain")
    with pytest.raises(ValueError, match="kind"):
        config(kind="video")

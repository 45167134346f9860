import errno
import json
import logging
import os
import shutil
from datetime import UTC, datetime, timedelta

import numpy as np
import pytest
import zarr

from pile_drake.cli import main as cli_main
from pile_drake.data import dataset as dataset_module
from pile_drake.data import store as store_format
from pile_drake.data.collect import CollectConfig, make_sample, sample_pile_seed
from pile_drake.data.dataset import PushDataset, collect
from pile_drake.data.store_lock import lock_file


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


# --- verification: a damaged store is an error naming the damage, never wrong numbers ---


def chunk_file(path, name, k):
    """The file of chunk ``k`` of array ``name``, found by listing the store on disk."""
    files = sorted(p for p in (path / name).rglob("*") if p.is_file() and p.name != "zarr.json")
    matches = [p for p in files if p.relative_to(path / name).parts[:2] == ("c", str(k))]
    assert len(matches) == 1, f"no single chunk file {k} of {name} in {files}"
    return matches[0]


@pytest.fixture
def damaged(store, tmp_path):
    """A fresh copy of the module's complete store, to damage."""
    path = tmp_path / "damaged.zarr"
    shutil.copytree(store, path)
    return path


def truncate(f):
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])


def garble(f):
    f.write_bytes(os.urandom(f.stat().st_size))


def test_store_holds_checksums_and_every_flag_on_disk(store):
    g = zarr.open_group(str(store), mode="r")
    assert g.attrs["format"] == "pile_drake.push_dataset/2"
    assert g["chunk_sha256"].shape == (4, 6, 32) and g["chunk_sha256"].chunks == (1, 6, 32)
    assert g["chunk_sha256"].attrs["fields"] == list(store_format.FIELDS)
    assert sorted(p.name for p in (store / "chunk_done" / "c").iterdir()) == ["0", "1", "2", "3"]
    assert chunk_file(store, "before", 2) == store / "before" / "c" / "2" / "0" / "0"
    data = PushDataset(store)
    assert data.verify() == []
    a = data.arrays()
    lo, hi = 5, 10
    expect = store_format.chunk_checksums({k: v[lo:hi] for k, v in a.items()})
    assert np.array_equal(g["chunk_sha256"][1], expect)


@pytest.mark.parametrize(
    "damage, problem",
    [
        (os.remove, "before does not match its checksum \\(its chunk file is missing\\)"),
        (truncate, "before unreadable \\("),
        (garble, "before unreadable \\("),
        (lambda f: f.write_bytes(b""), "before unreadable \\("),
    ],
)
def test_a_damaged_chunk_is_named_not_read(damaged, damage, problem):
    damage(chunk_file(damaged, "before", 1))
    data = PushDataset(damaged)  # the layout is sound: opening works
    assert data.verify() == [1]
    with pytest.raises(ValueError, match=f"chunk 1 \\(samples 5-9\\): {problem}.*rerun the same `pile-drake collect`"):
        data.arrays()
    with pytest.raises(ValueError, match="chunk 1 "):
        data.digest()
    assert len(data.arrays(indices=[0, 12, 19])["before"]) == 3  # the sound chunks still read


def test_a_chunk_file_that_decodes_to_other_data_is_caught(damaged):
    a, b = chunk_file(damaged, "after", 0), chunk_file(damaged, "after", 3)
    a_bytes = a.read_bytes()
    a.write_bytes(b.read_bytes())
    b.write_bytes(a_bytes)
    chunk_file(damaged, "chunk_sha256", 2).unlink()
    data = PushDataset(damaged)
    assert data.verify() == [0, 2, 3]
    with pytest.raises(ValueError) as err:
        data.arrays()
    msg = str(err.value)
    assert "3 chunks fail verification" in msg and "\n" not in msg
    assert "chunk 0 (samples 0-4): after does not match its checksum;" in msg
    assert "chunk 2 (samples 10-14): its checksums are missing" in msg


def test_damaged_done_flags_are_damage(damaged):
    chunk_file(damaged, "chunk_done", 2).unlink()
    garble(chunk_file(damaged, "chunk_done", 3))
    data = PushDataset(damaged)
    assert data.complete and data.verify() == [2, 3]
    with pytest.raises(
        ValueError,
        match="chunk 2 \\(samples 10-14\\): its done flag file is missing; "
        "chunk 3 \\(samples 15-19\\): its done flag is unreadable",
    ):
        data.arrays()


@pytest.mark.parametrize(
    "damage, problem",
    [
        (
            lambda p: (p / "before" / "zarr.json").write_text("garbage{"),
            "the metadata of array 'before' cannot be read",
        ),
        (
            lambda p: (p / "before" / "zarr.json").write_text('{"zarr_format": 3, "node_type": "array"}'),
            "the metadata of array 'before' cannot be read",
        ),
        (lambda p: shutil.rmtree(p / "after"), "it has no array 'after'"),
        (lambda p: shutil.rmtree(p / "chunk_sha256"), "it has no array 'chunk_sha256'"),
        (lambda p: (p / "zarr.json").write_text("garbage{"), "is not a readable zarr store"),
    ],
)
def test_damaged_metadata_is_a_clear_error(damaged, damage, problem):
    damage(damaged)
    with pytest.raises(ValueError, match=f"'{damaged}'.*{problem}") as err:
        PushDataset(damaged)
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match=f"'{damaged}'"):
        collect(config(), damaged, progress=False)


def test_wrong_array_layout_is_a_clear_error(damaged):
    g = zarr.open_group(str(damaged), mode="a")
    del g["bin"]
    g.create_array("bin", shape=(20,), chunks=(5,), dtype=np.int32, fill_value=0)
    with pytest.raises(ValueError, match="array 'bin' has dtype int32, expected int16"):
        PushDataset(damaged)


def test_stores_without_checksums_are_refused(damaged):
    g = zarr.open_group(str(damaged), mode="a")
    g.attrs["format"] = "pile_drake.push_dataset/1"
    del g["chunk_sha256"]
    older = "was written by an older pile_drake without checksums .*collect it again into a new --out"
    with pytest.raises(ValueError, match=older):
        PushDataset(damaged)
    with pytest.raises(ValueError, match=older):
        collect(config(), damaged, progress=False)


def test_collect_recollects_exactly_the_damaged_chunks(store, damaged, caplog):
    os.remove(chunk_file(damaged, "before", 0))
    garble(chunk_file(damaged, "after", 2))
    truncate(chunk_file(damaged, "chunk_sha256", 3))
    redone = []
    with caplog.at_level(logging.WARNING, logger="pile_drake.data.dataset"):
        collect(config(), damaged, progress=False, on_chunk=redone.append)
    assert sorted(redone) == [0, 2, 3]
    assert [r.getMessage().count("chunk ") for r in caplog.records] == [3]  # one line naming them
    assert "re-collecting 3 damaged chunks: chunk 0 (samples 0-4), chunk 2" in caplog.text
    repaired = PushDataset(damaged)
    assert repaired.verify() == [] and repaired.digest() == PushDataset(store).digest()
    again = []
    collect(config(), damaged, progress=False, on_chunk=again.append)
    assert again == []


def test_a_repair_killed_part_way_resumes(store, damaged):
    os.remove(chunk_file(damaged, "action", 1))
    garble(chunk_file(damaged, "before", 3))
    chunk_file(damaged, "chunk_done", 2).unlink()

    class Interrupt(Exception):
        pass

    def stop(k):
        raise Interrupt

    with pytest.raises(Interrupt):
        collect(config(), damaged, progress=False, on_chunk=stop)
    partial = PushDataset(damaged)
    assert partial.verify() == []  # the chunks still to repair are flagged not done
    assert store_format.FINISHED not in partial.group.attrs  # taken back before the first flag was cleared
    assert not partial.complete and len(partial) == 10
    with pytest.raises(ValueError, match="not collected yet"):
        partial.arrays(indices=range(20))
    redone = []
    collect(config(), damaged, progress=False, on_chunk=redone.append)
    assert len(redone) == 2 and set(redone) < {1, 2, 3}
    assert PushDataset(damaged).digest() == PushDataset(store).digest() and PushDataset(damaged).finished


def test_cli_reader_gives_one_line_error(damaged, capsys):
    os.remove(chunk_file(damaged, "before", 0))
    assert cli_main(["evaluate", "prediction", "--models", "identity", "--test", str(damaged)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err and "mean" not in captured.out
    assert lines[0].startswith("pile-drake: error: dataset ")
    assert "chunk 0 (samples 0-4): before does not match its checksum (its chunk file is missing)" in lines[0]


def test_a_short_last_chunk_is_checked_over_its_samples_only(tmp_path):
    path = tmp_path / "short.zarr"
    collect(config(samples=7), path, progress=False)
    assert PushDataset(path).verify() == []
    garble(chunk_file(path, "pile_seed", 1))
    with pytest.raises(ValueError, match="1 chunk fails verification: chunk 1 \\(samples 5-6\\): pile_seed unreadable"):
        PushDataset(path).arrays()


def test_a_chunk_in_flight_when_killed_is_not_damage(store, damaged):
    flags = zarr.open_group(str(damaged), mode="a")["chunk_done"].with_config({"write_empty_chunks": True})
    flags[3] = False  # as if killed while writing chunk 3: its flag unset, its file half written
    truncate(chunk_file(damaged, "before", 3))
    data = PushDataset(damaged)
    assert data.verify() == [] and len(data) == 15
    a, b = data.arrays(), PushDataset(store).arrays(indices=range(15))
    assert all(np.array_equal(a[k], b[k]) for k in a)
    redone = []
    collect(config(), damaged, progress=False, on_chunk=redone.append)
    assert redone == [3] and PushDataset(damaged).digest() == PushDataset(store).digest()


def test_a_multibody_collection_steps_drakes_pile(tmp_path):
    from pile_drake.multibody.config import MultibodyPileConfig
    from pile_drake.scenario import collection_engine

    cfg = config(samples=2, chunk=2, carrots_min=15, carrots_max=15, plant="multibody")
    with pytest.raises(ValueError, match="needs its physics class and its engine's settings"):
        collect(cfg, tmp_path / "none.zarr", progress=False)
    physics_class = collection_engine(cfg)
    path = collect(cfg, tmp_path / "mb.zarr", progress=False, physics_class=physics_class)
    # other engine settings: the store is not resumed with them
    other = CollectConfig.from_dict(cfg.to_dict())
    stiffer = collection_engine(other, MultibodyPileConfig(point_stiffness=2e4))
    with pytest.raises(ValueError, match="engine differs"):
        collect(other, path, progress=False, physics_class=stiffer)
    data = PushDataset(path)
    assert data.complete and data.config.plant == "multibody"
    arrays = data.arrays()
    pymunk = [make_sample(config(samples=2, carrots_min=15, carrots_max=15), i) for i in range(2)]
    for i in range(2):
        assert np.allclose(arrays["action"][i], pymunk[i]["action"], atol=1e-3)  # the same pile and push ...
        assert np.abs(arrays["before"][i] - pymunk[i]["before"]).max() < 0.2  # ... nearly the same start
    assert not np.array_equal(arrays["after"], np.stack([p["after"] for p in pymunk]))  # ... another engine
    with pytest.raises(ValueError, match="plant must be one of"):
        config(plant="bullet")


def test_a_multibody_chunk_leaves_no_drake_pile_behind():
    import gc

    from pile_drake.data.collect import make_chunk
    from pile_drake.scenario import collection_engine

    cfg = config(samples=2, chunk=2, carrots_min=10, carrots_max=10, plant="multibody")
    physics_class = collection_engine(cfg)

    def plants():
        return sum(type(o).__name__ == "MultibodyPlant" for o in gc.get_objects())

    gc.collect()
    before = plants()
    gc.disable()  # as in a worker whose Python allocations never trigger the collector
    try:
        make_chunk((cfg.to_dict(), 0, 2, physics_class))
        assert plants() == before
    finally:
        gc.enable()


# --- a dataset knows it is whole: readers refuse a partial one unless told ---

TINY = ["--samples", "20", "--chunk", "10", "--carrots", "30-50", "--resolution", "8", "--no-progress"]


def tiny_collect(out):
    return ["collect", "--kind", "push-frame", *TINY, "--out", str(out)]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A whole 20-pair store of two chunks, collected by the command."""
    path = tmp_path_factory.mktemp("tiny") / "tiny.zarr"
    assert cli_main(tiny_collect(path)) == 0
    return path


def clear_flag(path, k):
    zarr.open_group(str(path), mode="a")["chunk_done"].with_config({"write_empty_chunks": True})[k] = False


@pytest.fixture
def half(tiny, tmp_path):
    """The tiny store as if its chunk 0 were never written: only samples 10-19 are there."""
    path = tmp_path / "half.zarr"
    shutil.copytree(tiny, path)
    clear_flag(path, 0)
    return path


def test_a_finished_collection_says_when(tiny, half):
    when = datetime.fromisoformat(PushDataset(tiny).finished)
    assert when.tzinfo == UTC and abs(datetime.now(UTC) - when) < timedelta(hours=1)
    assert PushDataset(half).finished is None and not PushDataset(half).complete  # the flags are the truth
    assert dataset_module.open_dataset(tiny).complete
    with pytest.raises(ValueError, match="is partial: 1 of 2 chunks \\(10 of 20 pairs\\) are collected"):
        dataset_module.open_dataset(half)
    assert len(dataset_module.open_dataset(half, partial=True)) == 10


def test_a_store_from_before_the_time_was_recorded_is_whole(tiny, tmp_path):
    old = tmp_path / "old.zarr"
    shutil.copytree(tiny, old)
    del zarr.open_group(str(old), mode="a").attrs[store_format.FINISHED]
    data = dataset_module.open_dataset(old)  # every flag set: whole
    assert data.complete and data.finished is None
    collect(CollectConfig.from_dict(data.config.to_dict()), old, progress=False)  # a rerun records it
    assert PushDataset(old).finished is not None


@pytest.mark.parametrize(
    "argv",
    [
        ["fit", "--data", "{s}", "--out", "{out}"],
        ["fit", "--data", "{whole}", "--test", "{s}", "--out", "{out}"],
        ["evaluate", "prediction", "--models", "identity", "--test", "{s}"],
        ["evaluate", "lstsq", "--data", "{s}", "--train", "5", "--test-pairs", "2"],
        ["train", "dvf-affine", "--data", "{s}", "--out", "{out}", "--epochs", "1"],
    ],
)
def test_readers_refuse_a_partial_store(half, tiny, tmp_path, capsys, argv):
    argv = [a.format(s=half, whole=tiny, out=tmp_path / "out") for a in argv]
    assert cli_main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"pile-drake: error: dataset '{half}' is partial: 1 of 2 chunks (10 of 20 pairs) are collected; rerun the "
        "same `pile-drake collect` command (same --out and arguments) to finish it, or pass --partial to use what "
        "is there"
    ]
    assert list(tmp_path.iterdir()) == [half]  # nothing written


def test_partial_reads_exactly_the_written_chunks(half, tiny, tmp_path, capsys):
    result = tmp_path / "r.json"
    argv = ["evaluate", "prediction", "--models", "identity", "--test", str(half), "--json", str(result)]
    assert cli_main([*argv, "--partial"]) == 0
    err = capsys.readouterr().err
    assert err.strip() == f"pile-drake: --test {half} is partial: using 10 of 20 pairs: 1 of 2 chunks"
    expect = PushDataset(tiny).arrays(indices=range(10, 20))  # chunk 1 only
    frobenius = np.linalg.norm(expect["after"] - expect["before"], axis=(1, 2))
    got = json.loads(result.read_text())
    assert got["n"] == 10 and np.isclose(got["models"]["identity"]["mean_frobenius"], frobenius.mean())
    assert cli_main(["fit", "--data", str(half), "--out", str(tmp_path / "m"), "--partial", "--no-progress"]) == 0
    assert "on 10 pairs of" in capsys.readouterr().out
    assert cli_main(["evaluate", "prediction", "--models", "identity", "--test", str(tiny), "--partial"]) == 0
    assert "partial" not in capsys.readouterr().err  # a whole store: no note


def test_a_full_disk_mid_collection_leaves_it_resumable(tiny, tmp_path, capsys, monkeypatch):
    from zarr.storage import LocalStore

    out = tmp_path / "full.zarr"
    real, writes = LocalStore.set, []

    async def full_disk(self, key, value):
        if key.startswith(("before/c", "after/c", "action/c", "bin/c", "pile_seed/c", "carrots/c")):
            writes.append(key)
            if len(writes) == 9:  # chunk 1's third field: its first two are on disk, its flag is not
                raise OSError(errno.ENOSPC, "No space left on device", str(self.root / key))
        return await real(self, key, value)

    monkeypatch.setattr(LocalStore, "set", full_disk)
    assert cli_main(tiny_collect(out)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"pile-drake: error: no space left on the device writing '{out}'; nothing half-written was left: free "
        "space and run the same command again"
    ]
    partial = PushDataset(out)
    assert list(partial._done) == [True, False] and partial.verify() == [] and partial.finished is None
    assert chunk_file(out, "after", 1).exists()  # chunk 1 was part-way on disk, unflagged
    assert not lock_file(out).exists()
    monkeypatch.setattr(LocalStore, "set", real)
    assert cli_main(tiny_collect(out)) == 0
    assert PushDataset(out).digest() == PushDataset(tiny).digest() and PushDataset(out).finished

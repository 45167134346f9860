"""Files sent with a task (pile_drake.util.shared_files), and the report's closed loops run
by workers that share no disk with the head (pile_drake.report.cached_runs)."""

import hashlib
import shutil
from pathlib import Path

import pytest
from test_report import untimed

from pile_drake.util.shared_files import SharedFile, by_value, materialize, on_disk


def test_a_file_shared_for_many_tasks_is_read_once_per_version(tmp_path):
    from pile_drake.util.shared_files import shared_once

    model, cache, made = tmp_path / "m.npz", {}, []
    model.write_bytes(b"weights")

    def share(path):
        made.append(path)
        return by_value(path)

    first = shared_once(cache, model, share)
    assert shared_once(cache, tmp_path / "." / "m.npz", share) is first and len(made) == 1
    model.write_bytes(b"refitted weights")  # another version of the file: shared anew
    assert shared_once(cache, model, share).sha256 != first.sha256 and len(made) == 2


def test_files_on_a_shared_disk_are_used_where_they_lie(tmp_path):
    (tmp_path / "m.npz").write_bytes(b"weights")
    (tmp_path / "m.json").write_text("{}")
    shared = [on_disk(tmp_path / "m.npz"), on_disk(tmp_path / "m.json")]
    assert materialize(shared) == tmp_path.resolve()


def test_files_sent_by_value_are_written_once_per_node_and_checked(tmp_path):
    (tmp_path / "m.npz").write_bytes(b"weights")
    shared = [by_value(tmp_path / "m.npz")]
    (tmp_path / "m.npz").unlink()  # the worker's node never had it
    folder = materialize(shared)
    assert folder != tmp_path and (folder / "m.npz").read_bytes() == b"weights"
    stamp = (folder / "m.npz").stat().st_mtime_ns
    assert materialize(shared) == folder and (folder / "m.npz").stat().st_mtime_ns == stamp  # not written again
    damaged = SharedFile("d.bin", hashlib.sha256(b"good").hexdigest(), data=b"evil")
    with pytest.raises(ValueError, match="arrived damaged"):
        materialize([damaged])
    with pytest.raises(FileNotFoundError, match="neither on this node's disk nor sent"):
        materialize([SharedFile("x.bin", "0" * 64, path=str(tmp_path / "gone.bin"))])


class NoSharedDisk:
    """An executor whose tasks see none of the head's files: it sends them by value, and
    the head's copies are gone by the time a task runs (as on another node)."""

    def __init__(self, hide):
        self.hide, self.shared = hide, []

    def share(self, path):
        self.shared.append(Path(path))
        return by_value(Path(path))

    def map_unordered(self, fn, items):
        items = list(items)
        for folder in self.hide:
            shutil.move(str(folder), str(folder) + ".hidden")
        try:
            for item in items:
                yield item, fn(item)
        finally:
            for folder in self.hide:
                shutil.move(str(folder) + ".hidden", str(folder))


def test_report_loops_run_on_workers_without_the_heads_disk_give_the_same_results(tmp_path):
    from pile_drake.foresight.registry import shipped_model_path
    from pile_drake.report.cached_runs import run_cached_loops
    from pile_drake.report.common import letter_mask, scenario
    from pile_drake.util.executor import LocalExecutor

    files = tmp_path / "head_only"
    files.mkdir()
    for suffix in (".npz", ".json"):  # a model fitted into the work folder
        shutil.copy(shipped_model_path("linear").with_suffix(suffix), files / f"linear_refit{suffix}")
    mask = letter_mask(files / "letter.png")
    jobs = [
        ("fitted", "fitted_0", scenario(model="linear", model_path=str(files / "linear_refit.npz"), seed=0, pushes=3)),
        ("letter", "letter_1", scenario(model="linear", target=str(mask), seed=1, pushes=3, carrots=60)),
        (
            "adapting",
            "adapting_2",
            scenario(model="linear", seed=2, pushes=3, adapt=True, adapt_reference=str(files / "linear_refit.npz")),
        ),
    ]
    local = run_cached_loops(jobs, tmp_path / "local_runs", LocalExecutor(1), "loops", False)
    remote_executor = NoSharedDisk(hide=[files])
    remote = run_cached_loops(jobs, tmp_path / "remote_runs", remote_executor, "loops", False)
    shared = sorted(p.name for p in remote_executor.shared)
    assert shared == ["letter.png", *["linear_refit.json"] * 2, *["linear_refit.npz"] * 2]  # the model, the reference
    for key in ("fitted", "letter", "adapting"):
        assert untimed(remote[key]) == untimed(local[key])
        assert remote[key][0]["target"] == local[key][0]["target"]  # named as the head's scenario names it
    # kept by the head as they came back: a second run reads them and runs nothing
    kept = sorted((tmp_path / "remote_runs").glob("*.json"))
    assert [p.name for p in kept] == ["adapting_2.json", "fitted_0.json", "letter_1.json"]
    again = NoSharedDisk(hide=[])
    assert untimed(run_cached_loops(jobs, tmp_path / "remote_runs", again, "loops", False)) == untimed(remote)
    assert again.shared == []


def test_models_made_by_train_travel_with_the_task(tmp_path, monkeypatch):
    """Under PILE_DRAKE_MODELS (the models --train made, on the head alone), a task carries
    the files of the models it loads by their shipped names."""
    from pile_drake.foresight.registry import shipped_model_path
    from pile_drake.report.cached_runs import shipped_loop
    from pile_drake.report.common import scenario

    trained = tmp_path / "models"
    trained.mkdir()
    for suffix in (".npz", ".json"):
        shutil.copy(shipped_model_path("linear").with_suffix(suffix), trained / f"linear_nnls_32{suffix}")
    monkeypatch.setenv("PILE_DRAKE_MODELS", str(trained))
    executor = NoSharedDisk(hide=[])
    _, files, models = shipped_loop(scenario(model="oracle", seed=0, pushes=1), executor)
    assert files == {} and sorted(m.name for m in models) == ["linear_nnls_32.json", "linear_nnls_32.npz"]
    _, _, models = shipped_loop(scenario(model="identity", seed=0, pushes=1), executor)
    assert models == ()


@pytest.mark.slow  # Ray starts in ~10 s: run with -m slow
def test_report_loops_on_ray_equal_the_local_pools_and_need_no_head_disk(tmp_path):
    import ray

    from pile_drake.foresight.registry import shipped_model_path
    from pile_drake.report.cached_runs import run_cached_loops
    from pile_drake.report.common import letter_mask, scenario
    from pile_drake.util.executor import LocalExecutor, RayExecutor

    files = tmp_path / "head_only"
    files.mkdir()
    for suffix in (".npz", ".json"):
        shutil.copy(shipped_model_path("linear").with_suffix(suffix), files / f"linear_refit{suffix}")
    mask = letter_mask(files / "letter.png")
    jobs = [
        (
            seed,
            f"run_{seed}",
            scenario(model="linear", model_path=str(files / "linear_refit.npz"), target=str(mask), seed=seed, pushes=3),
        )
        for seed in range(3)
    ]
    local = run_cached_loops(jobs, tmp_path / "local", LocalExecutor(2), "loops", False)
    executor = RayExecutor("local", num_cpus=2)
    try:
        # by value, through the object store: a task is pointed at its node's copies, never the head's paths
        assert all(executor.share(p).path is None for p in sorted(files.iterdir()))
        on_ray = run_cached_loops(jobs, tmp_path / "ray", executor, "loops", False)
    finally:
        ray.shutdown()
    assert untimed(on_ray) == untimed(local)
    a = sorted(p.name for p in (tmp_path / "local").iterdir())
    assert a == sorted(p.name for p in (tmp_path / "ray").iterdir()) == ["run_0.json", "run_1.json", "run_2.json"]


@pytest.fixture
def two_node_cluster(tmp_path):
    """A Ray cluster of two "nodes" on this machine, started as a lab starts its own
    (``ray start``), each with a temporary directory of its own; its address."""
    import subprocess
    import sys
    import tempfile

    ray = [str(Path(sys.executable).parent / "ray")]
    port = 6391
    short = Path(tempfile.mkdtemp(prefix="ray", dir="/tmp"))  # Ray's sockets need a path under 108 bytes
    common = ["--num-cpus", "1", "--node-ip-address", "127.0.0.1", "--disable-usage-stats"]
    head = [*ray, "start", "--head", "--port", str(port), "--include-dashboard=false", *common]
    subprocess.run([*head, "--temp-dir", str(short / "head")], check=True, capture_output=True, timeout=120)
    try:
        node = [*ray, "start", "--address", f"127.0.0.1:{port}", *common, "--temp-dir", str(short / "node")]
        subprocess.run(node, check=True, capture_output=True, timeout=120)
        yield f"127.0.0.1:{port}"
    finally:
        subprocess.run([*ray, "stop", "--force"], capture_output=True, timeout=120)
        shutil.rmtree(short, ignore_errors=True)


@pytest.mark.slow  # a two-node Ray cluster starts in ~10 s: run with -m slow
def test_report_loops_finish_on_a_cluster_of_two_nodes_from_a_head_folder_the_workers_never_see(
    tmp_path, two_node_cluster, monkeypatch
):
    import ray

    from pile_drake.foresight.registry import shipped_model_path
    from pile_drake.report.cached_runs import run_cached_loops
    from pile_drake.report.common import scenario
    from pile_drake.util.executor import LocalExecutor, RayExecutor

    head = tmp_path / "head"  # the head's working directory, with the work folder's relative paths in it
    head.mkdir()
    monkeypatch.chdir(head)
    for suffix in (".npz", ".json"):
        shutil.copy(shipped_model_path("linear").with_suffix(suffix), head / f"linear_refit{suffix}")
    jobs = [
        (s, f"run_{s}", scenario(model="linear", model_path="linear_refit.npz", seed=s, pushes=3)) for s in range(4)
    ]
    local = run_cached_loops(jobs, "local_runs", LocalExecutor(1), "loops", False)
    executor = RayExecutor(two_node_cluster)
    try:
        assert len(ray.nodes()) == 2 and executor.workers == 2
        on_cluster = run_cached_loops(jobs, "cluster_runs", executor, "loops", False)
    finally:
        ray.shutdown()
    assert untimed(on_cluster) == untimed(local)
    assert sorted(p.name for p in (head / "cluster_runs").iterdir()) == [f"run_{s}.json" for s in range(4)]

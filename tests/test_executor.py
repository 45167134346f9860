import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from pile_drake.data.collect import CollectConfig
from pile_drake.data.dataset import PushDataset, collect
from pile_drake.util.executor import LocalExecutor, RayExecutor, make_executor, map_unordered


def square(x):
    return x * x


def test_local_executor_returns_every_item_once():
    for workers in (1, 2):
        out = dict(map_unordered(square, range(7), workers))
        assert out == {i: i * i for i in range(7)}
    with pytest.raises(ValueError, match="workers"):
        LocalExecutor(0)
    assert isinstance(make_executor(2), LocalExecutor)


def torch_threads(_):
    import os

    import torch

    return os.environ.get("OMP_NUM_THREADS"), torch.get_num_threads()


def test_pool_workers_share_the_cores(monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.setattr("os.cpu_count", lambda: 4)  # the parent decides; workers read the variable
    assert LocalExecutor(2).threads_per_worker == 2 and LocalExecutor(8).threads_per_worker == 1
    # one thread each, below torch's own default on any multi-core machine
    seen = {result for _, result in LocalExecutor(4).map_unordered(torch_threads, range(2))}
    assert seen == {("1", 1)}


def small_config():
    return CollectConfig(kind="random", samples=12, seed=5, resolution=8, chunk=4, carrots_min=20, carrots_max=30)


@pytest.fixture(scope="module")
def ray_executor():
    ray = pytest.importorskip("ray")
    executor = RayExecutor("local", num_cpus=2)
    yield executor
    ray.shutdown()


def test_ray_collection_equals_the_local_one(tmp_path, ray_executor):
    local, remote = tmp_path / "local.zarr", tmp_path / "ray.zarr"
    collect(small_config(), local, workers=1, progress=False)
    collect(small_config(), remote, progress=False, executor=ray_executor)
    assert PushDataset(remote).digest() == PushDataset(local).digest()
    assert ray_executor.workers == 2


def test_ray_nnls_rows_equal_the_local_fit(ray_executor):
    from pile_drake.foresight.switched_linear import lstsq

    rng = np.random.default_rng(0)
    X = rng.uniform(size=(40, 16)) * (rng.uniform(size=(40, 16)) < 0.5)
    Y = X @ np.abs(rng.normal(size=(16, 16))).T * 0.1
    assert np.array_equal(lstsq.fit_nnls(X, Y, executor=ray_executor), lstsq.fit_nnls(X, Y))


WORKER_SCRIPT = """
import os, sys, time
from pathlib import Path

from pile_drake.util.executor import LocalExecutor


def sleeper(item):
    folder = Path(sys.argv[1])
    (folder / f"{item}.tmp").write_text(str(os.getpid()))
    os.replace(folder / f"{item}.tmp", folder / f"{item}.pid")
    time.sleep(120)
    return item


if __name__ == "__main__":
    for _ in LocalExecutor(2).map_unordered(sleeper, range(2)):
        pass
"""


def alive(pid):
    """Whether ``pid`` runs: a zombie (exited, not yet reaped by whoever adopted it) is not."""
    try:
        state = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False
    return state not in ("Z", "X")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_pool_workers_die_with_a_killed_parent(tmp_path):
    script = tmp_path / "pool.py"
    script.write_text(WORKER_SCRIPT)
    proc = subprocess.Popen([sys.executable, str(script), str(tmp_path)])
    pids = []
    try:
        deadline = time.monotonic() + 60
        while len(pids) < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
            pids = [int(p.read_text()) for p in sorted(tmp_path.glob("*.pid"))]
        assert len(pids) == 2, "both workers should have started their task"
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        deadline = time.monotonic() + 5
        while any(alive(pid) for pid in pids) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(alive(pid) for pid in pids), "the workers outlived their killed parent"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pid in pids:  # without the fix, the orphans this test started
            if alive(pid):
                os.kill(pid, signal.SIGKILL)


def _slow_square(x):
    import time

    time.sleep(0.5)
    return x * x


def test_stopping_a_map_part_way_drops_the_queued_items_and_ends_the_workers():
    import time

    executor = LocalExecutor(2)
    results = executor.map_unordered(_slow_square, range(40))
    first = [next(results) for _ in range(2)]
    started = time.monotonic()
    results.close()  # what an interrupted consumer does (KeyboardInterrupt unwinds through it)
    assert time.monotonic() - started < 5, "the queued items ran for nobody"
    assert sorted(x * x for x, _ in first) == sorted(r for _, r in first)


def test_ray_addresses_are_read_as_host_and_port():
    from pile_drake.util.executor import _host_port

    assert _host_port("10.0.0.5:6380") == ("10.0.0.5", 6380)
    assert _host_port("head.example.org") == ("head.example.org", 6379)  # ray start's GCS port
    assert _host_port("[::1]:7000") == ("::1", 7000)
    assert _host_port("ray://head:10002") == ("head", 10002)
    assert _host_port("ray://head") == ("head", 10001)  # the Ray client's port
    for bad in ("http://head:80", ":6379", "head:port"):
        with pytest.raises(ValueError, match="not an address"):
            _host_port(bad)


def test_a_ray_address_is_probed_before_ray_starts():
    import socket

    from pile_drake.util.executor import probe_ray_address

    with socket.socket() as server:  # something listening: the probe lets ray.init try it
        server.bind(("127.0.0.1", 0))
        server.listen()
        port = server.getsockname()[1]
        probe_ray_address(f"127.0.0.1:{port}")
    # the same port, closed now: refused at once, naming the address
    started = time.monotonic()
    with pytest.raises(ValueError, match=rf"--ray-address '127.0.0.1:{port}': no Ray cluster answers there"):
        probe_ray_address(f"127.0.0.1:{port}")
    assert time.monotonic() - started < 5
    with pytest.raises(ValueError, match="'no-such-host.invalid' does not resolve"):
        probe_ray_address("no-such-host.invalid:6379")


@pytest.mark.slow  # Ray starts in ~10 s: run with -m slow
def test_a_ray_worker_that_dies_mid_task_loses_only_that_task_which_runs_again(tmp_path):
    import ray

    from pile_drake.util.executor import RayExecutor

    def dies_once(item):  # by value to Ray's workers (a test module is not importable there)
        """A task whose worker process dies the first time it runs it (as a node lost mid-task)."""
        import os
        from pathlib import Path

        marker, value = item
        if not Path(marker).exists():
            Path(marker).write_text("died")
            os._exit(1)
        return value * 2

    executor = RayExecutor("local", num_cpus=2)
    try:
        items = [(str(tmp_path / f"died_{i}"), i) for i in range(4)]
        results = dict(executor.map_unordered(dies_once, items))
    finally:
        ray.shutdown()
    assert {item[1]: r for item, r in results.items()} == {0: 0, 1: 2, 2: 4, 3: 6}
    assert all((tmp_path / f"died_{i}").read_text() == "died" for i in range(4))  # each died once, then ran

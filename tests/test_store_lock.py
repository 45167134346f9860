"""One writer at a time: a store held by another process refuses a second collection and
every reader, and is free again the moment that process dies, however it dies."""

import fcntl
import os
import signal
import subprocess
import sys
import threading

import pytest

from pile_drake.cli import main as cli_main
from pile_drake.data.collect import CollectConfig
from pile_drake.data.dataset import PushDataset, collect
from pile_drake.data.store_lock import StoreBusy, check_not_written, lock_file, writing

CONFIG = dict(kind="push-frame", samples=20, resolution=8, chunk=10, carrots_min=30, carrots_max=50)
COLLECT = ["collect", "--kind", "push-frame", "--samples", "20", "--chunk", "10", "--carrots", "30-50"]
COLLECT += ["--resolution", "8", "--no-progress"]
HOLD = "import sys, time\nfrom pile_drake.data.store_lock import writing\nwith writing(sys.argv[1]):\n"
HOLD += "    print('held', flush=True)\n    time.sleep(60)\n"


@pytest.fixture
def held(tmp_path):
    """(path, process): another process holds the writer's lock of the store at ``path``,
    a collection stopped after its first chunk."""
    path = tmp_path / "held.zarr"

    class Stop(Exception):
        pass

    def stop(k):
        raise Stop

    with pytest.raises(Stop):
        collect(CollectConfig(**CONFIG), path, progress=False, on_chunk=stop)
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(path)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    yield path, proc
    proc.kill()
    proc.wait()


def test_a_store_being_written_refuses_a_second_writer_and_readers(held, tmp_path, capsys):
    path, proc = held
    assert cli_main([*COLLECT, "--out", str(path)]) == 2
    busy = f"'{path}' is being written by another process (pid {proc.pid}); wait for it to finish"
    assert capsys.readouterr().err.strip() == f"pile-drake: error: --out {busy}, or collect into another --out"
    for argv in (
        ["fit", "--data", str(path), "--out", str(tmp_path / "m")],
        ["fit", "--data", str(path), "--out", str(tmp_path / "m"), "--partial"],
        ["evaluate", "prediction", "--models", "identity", "--test", str(path), "--partial"],
    ):
        assert cli_main(argv) == 2
        assert capsys.readouterr().err.strip() == f"pile-drake: error: dataset {busy}"
    assert PushDataset(path).chunks_written == 1  # nothing was written by the refused collection


def test_a_killed_writer_leaves_no_lock_and_collect_resumes(held, tmp_path, capsys):
    path, proc = held
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert lock_file(path).exists()  # the file stays behind, its lock went with the process
    check_not_written(path)
    assert cli_main([*COLLECT, "--out", str(path)]) == 0
    assert not lock_file(path).exists()
    reference = collect(CollectConfig(**CONFIG), tmp_path / "reference.zarr", progress=False)
    assert PushDataset(path).digest() == PushDataset(reference).digest()


def test_two_writers_of_a_new_store_never_race(tmp_path):
    path = tmp_path / "new.zarr"
    with writing(path):
        assert lock_file(path).read_text().strip() == str(os.getpid())
        with pytest.raises(StoreBusy, match=f"'{path}' is being written by another process \\(pid {os.getpid()}\\)"):
            collect(CollectConfig(**CONFIG), path, progress=False)
        with pytest.raises(StoreBusy):
            check_not_written(path)
        assert sorted(p.name for p in tmp_path.iterdir()) == [".new.zarr.lock"]  # no .creating folder, no store
    assert list(tmp_path.iterdir()) == []  # a writer that finishes removes its lock file
    check_not_written(path)


def test_a_writer_waits_out_a_reader_checking(tmp_path):
    path = tmp_path / "s.zarr"
    with writing(path):
        pass
    lock_file(path).touch()
    fd = os.open(lock_file(path), os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_SH)  # a reader in the middle of its check
    threading.Timer(0.1, os.close, [fd]).start()
    with writing(path):
        assert lock_file(path).read_text().strip() == str(os.getpid())

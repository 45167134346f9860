"""Ctrl-C and SIGTERM: the command stops with one line and exit code 130, and keeps what was
finished (real processes, signalled part-way)."""

import json
import signal
import subprocess
import sys
import time

import pytest

CLI = [sys.executable, "-m", "pile_drake.cli"]


def signal_when(argv, sig, ready, cwd, timeout=120):
    """Start ``pile-drake argv``, send ``sig`` once ``ready(stderr so far)`` holds, return
    (exit code, stderr)."""
    log = cwd / "stderr.txt"
    with open(log, "w") as err:
        proc = subprocess.Popen([*CLI, *argv], stdout=subprocess.DEVNULL, stderr=err, text=True, cwd=cwd)
        deadline = time.monotonic() + timeout
        while not ready(log.read_text()) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        assert proc.poll() is None, "the command finished before it could be interrupted"
        proc.send_signal(sig)
        proc.wait(timeout=60)
    text = log.read_text()
    log.unlink()
    return proc.returncode, text


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_run_writes_the_finished_pushes_marked_partial(tmp_path, sig):
    import re

    out = tmp_path / "run.json"
    # the progress bar says when pushes have finished: interrupt after the third
    code, err = signal_when(
        ["run", "--pushes", "500", "--carrots", "30", "--json", str(out)],
        sig,
        lambda text: re.search(r"\b([3-9]|\d\d+)/500", text),
        tmp_path,
    )
    assert code == 130 and "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("pile-drake: interrupted: after ")
    r = json.loads(out.read_text())
    assert r["partial"] is True and 0 < len(r["steps"]) < 500
    assert [s["k"] for s in r["steps"]] == list(range(len(r["steps"])))  # whole pushes only
    assert not list(tmp_path.glob("*.tmp"))


def test_an_interrupted_collection_keeps_its_chunks_and_resumes(tmp_path):
    store = tmp_path / "c.zarr"
    argv = [
        "collect",
        "--kind",
        "random",
        "--samples",
        "120",
        "--chunk",
        "10",
        "--resolution",
        "8",
        "--carrots",
        "30-40",
        "--no-progress",
        "--out",
        str(store),
    ]

    def some_chunks(_):
        import zarr

        try:
            return int(zarr.open_group(str(store), mode="r")["chunk_done"][:].sum()) >= 3
        except Exception:  # not created yet
            return False

    code, err = signal_when(argv, signal.SIGTERM, some_chunks, tmp_path)
    assert code == 130 and "Traceback" not in err
    assert "rerun the same command" in err
    kept = int(err.split("interrupted: ")[1].split(" of ")[0])
    assert 3 <= kept < 12  # the chunks written before the signal are kept
    done = subprocess.run([*CLI, *argv], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0 and "120 random pairs" in done.stdout

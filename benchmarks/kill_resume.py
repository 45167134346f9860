"""Fault injection: SIGKILL ``pile-drake collect``, ``fit`` and ``train`` at random moments,
rerun each to completion, and check that the result is exactly an uninterrupted run's.

    python benchmarks/kill_resume.py [--kills 10] [--seed 0] [--quick] [--only collect,fit,train] [--verbose]

For each command it runs an uninterrupted reference twice (they must agree; the faster
one's wall time sets the kill delays), then ``--kills`` times: starts the same command in
a fresh folder as a subprocess (``python -m pile_drake.cli ...``), SIGKILLs it (the
process only, not its group) after a delay drawn uniformly from 5-95 % of that wall time
(a seeded numpy Generator), then reruns the same command in that folder to completion and
compares:

- ``collect`` (push-frame, 60 samples at 8x8 in 12 chunks of 5, 2 pool workers): the
  resumed store's ``PushDataset.digest()``;
- ``fit`` (nnls, 2 pool workers, on a 300-sample 8x8 push-frame store made once): every
  bin's matrix of ``SwitchedLinearModel.load``, exactly (fit does not resume: the rerun
  starts again, and must overwrite whatever the kill left);
- ``train`` (dvf-original at 16x16, on the first 200 pairs of a random store made once,
  12 epochs x 1 round, batch 16): every tensor of ``<out>.safetensors``, exactly (train
  resumes from ``<out>.ckpt/``).

After each kill, and before the rerun, it also checks what the kill left: the killed
command's pool workers must be gone within 5 s ("orphans"), and an output that claims to
be finished (a collection marked complete, a model or weights that load) must already
equal the reference ("bad leftovers"); a truncated or half-written one must refuse to load.
"mid-work" counts the kills that hit a command still running with its output not yet
finished (a kill after the command exited tests nothing); "progress at kill" is the range
of chunks written / model written / epochs checkpointed the kills left. Prints one row per
command; exits 1 if any rerun differs, any leftover is bad, any worker outlived a kill or
the two references differ.
``--quick`` is 3 kills per command. On 2 cores the default run takes about 10 minutes.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

CLI = [sys.executable, "-m", "pile_drake.cli"]
COLLECT_CHUNKS = 12
TRAIN_EPOCHS = 12


def collect_command(out: Path, kind: str, samples: int, seed: int, resolution: int, chunk: int) -> list[str]:
    """``pile-drake collect`` of ``samples`` ``kind`` samples (30-60 carrots, 2 workers)."""
    return [
        *CLI,
        "collect",
        "--kind",
        kind,
        "--samples",
        str(samples),
        "--seed",
        str(seed),
        "--resolution",
        str(resolution),
        "--chunk",
        str(chunk),
        "--carrots",
        "30-60",
        "--workers",
        "2",
        "--out",
        str(out),
        "--no-progress",
    ]


def children(pid: int) -> list[int]:
    """The live processes whose parent is ``pid`` (from /proc; empty elsewhere)."""
    found = []
    for entry in Path("/proc").iterdir() if Path("/proc").is_dir() else []:
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] not in ("Z", "X"):
                found.append(int(entry.name))
    return found


def alive(pid: int) -> bool:
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except (OSError, IndexError):
        return False


class Collect:
    name = "collect"

    def __init__(self, data: Path):
        pass

    def command(self, folder: Path) -> list[str]:
        return collect_command(folder / "c.zarr", "push-frame", 5 * COLLECT_CHUNKS, seed=3, resolution=8, chunk=5)

    def result(self, folder: Path):
        from pile_drake.data.dataset import PushDataset

        return PushDataset(folder / "c.zarr").digest()

    def finished_result(self, folder: Path):
        """The result if the output says it is finished, else None."""
        from pile_drake.data.dataset import PushDataset

        try:  # a store the kill cut short while creating it is not a dataset yet
            data = PushDataset(folder / "c.zarr")
        except (ValueError, FileNotFoundError):
            return None
        return data.digest() if data.complete else None

    def progress(self, folder: Path) -> int:
        import zarr

        try:
            return int(zarr.open_group(str(folder / "c.zarr"), mode="r")["chunk_done"][:].sum())
        except Exception:
            return 0

    def progress_text(self, lo: int, hi: int) -> str:
        return f"{lo}-{hi}/{COLLECT_CHUNKS} chunks"

    @staticmethod
    def equal(a, b) -> bool:
        return a == b


class Fit:
    name = "fit"

    def __init__(self, data: Path):
        self.data = data / "fit.zarr"
        run(collect_command(self.data, "push-frame", 300, seed=4, resolution=8, chunk=25))

    def command(self, folder: Path) -> list[str]:
        return [
            *CLI,
            "fit",
            "--data",
            str(self.data),
            "--method",
            "nnls",
            "--workers",
            "2",
            "--out",
            str(folder / "m.npz"),
            "--no-progress",
        ]

    def result(self, folder: Path):
        from pile_drake.foresight.switched_linear.model import SwitchedLinearModel

        model = SwitchedLinearModel.load(folder / "m.npz")
        return [m.toarray() if hasattr(m, "toarray") else np.asarray(m) for m in model.matrices]

    def finished_result(self, folder: Path):
        if not (folder / "m.npz").exists():
            return None
        try:  # a model whose file or sidecar the kill cut short must refuse to load
            return self.result(folder)
        except (ValueError, FileNotFoundError):
            return None

    def progress(self, folder: Path) -> int:
        return int((folder / "m.npz").exists())

    def progress_text(self, lo: int, hi: int) -> str:
        return {(0, 0): "no model", (1, 1): "model written"}.get((lo, hi), "no model / model written")

    @staticmethod
    def equal(a, b) -> bool:
        return len(a) == len(b) and all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, b))


class Train:
    name = "train"

    def __init__(self, data: Path):
        self.data = data / "train.zarr"
        run(collect_command(self.data, "random", 200, seed=5, resolution=16, chunk=25))

    def command(self, folder: Path) -> list[str]:
        return [
            *CLI,
            "train",
            "dvf-original",
            "--data",
            str(self.data),
            "--out",
            str(folder / "o"),
            "--epochs",
            str(TRAIN_EPOCHS),
            "--restarts",
            "1",
            "--batch-size",
            "16",
            "--max-samples",
            "200",
            "--no-progress",
        ]

    def result(self, folder: Path):
        from safetensors.numpy import load_file

        return load_file(str(folder / "o.safetensors"))

    def finished_result(self, folder: Path):
        from pile_drake.foresight.dvf import load_dvf_net

        if not (folder / "o.safetensors").exists():
            return None
        try:  # weights without their sidecar, or cut short, must refuse to load
            load_dvf_net(folder / "o")
        except (ValueError, FileNotFoundError):
            return None
        return self.result(folder)

    def progress(self, folder: Path) -> int:
        import json

        try:
            return int(json.loads((folder / "o.ckpt" / "net.json").read_text())["epochs_done"])
        except (OSError, ValueError, KeyError):
            return 0

    def progress_text(self, lo: int, hi: int) -> str:
        return f"{lo}-{hi}/{TRAIN_EPOCHS} epochs"

    @staticmethod
    def equal(a, b) -> bool:
        return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def run(cmd: list[str], timeout: float = 600) -> float:
    """Run ``cmd`` to completion; its wall time. A failure raises, with its error output."""
    t = time.perf_counter()
    done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, timeout=timeout)
    if done.returncode:
        raise RuntimeError(
            f"exit {done.returncode}: {done.stderr.strip().splitlines()[-1] if done.stderr.strip() else ''}"
        )
    return time.perf_counter() - t


def kill_after(cmd: list[str], delay: float) -> tuple[bool, list[int], int]:
    """Start ``cmd``, SIGKILL it after ``delay`` s; (whether it was still running, its
    children at the kill, how many of them were still alive 5 s later)."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + delay
    kids: set[int] = set()
    while time.monotonic() < deadline and proc.poll() is None:
        kids.update(children(proc.pid))  # pool workers come and go: remember every one
        time.sleep(min(0.2, max(0.0, deadline - time.monotonic())))
    running = proc.poll() is None
    if running:
        kids.update(children(proc.pid))
        kids = {k for k in kids if alive(k)}
        proc.send_signal(signal.SIGKILL)
    proc.wait()
    gone_by = time.monotonic() + 5
    while any(alive(k) for k in kids) and time.monotonic() < gone_by:
        time.sleep(0.05)
    orphans = [k for k in kids if alive(k)]
    for k in orphans:  # leave nothing running
        os.kill(k, signal.SIGKILL)
    return running, sorted(kids), len(orphans)


def trial_rows(case, kills: int, rng: np.random.Generator, work: Path, verbose: bool = False) -> dict:
    # Two uninterrupted runs: they must agree (else no rerun could), and the faster one is
    # the typical run time (the other one may have shared the cores with something else).
    times, results = [], []
    for k in range(2):
        ref_dir = work / f"{case.name}-reference{k}"
        ref_dir.mkdir()
        times.append(run(case.command(ref_dir)))
        results.append(case.result(ref_dir))
    reference, ref_time = results[0], min(times)
    row = {
        "case": case,
        "command": case.name,
        "kills": kills,
        "mid_work": 0,
        "equal": 0,
        "bad_leftovers": 0,
        "orphans": 0,
        "failed": 0,
        "rerun_max": 0.0,
        "reference": ref_time,
        "progress": [],
        "reproducible": case.equal(*results),
    }
    for i in range(kills):
        folder = work / f"{case.name}-{i}"
        folder.mkdir()
        delay = float(rng.uniform(0.05, 0.95)) * ref_time
        running, _, orphans = kill_after(case.command(folder), delay)
        left = case.finished_result(folder)
        row["orphans"] += orphans
        row["mid_work"] += running and left is None
        row["progress"].append(case.progress(folder))
        if left is not None and not case.equal(left, reference):
            row["bad_leftovers"] += 1
        try:
            rerun = run(case.command(folder), timeout=max(600, 20 * ref_time))
        except (RuntimeError, subprocess.TimeoutExpired) as err:
            row["failed"] += 1
            outcome = f"rerun FAILED ({err})"
        else:
            row["rerun_max"] = max(row["rerun_max"], rerun)
            equal = case.equal(case.result(folder), reference)
            row["equal"] += equal
            outcome = f"rerun {rerun:.1f} s, {'equal' if equal else 'DIFFERENT'}"
        if verbose:
            print(
                f"{case.name} kill {i}: after {delay:.1f} s, {'running' if running else 'already exited'}, "
                f"{case.progress_text(row['progress'][-1], row['progress'][-1])} left"
                f"{', finished output' if left is not None else ''}, {orphans} orphans; {outcome}",
                flush=True,
            )
    return row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--kills", type=int, default=10, help="kills per command (default 10)")
    parser.add_argument("--quick", action="store_true", help="3 kills per command")
    parser.add_argument("--seed", type=int, default=0, help="seed of the kill delays")
    parser.add_argument("--only", default="collect,fit,train", help="comma-separated commands to test")
    parser.add_argument("--verbose", action="store_true", help="a line per kill")
    args = parser.parse_args()
    kills = 3 if args.quick else args.kills
    rng = np.random.default_rng(args.seed)
    cases = {"collect": Collect, "fit": Fit, "train": Train}
    names = [n.strip() for n in args.only.split(",") if n.strip()]
    rows = []
    with tempfile.TemporaryDirectory(prefix="kill_resume_") as tmp:
        work = Path(tmp)
        data = work / "data"
        data.mkdir()
        for name in names:
            rows.append(trial_rows(cases[name](data), kills, rng, work, args.verbose))
    print(
        f"SIGKILL after U(5 %, 95 %) of the faster reference's wall time, then rerun; seed {args.seed}, {os.cpu_count()} cores"
    )
    print(
        f"{'command':>8} {'kills':>5} {'mid-work':>8} {'progress at kill':>24} {'equal after rerun':>17} "
        f"{'rerun failed':>12} {'bad leftovers':>13} {'orphans':>7} {'reference (s)':>13} {'max rerun (s)':>13}"
    )
    for r in rows:
        case = r["case"]
        progress = case.progress_text(min(r["progress"]), max(r["progress"])) if r["progress"] else "-"
        print(
            f"{r['command']:>8} {r['kills']:>5} {r['mid_work']:>8} {progress:>24} {r['equal']:>10} of {r['kills']:<4} "
            f"{r['failed']:>12} {r['bad_leftovers']:>13} {r['orphans']:>7} {r['reference']:>13.1f} {r['rerun_max']:>13.1f}"
        )
    for r in rows:
        if not r["reproducible"]:
            print(f"{r['command']}: two uninterrupted runs of the same command differ")
    failed = any(r["equal"] < r["kills"] or r["bad_leftovers"] or r["orphans"] or not r["reproducible"] for r in rows)
    print("FAIL" if failed else "every rerun equals its reference; nothing the kills left was wrong or still running")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

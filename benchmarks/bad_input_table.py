"""Bad input and interrupts, as a user meets them: every case of tests/cli_cases.py run as
a real ``pile-drake`` process, then Ctrl-C / SIGTERM sent to long commands part-way.
Prints a markdown table: the command, the exit code, the one line it printed, and
whether that is what the case expects.

    python benchmarks/bad_input_table.py [--only-faults] [--markdown table.md]

Exits non-zero if any case did not behave as expected.
"""

from __future__ import annotations

import argparse
import json
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from cli_cases import CASES, command, make_files  # noqa: E402

CLI = [sys.executable, "-m", "pile_drake.cli"]


def last_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    return lines[-1] if lines else ""


def bad_input_rows(files) -> list[tuple]:
    rows = []
    for what, _, code, pattern in CASES:
        argv = command((what, _, code, pattern), files)
        proc = subprocess.run([*CLI, *argv], capture_output=True, text=True)
        line = last_line(proc.stderr)
        ok = proc.returncode == code and "Traceback" not in proc.stderr and re.search(pattern, line) is not None
        rows.append(
            (
                what,
                "pile-drake " + " ".join(argv).replace(str(Path(files["folder"]).parent) + "/", ""),
                proc.returncode,
                line,
                ok,
            )
        )
    return rows


def interrupt(argv, sig, after_s: float, folder: Path):
    proc = subprocess.Popen([*CLI, *argv], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=folder)
    time.sleep(after_s)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, last_line(err)


def fault_rows(folder: Path) -> list[tuple]:
    rows = []
    out = folder / "run.json"
    for sig in (signal.SIGINT, signal.SIGTERM):
        # 3,000 pushes: minutes, so that the signal comes mid-run on a fast machine too
        code, line = interrupt(["run", "--pushes", "3000", "--no-progress", "--json", str(out)], sig, 9.0, folder)
        partial = out.exists() and json.loads(out.read_text()).get("partial") is True
        rows.append(
            (
                f"{sig.name} during run",
                f"pile-drake run --pushes 3000 --json run.json, {sig.name} after 9 s",
                code,
                line,
                code == 130 and partial and "marked partial" in line,
            )
        )
        out.unlink(missing_ok=True)
    sweep = folder / "sweep.json"
    for sig in (signal.SIGINT, signal.SIGTERM):  # the local pool: both the same
        argv = ["sweep", "--seeds", "0-400", "--pushes", "10", "--carrots", "40", "--workers", "2"]
        code, line = interrupt([*argv, "--no-progress", "--json", str(sweep)], sig, 25.0, folder)
        partial = sweep.exists() and json.loads(sweep.read_text()).get("partial") is True
        rows.append(
            (
                f"{sig.name} during sweep",
                f"pile-drake sweep --seeds 0-400 --workers 2 --json sweep.json, {sig.name} after 25 s",
                code,
                line,
                code == 130 and partial,
            )
        )
        sweep.unlink(missing_ok=True)
    store = folder / "c.zarr"
    collect = ["collect", "--kind", "random", "--samples", "400", "--chunk", "10", "--resolution", "16"]
    collect += ["--no-progress", "--out", str(store)]
    code, line = interrupt(
        collect,
        signal.SIGTERM,
        12.0,
        folder,
    )
    rows.append(
        (
            "SIGTERM during collect",
            "pile-drake collect --samples 400 --chunk 10, SIGTERM after 12 s",
            code,
            line,
            code == 130 and "chunks" in line and "rerun" in line,
        )
    )
    proc = subprocess.run(
        [*CLI, *collect],
        capture_output=True,
        text=True,
    )
    rows.append(
        (
            "rerun of the interrupted collect",
            "the same command again",
            proc.returncode,
            proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else last_line(proc.stderr),
            proc.returncode == 0 and "400 random pairs" in proc.stdout,
        )
    )
    # Last: Ray starts slowly (10 s here). ray.init had replaced the SIGTERM handler (exit 134
    # or 1, nothing written); the finished runs must be kept as on the local pool.
    ray_sweep = folder / "ray_sweep.json"
    code, line = interrupt(
        ["sweep", "--ray-address", "local", "--seeds", "0-200", "--pushes", "30", "--carrots", "30"]
        + ["--no-progress", "--json", str(ray_sweep)],
        signal.SIGTERM,
        25.0,
        folder,
    )
    partial = ray_sweep.exists() and json.loads(ray_sweep.read_text()).get("partial") is True
    rows.append(
        (
            "SIGTERM during a Ray sweep",
            "pile-drake sweep --ray-address local --seeds 0-200 --json ray_sweep.json, SIGTERM after 25 s",
            code,
            line,
            code == 130 and partial and "marked partial" in line,
        )
    )
    return rows + store_being_written_rows(folder)


def done_chunks(store: Path) -> int:
    """How many chunks of ``store`` are flagged done, read directly (0 while it has none)."""
    import zarr

    try:
        return int(zarr.open_group(str(store), mode="r")["chunk_done"][:].sum())
    except Exception:  # not created yet
        return 0


def store_being_written_rows(folder: Path) -> list[tuple]:
    """Datasets that are not whole (issue 30, part 4): a store another process is still
    collecting is refused by readers and by a second writer, naming that process; once it
    stopped, the partial store is refused unless --partial."""
    store = folder / "w.zarr"
    collect = ["collect", "--kind", "push-frame", "--samples", "400", "--chunk", "10", "--resolution", "16"]
    collect += ["--no-progress", "--out", str(store)]
    # Two collections into one new --out, started together: one holds the store, the other is refused.
    first, second = (
        subprocess.Popen([*CLI, *collect], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    )
    deadline = time.monotonic() + 60
    while first.poll() is None and second.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    refused, running = (first, second) if first.poll() is not None else (second, first)
    while done_chunks(store) < 2 and running.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)  # some chunks written, so that the store is partial once stopped
    line = last_line(refused.communicate(timeout=60)[1]) if refused.poll() is not None else "(still running)"
    rows = [
        (
            "two collects on one new --out",
            "pile-drake collect --out w.zarr, twice at once",
            refused.returncode,
            line,
            refused.returncode == 2 and f"(pid {running.pid})" in line and running.poll() is None,
        )
    ]
    holder = running.pid
    for what, argv in (
        ("fit on a store being collected", ["fit", "--data", str(store), "--out", str(folder / "m")]),
        (
            "fit --partial on a store being collected",
            ["fit", "--data", str(store), "--out", str(folder / "m"), "--partial"],
        ),
        (
            "evaluate on a store being collected",
            ["evaluate", "prediction", "--models", "identity", "--test", str(store)],
        ),
    ):
        proc = subprocess.run([*CLI, *argv], capture_output=True, text=True)
        line = last_line(proc.stderr)
        ok = proc.returncode == 2 and f"is being written by another process (pid {holder})" in line
        rows.append(
            (what, f"pile-drake {' '.join(argv[:2])} ... while collect --out w.zarr runs", proc.returncode, line, ok)
        )
    for proc in (running, refused):
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=120)
    fit = ["fit", "--data", str(store), "--out", str(folder / "m"), "--no-progress"]
    proc = subprocess.run([*CLI, *fit], capture_output=True, text=True)
    line = last_line(proc.stderr)
    rows.append(
        (
            "fit on the stopped, partial store",
            "pile-drake fit --data w.zarr, after SIGTERM to the collect",
            proc.returncode,
            line,
            proc.returncode == 2 and re.search(r"is partial: \d+ of 40 chunks .* pass --partial", line) is not None,
        )
    )
    proc = subprocess.run([*CLI, *fit, "--partial"], capture_output=True, text=True)
    line = last_line(proc.stderr)
    rows.append(
        (
            "fit --partial on it",
            "pile-drake fit --data w.zarr --partial",
            proc.returncode,
            line,
            proc.returncode == 0 and re.search(r"using \d+ of 400 pairs: \d+ of 40 chunks", line) is not None,
        )
    )
    return rows


def _sha(path) -> str:
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def path_rows(files) -> list[tuple]:
    """The user's own paths, kept as given (issue 30, part 1): commands that succeed."""
    folder = Path(files["folder"]).parent
    rows = []
    neighbour = folder / "model_v1.npz"
    before = _sha(neighbour)
    out = folder / "model_v1.5"
    proc = subprocess.run([*CLI, "fit", "--data", files["push"], "--out", str(out), "--no-progress"], **QUIET)
    line = last_line(proc.stdout).replace(str(folder) + "/", "")
    ok = proc.returncode == 0 and _sha(neighbour) == before and (folder / "model_v1.5.npz").is_file()
    rows.append(
        ("a dotted model name beside model_v1.npz", "pile-drake fit --out model_v1.5", proc.returncode, line, ok)
    )
    net = folder / "t_lr0.01"
    train = [*CLI, "train", "dvf-affine", "--data", files["push"], "--out", str(net), "--epochs", "1"]
    proc = subprocess.run([*train, "--restarts", "1", "--no-progress"], **QUIET)
    bins = sorted(p.name for p in folder.glob("t_lr0.01_bin*.safetensors"))
    line = last_line(proc.stdout).replace(str(folder) + "/", "")
    run = [*CLI, "run", "--model", "dvf-affine", "--model-path", str(net), "--resolution", "8", "--pushes", "1"]
    loads = subprocess.run([*run, "--no-progress"], **QUIET).returncode == 0
    rows.append(
        (
            "DVF-Affine bins of a dotted name, then run on it",
            "pile-drake train dvf-affine --out t_lr0.01; pile-drake run --model-path t_lr0.01",
            proc.returncode,
            f"{line}; {len(bins)} bin files; the run {'loads it' if loads else 'FAILED'}",
            proc.returncode == 0 and len(bins) == 5 and loads,
        )
    )
    return rows


def full_disk_rows(files) -> list[tuple]:
    """A full disk mid-work (ENOSPC), on a small tmpfs in a mount namespace of its own:
    exit 2, one line naming the path. Needs root and unshare; skipped (no rows) without."""
    import os
    import shutil

    if os.geteuid() != 0 or shutil.which("unshare") is None:
        return []
    rows = []
    cases = [
        (
            "collect",
            "256k",
            False,
            ["collect", "--kind", "random", "--samples", "300", "--chunk", "10"]
            + ["--resolution", "16", "--no-progress", "--out", "{d}/c.zarr"],
        ),
        ("fit", "64k", True, ["fit", "--data", files["push"], "--out", "{d}/model", "--no-progress"]),
        ("run --images", "64k", True, ["run", "--pushes", "2", "--no-progress", "--images", "{d}/seq.png"]),
    ]
    for what, size, fill, argv in cases:
        with tempfile.TemporaryDirectory() as d:
            filled = f"dd if=/dev/zero of={d}/fill bs=4k count=100000 2>/dev/null; " if fill else ""
            command = " ".join(f"'{a.format(d=d)}'" for a in [*CLI, *argv])
            script = f"mount -t tmpfs -o size={size} tmpfs {d} && {filled}exec {command}"
            proc = subprocess.run(["unshare", "-m", "sh", "-c", script], **QUIET)
            line = last_line(proc.stderr).replace(d + "/", "")
            ok = (
                proc.returncode == 2
                and "no space left on the device writing" in line
                and "Traceback" not in proc.stderr
            )
            rows.append(
                (
                    f"a full disk during {what}",
                    f"pile-drake {' '.join(argv).format(d='FULL')}",
                    proc.returncode,
                    line,
                    ok,
                )
            )
    return rows


QUIET = {"capture_output": True, "text": True}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only-faults", action="store_true", help="skip the bad-input cases")
    parser.add_argument("--markdown", help="also write the table to this file")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "cases"
        folder.mkdir()
        files = make_files(folder)
        rows = [] if args.only_faults else bad_input_rows(files) + path_rows(files) + full_disk_rows(files)
        rows += fault_rows(Path(tmp))
    table = ["| # | case | command | exit | message | as expected |", "|---|---|---|---|---|---|"]
    for i, (what, cmd, code, line, ok) in enumerate(rows, 1):
        table.append(f"| {i} | {what} | `{cmd}` | {code} | {line.replace('|', '/')} | {'yes' if ok else '**NO**'} |")
    text = "\n".join(table)
    print(text)
    bad = [r for r in rows if not r[-1]]
    print(f"\n{len(rows) - len(bad)} of {len(rows)} cases as expected")
    if args.markdown:
        Path(args.markdown).write_text(text + "\n")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()

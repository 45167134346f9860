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
        code, line = interrupt(["run", "--pushes", "300", "--no-progress", "--json", str(out)], sig, 9.0, folder)
        partial = out.exists() and json.loads(out.read_text()).get("partial") is True
        rows.append(
            (
                f"{sig.name} during run",
                f"pile-drake run --pushes 300 --json run.json, {sig.name} after 9 s",
                code,
                line,
                code == 130 and partial and "marked partial" in line,
            )
        )
        out.unlink(missing_ok=True)
    sweep = folder / "sweep.json"
    code, line = interrupt(
        [
            "sweep",
            "--seeds",
            "0-40",
            "--pushes",
            "5",
            "--carrots",
            "40",
            "--workers",
            "2",
            "--no-progress",
            "--json",
            str(sweep),
        ],
        signal.SIGINT,
        25.0,
        folder,
    )
    partial = sweep.exists() and json.loads(sweep.read_text()).get("partial") is True
    rows.append(
        (
            "SIGINT during sweep",
            "pile-drake sweep --seeds 0-40 --workers 2 --json sweep.json, SIGINT after 25 s",
            code,
            line,
            code == 130 and partial,
        )
    )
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
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only-faults", action="store_true", help="skip the bad-input cases")
    parser.add_argument("--markdown", help="also write the table to this file")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "cases"
        folder.mkdir()
        rows = [] if args.only_faults else bad_input_rows(make_files(folder))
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

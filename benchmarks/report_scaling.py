"""The report on 1 and 2 local workers and on a local Ray of 2 CPUs: wall time, CPU time,
tasks, and the cost model's projection (``pile-drake report --plan``) beside what each
run took; then the projected time of the full report on 64 CPUs.

Each run is the command a user types (``pile-drake report --quick ...``), in a fresh
work folder, so every run does all of its work; the projection is the one the run
printed and recorded before its work (``results.json``'s ``plan``), the measured figures
the ones it recorded after (``measured``). The heavy section is the planning study of the
full report at 2 seeds (every model and condition), run with ``--section`` into the
quick report's results.

    python benchmarks/report_scaling.py                 # ~1.5 h on 2 cores: everything
    python benchmarks/report_scaling.py --runs w2,ray   # some of the runs (w1, w2, ray, heavy-w2, heavy-ray)
    python benchmarks/report_scaling.py --keep DIR      # keep every run's folder in DIR
    python benchmarks/report_scaling.py --keep DIR --reuse   # read the runs DIR holds whole, run the rest

It prints a table and writes it as markdown to benchmarks/results/report_scaling.md.
The aim: every projection within 25% of the measured wall time.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

RUNS = {
    "w1": ("quick report, 1 worker", ["--workers", "1"]),
    "w2": ("quick report, 2 workers", ["--workers", "2"]),
    "ray": ("quick report, Ray local 2 CPUs", ["--workers", "2", "--ray-address", "local"]),
    "heavy-w2": ("planning at 2 seeds, 2 workers", ["--workers", "2"]),
    "heavy-ray": ("planning at 2 seeds, Ray local 2 CPUs", ["--workers", "2", "--ray-address", "local"]),
}
HEAVY_SEEDS = 2


def heavy_config():
    """The full report's planning study at :data:`HEAVY_SEEDS` seeds of every row."""
    import dataclasses

    from pile_drake.report.config import ReportConfig

    cfg = ReportConfig.full()
    return dataclasses.replace(
        cfg,
        name=f"full, planning at {HEAVY_SEEDS} seeds",
        planning_seeds=HEAVY_SEEDS,
        planning_oracle_seeds=HEAVY_SEEDS,
        planning_compare=tuple((m, hs, min(n, HEAVY_SEEDS), sized) for m, hs, n, sized in cfg.planning_compare),
    )


HEAVY_SCRIPT = """
import sys, json
sys.path.insert(0, {root!r})
from benchmarks.report_scaling import heavy_config
from pile_drake.report.build import build_section
build_section(heavy_config(), "planning", {out!r}, {work!r}, workers={workers}, progress=False,
              command="report_scaling heavy", ray_address={ray!r})
"""


def run_quick(folder: Path, flags: list[str]) -> dict:
    cmd = [
        sys.executable,
        "-m",
        "pile_drake.cli",
        "report",
        "--quick",
        "--no-progress",
        "--out",
        str(folder / "out"),
        "--work",
        str(folder / "work"),
    ]
    return _timed(cmd + flags, folder)


def run_heavy(folder: Path, flags: list[str], base: Path) -> dict:
    out = folder / "out"
    if not (REUSE and (folder / "finished").is_file()):  # a finished run's results are its own
        (out / "results").mkdir(parents=True, exist_ok=True)
        (out / "results" / "results.json").write_bytes((base / "results" / "results.json").read_bytes())
    workers = int(flags[flags.index("--workers") + 1])
    ray = flags[flags.index("--ray-address") + 1] if "--ray-address" in flags else None
    script = HEAVY_SCRIPT.format(root=str(ROOT), out=str(out), work=str(folder / "work"), workers=workers, ray=ray)
    return _timed([sys.executable, "-c", script], folder, section="planning")


REUSE = False


def _timed(cmd: list[str], folder: Path, section: str | None = None) -> dict:
    done = folder / "finished"
    if REUSE and done.is_file():
        wall = float(done.read_text())
    else:
        folder.mkdir(parents=True, exist_ok=True)
        done.unlink(missing_ok=True)
        t = time.perf_counter()
        with open(folder / "log.txt", "w") as log:
            proc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=folder)
        wall = time.perf_counter() - t
        if proc.returncode:
            raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}): see {folder / 'log.txt'}")
        done.write_text(str(wall))
    r = json.loads((folder / "out" / "results" / "results.json").read_text())
    plan, measured = r["plan"]["sections"], r["measured"]["sections"]
    names = [section] if section else list(measured)
    return {
        "command_seconds": wall,
        "wall": sum(measured[s]["wall_seconds"] for s in names),
        "cpu": sum(measured[s]["cpu_seconds"] for s in names),
        "tasks": sum(measured[s]["tasks"] for s in names),
        "projected_wall": sum(plan[s]["wall_seconds"] for s in names),
        "projected_cpu": sum(plan[s]["cpu_seconds"] for s in names),
        "projected_tasks": sum(plan[s]["tasks"] for s in names),
        "per_section": {s: (measured[s]["wall_seconds"], plan[s]["wall_seconds"]) for s in names if s in plan},
    }


def full_on(cpus: int) -> tuple[float, float]:
    """(CPU seconds, wall seconds on ``cpus`` CPUs) of the full report with every section,
    from nothing."""
    from pile_drake.report.config import ReportConfig
    from pile_drake.report.plan import plan_report

    with tempfile.TemporaryDirectory() as d:
        plans = plan_report(ReportConfig.full(), Path(d) / "work", cpus)
        return sum(p.cpu_seconds for p in plans), sum(p.wall(cpus) for p in plans)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", default=",".join(RUNS), help=f"a comma list of {', '.join(RUNS)}")
    p.add_argument("--keep", help="a folder to keep every run's out and work folders in")
    p.add_argument("--reuse", action="store_true", help="with --keep: a run that finished there is read, not run")
    a = p.parse_args(argv)
    wanted = [r.strip() for r in a.runs.split(",") if r.strip()]
    unknown = [r for r in wanted if r not in RUNS]
    if unknown:
        p.error(f"unknown runs {', '.join(unknown)}; runs: {', '.join(RUNS)}")
    global REUSE
    REUSE = a.reuse and bool(a.keep)
    root = Path(a.keep) if a.keep else Path(tempfile.mkdtemp(prefix="report_scaling_"))
    print(f"runs in {root} ({os.cpu_count()} cores)", flush=True)
    rows = {}
    base = None
    for key in wanted:
        what, flags = RUNS[key]
        print(f"{what} ...", flush=True)
        if key.startswith("heavy"):
            if base is None:
                base = root / "base" / "out"
                if not (base / "results" / "results.json").is_file():  # any complete report to add the section to
                    base.parent.mkdir(parents=True, exist_ok=True)
                    (base / "results").mkdir(parents=True, exist_ok=True)
                    (base / "results" / "results.json").write_bytes(
                        (ROOT / "docs" / "results" / "results.json").read_bytes()
                    )
            rows[key] = run_heavy(root / key, flags, base)
        else:
            rows[key] = run_quick(root / key, flags)
        r = rows[key]
        print(
            f"  {r['wall']:.0f} s wall, {r['cpu']:.0f} CPU-s, {r['tasks']} tasks; projected {r['projected_wall']:.0f} s "
            f"({r['wall'] / r['projected_wall']:.2f}x)",
            flush=True,
        )
    cpu, wall64 = full_on(64)
    _, wall2 = full_on(2)
    lines = [
        "| run | wall (measured) | projected | measured / projected | CPU-s (measured) | CPU-s (projected) | tasks "
        "(measured / planned) |",
        "|---|---|---|---|---|---|---|",
    ]
    for key, r in rows.items():
        ratio = r["wall"] / r["projected_wall"]
        lines.append(
            f"| {RUNS[key][0]} | {r['wall']:.0f} s | {r['projected_wall']:.0f} s | {ratio:.2f}"
            f"{'' if abs(ratio - 1) <= 0.25 else ' (outside 25%)'} | {r['cpu']:.0f} | {r['projected_cpu']:.0f} | "
            f"{r['tasks']} / {r['projected_tasks']} |"
        )
    if "w1" in rows and "w2" in rows:
        lines += ["", f"2 workers against 1: {rows['w1']['wall'] / rows['w2']['wall']:.2f}x faster (wall)."]
    if "w2" in rows and "ray" in rows:
        lines += [
            f"Ray local (2 CPUs) against the local pool of 2: {rows['ray']['wall'] / rows['w2']['wall']:.2f}x the wall time."
        ]
    lines += [
        "",
        f"The full report with every section, from nothing, projected: {cpu / 3600:.1f} CPU-hours; "
        f"{wall2 / 3600:.1f} h on 2 workers, {wall64 / 3600:.2f} h on 64 CPUs.",
        "",
        "Per section, measured / projected wall seconds:",
        "",
    ]
    for key, r in rows.items():
        lines.append(
            f"- {RUNS[key][0]}: " + ", ".join(f"{s} {m:.0f}/{pj:.0f}" for s, (m, pj) in r["per_section"].items())
        )
    text = "\n".join(lines)
    print(text)
    from benchmarks.timing import write_result_page

    write_result_page(
        "report_scaling", "Report scaling", f"python benchmarks/report_scaling.py --runs {','.join(wanted)}", text
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

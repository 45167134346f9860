"""The paper's stuck claim on every engine, now: DVF-Original beside the switched-linear and
object-centric models in closed loop on the pymunk pile (raster camera), on Drake's
multibody pile (rendered camera) and with the iiwa and the rendered camera, measured as the
report measures it (``report/stuck.py``): per setup and model, the longest streak of one
push repeated while no piece moved 1 mm before the pile converged, the runs that end in
one (their last 3 pushes), and the final / initial ``V_true`` of those runs against the
rest. The report's own numbers need its loops run again (hours; a kept run from before the
streaks were recorded is run again); this is the same measurement at a size one session
affords.

    python benchmarks/stuck_every_engine.py [--workers 2] [--seeds 3] [--pushes 15]   # ~15 min on 2 cores

Prints the table and the claims-table row, and writes both to
benchmarks/results/stuck_every_engine.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

MODELS = ("dvf-original", "linear", "object-centric")


def jobs(seeds: int, pushes: int) -> list[tuple[str, dict]]:
    """``(setup, scenario)`` of every loop: the multibody pile and the arm at fewer seeds
    and pushes (a multibody DVF push costs about 20 s on a worker)."""
    from pile_drake.report.common import scenario
    from pile_drake.scenario import ClosedLoopScenario, arm_scenario

    out = []
    for model in MODELS:
        for s in range(seeds):
            out.append(("pymunk", scenario(carrots=100, model=model, seed=s, pushes=pushes)))
        for s in range(max(1, seeds - 1)):
            out.append(
                (
                    "multibody, rendered camera",
                    scenario(
                        carrots=100,
                        model=model,
                        seed=s,
                        pushes=max(1, pushes * 2 // 3),
                        plant="multibody",
                        camera="rendered",
                    ),
                )
            )
        out.append(
            (
                "pymunk, arm and rendered camera",
                arm_scenario(ClosedLoopScenario(model=model, seed=0, pushes=max(1, pushes // 2))).to_dict(),
            )
        )
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--pushes", type=int, default=15)
    a = p.parse_args(argv)
    from pile_drake.report.cached_runs import run_shipped_loops
    from pile_drake.report.common import STUCK_METHOD, fmt, stuck_cell, summary_row
    from pile_drake.report.stuck import claim
    from pile_drake.util.executor import LocalExecutor

    todo = jobs(a.seeds, a.pushes)
    t = time.perf_counter()
    results = run_shipped_loops([s for _, s in todo], LocalExecutor(a.workers), "stuck loops", True)
    wall = time.perf_counter() - t
    by_setup: dict[str, dict[str, list]] = {}
    for (setup, job), r in zip(todo, results, strict=True):
        by_setup.setdefault(setup, {}).setdefault(job["model"], []).append(r)
    lines = [
        "| setup | model | runs x pushes | final / initial V_true | stuck |",
        "|---|---|---|---|---|",
    ]
    rows = []
    for setup, models in by_setup.items():
        for model, runs in models.items():
            s = summary_row(runs)
            rows.append((setup, model, s))
            lines.append(
                f"| {setup} | {model} | {len(runs)} x {len(runs[0]['steps'])} | {fmt(s['mean'])} +- {fmt(s['std'])} "
                f"| {stuck_cell(s)} |"
            )
    (row,) = claim(rows) or [("DVF-Original gets stuck", "not run", "n/a")]
    text = "\n".join(
        [
            *lines,
            "",
            STUCK_METHOD,
            "",
            f"Claim: {row[0]}. Measured: {row[1]}. Reproduced: {row[2]}.",
            "",
            f"{len(todo)} loops in {wall / 60:.1f} min on {a.workers} workers ({os.cpu_count()} cores).",
        ]
    )
    print(text)
    from benchmarks.timing import write_result_page

    command = f"python benchmarks/stuck_every_engine.py --workers {a.workers} --seeds {a.seeds} --pushes {a.pushes}"
    write_result_page("stuck_every_engine", "The stuck claim on every engine", command, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

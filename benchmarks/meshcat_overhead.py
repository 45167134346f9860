"""Cost of watching the loop in Meshcat, and the size of a recorded replay page.

    python benchmarks/meshcat_overhead.py [--pushes 30] [--model linear]

Runs the same closed loop (same seed) three times in this process: without Meshcat, with
live Meshcat drawing (visualizer + inspector panels), and live + recording to HTML. Prints
the wall times, their ratios to the plain run (the mean of a plain run before and one
after), and the size of the recorded page. Each run builds its loop, so every time includes
compiling the model's scorer (~3 s).
"""

import argparse
import tempfile
import time
from pathlib import Path

from pydrake.geometry import StartMeshcat

from pile_drake.loops.diagram_loop import run_closed_loop
from pile_drake.scenario import ClosedLoopScenario


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--pushes", type=int, default=30)
    parser.add_argument("--model", default="linear")
    args = parser.parse_args()
    scenario = ClosedLoopScenario(model=args.model, pushes=args.pushes)
    meshcat = StartMeshcat()
    times = {}
    with tempfile.TemporaryDirectory() as tmp:
        html = Path(tmp) / "replay.html"
        for name, kwargs in (
            ("no meshcat", {}),
            ("meshcat live", {"meshcat": meshcat}),
            ("meshcat + recording", {"meshcat": meshcat, "record_html": html}),
            ("no meshcat, again", {}),
        ):
            t = time.perf_counter()
            run = run_closed_loop(scenario, progress=False, **kwargs)
            times[name] = time.perf_counter() - t
        size = html.stat().st_size
    base = 0.5 * (times["no meshcat"] + times["no meshcat, again"])  # before and after: drift cancels
    print(f"{args.pushes} pushes, model {args.model}, final V_true {run.result['final']['V_true']:.4f} m")
    for name, seconds in times.items():
        print(f"{name:>20}: {seconds:6.2f} s  ({seconds / base:4.2f}x)")
    print(f"recorded page: {size / 1e6:.1f} MB")


if __name__ == "__main__":
    main()

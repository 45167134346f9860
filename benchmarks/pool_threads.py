"""Pool workers sharing the cores against each sizing its thread pools to every core.

    python benchmarks/pool_threads.py [--model dvf-original] [--jobs 4] [--pushes 2] [--workers 2]

Runs the same closed-loop jobs (``run_scenario_job``, as ``pile-drake sweep`` and the
report do) on a ``LocalExecutor`` twice in this process: once with the default
(``OMP_NUM_THREADS`` = cores / workers in each worker), once with every worker allowed
all cores (the behaviour before the executor shared them). Prints wall time, the median
control step and their ratios; both runs must choose the same pushes.
"""

import argparse
import dataclasses
import os
import statistics
import time

from pile_drake.loops.core_loop import run_scenario_job
from pile_drake.scenario import ClosedLoopScenario
from pile_drake.util.executor import LocalExecutor


def run(jobs, workers):
    t = time.perf_counter()
    results = sorted(
        (r for _, r in LocalExecutor(workers).map_unordered(run_scenario_job, jobs)), key=lambda r: r["seed"]
    )
    wall = time.perf_counter() - t
    steps = statistics.median(s["control_seconds"] for r in results for s in r["steps"])
    return wall, steps, [[s["action"] for s in r["steps"]] for r in results]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--model", default="dvf-original")
    parser.add_argument("--jobs", type=int, default=4)
    parser.add_argument("--pushes", type=int, default=2)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    jobs = [
        dataclasses.asdict(ClosedLoopScenario(model=args.model, seed=s, pushes=args.pushes)) for s in range(args.jobs)
    ]
    cores = os.cpu_count() or 1
    shared = run(jobs, args.workers)
    os.environ["OMP_NUM_THREADS"] = str(cores)  # inherited by the workers; the initializer keeps it
    try:
        every = run(jobs, args.workers)
    finally:
        del os.environ["OMP_NUM_THREADS"]
    print(f"{args.jobs} x {args.pushes} pushes of {args.model} on {args.workers} workers, {cores} cores")
    print(f"{'threads per worker':>20} {'wall (s)':>9} {'median step (s)':>15}")
    print(f"{LocalExecutor(args.workers).threads_per_worker:>20} {shared[0]:>9.1f} {shared[1]:>15.2f}")
    print(f"{cores:>20} {every[0]:>9.1f} {every[1]:>15.2f}")
    print(
        f"speed-up of sharing: wall {every[0] / shared[0]:.2f}x, step {every[1] / shared[1]:.2f}x; "
        f"same pushes: {shared[2] == every[2]}"
    )


if __name__ == "__main__":
    main()

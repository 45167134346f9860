"""Closed loop of one model on several seeds: the acceptance tables of issues 2 and 3.

    python benchmarks/closed_loop_seeds.py [--seeds 0-4] [--carrots 100] [--pushes 30] [--target square] [--workers 2]

Prints, per seed, V_true initial and final, their ratio, coverage and wall time, and
writes the runs to --json if given. Acceptance (issue 2): final V_true <= 20% of
initial on every seed 0-4 with 100 carrots, the square target and 30 pushes. Issue 3:
the same with ``--model linear`` on 9 of 10 seeds, and on 4 of 5 seeds for an L or ring
target within 50 pushes. The control time per step is the median over the run's steps.
"""

import argparse
import json
import statistics
from concurrent.futures import ProcessPoolExecutor

from pile_drake.cli import parse_seeds
from pile_drake.loops.diagram_loop import run_closed_loop
from pile_drake.pile.params import PileParams
from pile_drake.scenario import ClosedLoopScenario


def run_one(job):
    seed, carrots, pushes, target, model, model_path, resolution = job
    scenario = ClosedLoopScenario(
        seed=seed,
        pushes=pushes,
        target=target,
        model=model,
        model_path=model_path or "",
        resolution=resolution,
        pile=PileParams(count=carrots),
    )
    return run_closed_loop(scenario, progress=False).result


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", default="0-4")
    parser.add_argument("--carrots", type=int, default=100)
    parser.add_argument("--pushes", type=int, default=30)
    parser.add_argument("--target", default="square")
    parser.add_argument("--model", default="oracle")
    parser.add_argument("--model-path", help="a learned model's file (default: the shipped one)")
    parser.add_argument("--resolution", type=int, default=32)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json")
    args = parser.parse_args()
    jobs = [
        (s, args.carrots, args.pushes, args.target, args.model, args.model_path, args.resolution)
        for s in parse_seeds(args.seeds)
    ]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(run_one, jobs))
    print(f"{args.model}, {args.carrots} carrots, target {args.target}, {args.pushes} pushes")
    final = f"V_true{args.pushes} (m)"
    print(
        f"{'seed':>4} {'V_true0 (m)':>11} {final:>12} {'ratio':>6} {'coverage':>13} {'wall (s)':>8} {'ctrl/step (s)':>13}"
    )
    ok = 0
    for r in results:
        v0, v1 = r["initial"]["V_true"], r["final"]["V_true"]
        ctrl = statistics.median(s["control_seconds"] for s in r["steps"]) if r["steps"] else 0.0
        ok += v1 <= 0.2 * v0
        print(
            f"{r['seed']:>4} {v0:>11.4f} {v1:>12.4f} {v1 / v0:>6.3f} {r['initial']['coverage']:>5.2f} -> {r['final']['coverage']:.2f} "
            f"{r['wall_seconds']:>8.1f} {ctrl:>13.2f}"
        )
    print(f"{ok}/{len(results)} seeds end at <= 20% of their initial V_true")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()

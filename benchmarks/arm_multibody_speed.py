"""Wall time per push with the arm: the iiwa's tool pushing Drake's pieces (the pieces are
bodies of the arm's plant, at its 2 ms step) beside the arm handing its tool pose to the
pymunk pile, in the same process.

    python benchmarks/arm_multibody_speed.py [--pushes 2] [--sizes 20,50,100] [--json F]

Each row runs the shipped linear model in closed loop with the raster camera for
``--pushes`` pushes on the pile of seed 0, once per plant; the time to build the diagram
is left out, the controller's decisions (the linear model's: milliseconds) are in. Run it on a quiet machine.
"""

import argparse
import json

from pile_drake.loops.diagram_loop import run_closed_loop
from pile_drake.scenario import ClosedLoopScenario, arm_scenario


def seconds_per_push(plant: str, count: int, pushes: int) -> float:
    scenario = arm_scenario(ClosedLoopScenario(pushes=pushes, plant=plant), camera="raster")
    scenario.pile.count = count
    return run_closed_loop(scenario, progress=False)["wall_seconds_per_push"]  # its clock starts after the build


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--pushes", type=int, default=2)
    parser.add_argument("--sizes", default="20,50,100")
    parser.add_argument("--json")
    args = parser.parse_args()
    rows = []
    print(f"{'carrots':>8} {'arm + pymunk s/push':>20} {'arm + multibody s/push':>23} {'multibody RTF':>14} {'ratio':>6}")
    for count in (int(c) for c in args.sizes.split(",")):
        pymunk_s = seconds_per_push("pymunk", count, args.pushes)
        multibody_s = seconds_per_push("multibody", count, args.pushes)
        period = arm_scenario(ClosedLoopScenario()).push_cycle.period
        row = {"carrots": count, "pushes": args.pushes, "arm_pymunk_seconds_per_push": pymunk_s,
               "arm_multibody_seconds_per_push": multibody_s, "arm_multibody_real_time_factor": period / multibody_s,
               "ratio": multibody_s / pymunk_s}
        rows.append(row)
        print(f"{count:>8} {pymunk_s:>20.2f} {multibody_s:>23.2f} {row['arm_multibody_real_time_factor']:>14.3f} "
              f"{row['ratio']:>6.1f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()

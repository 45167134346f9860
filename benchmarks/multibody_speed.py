"""Wall time per push of the multibody pile, beside the pymunk pile on the same pushes.

    python benchmarks/multibody_speed.py [--pushes 10] [--sizes 50,100,200] [--json F]
    python benchmarks/multibody_speed.py --arm [--pushes 2] [--sizes 20,50,100] [--json F]

For each pile size, the shipped linear model drives the pymunk pile (seed 0) in closed
loop for ``--pushes`` pushes; the same actions are then played, in this process and one
after the other, on the pymunk pile and on the multibody pile of the same seed
(``simulate_cycle``: the plant's updates alone, no camera, no controller), and on the
multibody pile with ``rest_each_piece`` off (the whole pile stops only when all of it is at
rest: every piece a push moved stays awake until then). It prints the wall seconds per
push, the real-time factor (the 4 s push period over the wall time; above 1 is faster than
real time), the ratio to pymunk and the speed-up of resting each piece.

With ``--arm``: the iiwa's tool pushing Drake's pieces (bodies of the arm's plant, at its
2 ms step) beside the arm handing its tool pose to the pymunk pile, each running the
shipped linear model in closed loop with the raster camera for ``--pushes`` pushes on the
pile of seed 0; the diagram's build is left out, the controller's decisions (milliseconds)
are in.

Run it on a quiet machine.
"""

import argparse
import json
import time

from pile_drake.loops.core_loop import run_core_loop
from pile_drake.loops.diagram_loop import run_closed_loop
from pile_drake.multibody.config import MultibodyPileConfig
from pile_drake.multibody.physics import MultibodyPilePhysics
from pile_drake.pile.params import PileParams
from pile_drake.pile.push_cycle import PushCycle, simulate_cycle
from pile_drake.pile.pymunk_engine import PilePhysics
from pile_drake.scenario import ClosedLoopScenario, arm_scenario, plant_named

DRAKE_RELAXATION_TIME = 0.1  # s: what Drake gives a geometry whose relaxation time is not set


def played(physics, state, actions, cycle):
    t = time.perf_counter()
    for a in actions:
        state = simulate_cycle(physics, state, a, cycle)
    return (time.perf_counter() - t) / len(actions), state


def arm_seconds_per_push(plant: str, count: int, pushes: int) -> float:
    scenario = arm_scenario(
        ClosedLoopScenario(pushes=pushes, plant=plant_named(plant), pile=PileParams(count=count)), camera="raster"
    )
    return run_closed_loop(scenario, progress=False).result["wall_seconds_per_push"]  # its clock starts after the build


def arm_rows(sizes, pushes: int) -> list[dict]:
    rows = []
    period = arm_scenario(ClosedLoopScenario()).push_cycle.period
    print(
        f"{'carrots':>8} {'arm + pymunk s/push':>20} {'arm + multibody s/push':>23} {'multibody RTF':>14} {'ratio':>6}"
    )
    for count in sizes:
        pymunk_s = arm_seconds_per_push("pymunk", count, pushes)
        multibody_s = arm_seconds_per_push("multibody", count, pushes)
        row = {
            "carrots": count,
            "pushes": pushes,
            "arm_pymunk_seconds_per_push": pymunk_s,
            "arm_multibody_seconds_per_push": multibody_s,
            "arm_multibody_real_time_factor": period / multibody_s,
            "ratio": multibody_s / pymunk_s,
        }
        rows.append(row)
        print(
            f"{count:>8} {pymunk_s:>20.2f} {multibody_s:>23.2f} {row['arm_multibody_real_time_factor']:>14.3f} "
            f"{row['ratio']:>6.1f}"
        )
    return rows


def pile_rows(sizes, pushes: int) -> list[dict]:
    cycle = PushCycle()
    rows = []
    print(
        f"{'carrots':>8} {'pymunk s/push':>14} {'multibody s/push':>17} {'multibody RTF':>14} "
        f"{'ratio':>6} {'updates run':>12} {'whole-pile rest s/push':>23} {'speed-up':>9} {'0.1 s damping s/push':>21}"
    )
    for count in sizes:
        scenario = ClosedLoopScenario(pushes=pushes, pile=PileParams(count=count))
        actions = [s["action"] for s in run_core_loop(scenario)["steps"]]
        params = PileParams(count=count)
        pymunk_s, _ = played(*PilePhysics.random(params, 0), actions, cycle)
        multibody, state = MultibodyPilePhysics.random(params, 0)
        before = multibody.steps_simulated
        multibody_s, _ = played(multibody, state, actions, cycle)
        updates = (multibody.steps_simulated - before) / (len(actions) * len(cycle.update_taus(params.time_step)))
        whole_pile_s, _ = played(
            *MultibodyPilePhysics.random(params, 0, MultibodyPileConfig(rest_each_piece=False)), actions, cycle
        )
        drake_damping = MultibodyPileConfig(
            relaxation_time=DRAKE_RELAXATION_TIME,
            board_relaxation_time=DRAKE_RELAXATION_TIME,
            bar_relaxation_time=DRAKE_RELAXATION_TIME,
        )
        drake_damping_s, _ = played(*MultibodyPilePhysics.random(params, 0, drake_damping), actions, cycle)
        row = {
            "carrots": count,
            "pushes": len(actions),
            "pymunk_seconds_per_push": pymunk_s,
            "multibody_seconds_per_push": multibody_s,
            "multibody_real_time_factor": cycle.period / multibody_s,
            "pymunk_real_time_factor": cycle.period / pymunk_s,
            "ratio": multibody_s / pymunk_s,
            "multibody_updates_simulated": updates,
            "whole_pile_rest_seconds_per_push": whole_pile_s,
            "rest_each_piece_speedup": whole_pile_s / multibody_s,
            "drake_damping_seconds_per_push": drake_damping_s,
        }
        rows.append(row)
        print(
            f"{count:>8} {pymunk_s:>14.3f} {multibody_s:>17.2f} {row['multibody_real_time_factor']:>14.2f} "
            f"{row['ratio']:>6.0f} {100 * updates:>11.0f}% {whole_pile_s:>23.2f} {row['rest_each_piece_speedup']:>9.2f} "
            f"{drake_damping_s:>21.2f}"
        )
    return rows


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--arm", action="store_true", help="the arm's tool pushing the pieces (default: the bar alone)")
    parser.add_argument("--pushes", type=int, help="pushes per row (default 10, with --arm 2)")
    parser.add_argument("--sizes", help="pile sizes (default 50,100,200, with --arm 20,50,100)")
    parser.add_argument("--json")
    args = parser.parse_args()
    sizes = [int(c) for c in (args.sizes or ("20,50,100" if args.arm else "50,100,200")).split(",")]
    pushes = args.pushes or (2 if args.arm else 10)
    rows = arm_rows(sizes, pushes) if args.arm else pile_rows(sizes, pushes)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()

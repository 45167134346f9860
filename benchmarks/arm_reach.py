"""How much of the action grid the iiwa can execute, and what planning costs.

    python benchmarks/arm_reach.py [--every 1]

Plans every ``--every``-th action of the default 3,240-action grid from the home pose and
prints how many are reachable (IK within the joint limits at every waypoint, joint
speeds within their limits), the worst joint speed as a fraction of its limit, and the
median planning time per push.
"""

import argparse
import time

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from tqdm import tqdm

from pile_drake.arm.config import ArmPushCycle, arm_push_cycle
from pile_drake.arm.push_planner import ArmPushPlanner
from pile_drake.arm.scene import load_arm_scene, make_arm_control_plant
from pile_drake.pile.actions import ActionGridSpec
from pile_drake.pile.params import PileParams


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--every", type=int, default=1)
    args = parser.parse_args()
    scene = load_arm_scene(MultibodyPlant(0.0))
    plant, _ = make_arm_control_plant()
    planner = ArmPushPlanner(
        plant, plant.GetFrameByName("pusher"), scene.X_WB, arm_push_cycle(), ArmPushCycle(), PileParams()
    )
    grid = ActionGridSpec().build(PileParams().board)[:: args.every]
    seconds, speeds, unreachable = [], [], []
    for action in tqdm(grid, desc="planning", unit="push"):
        t = time.perf_counter()
        plan = planner.plan(action, planner.q_home)
        seconds.append(time.perf_counter() - t)
        if plan.reachable:
            speeds.append(planner.max_speed_ratio(plan.trajectory))
        else:
            unreachable.append((action, plan.reason))
    print(
        f"{len(grid) - len(unreachable)}/{len(grid)} actions reachable; worst joint speed "
        f"{max(speeds):.2f} of its limit; planning {1000 * np.median(seconds):.0f} ms median, "
        f"{1000 * np.max(seconds):.0f} ms max per push"
    )
    for action, reason in unreachable[:10]:
        print("  unreachable", np.round(action, 3).tolist(), reason[:160])


if __name__ == "__main__":
    main()

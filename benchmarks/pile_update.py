"""Cost of one PilePlant update, and the C-level space builder against pymunk's classes.

    python benchmarks/pile_update.py [--repeats 50]

For 100 and 300 carrots it times, in the same process and on the same states:
- one `PilePlant` discrete update through Drake (`EvalUniquePeriodicDiscreteUpdate`) while
  the bar is pushing into the pile;
- the core `PilePhysics.step` with the cffi space builder (the default) and with the
  pymunk-class reference builder, and prints their ratio;
- one whole push cycle (`simulate_cycle`, what the oracle pays per candidate).
"""

import argparse

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from timing import median_seconds

from pile_drake.pile import chipmunk_space
from pile_drake.pile.params import PileParams
from pile_drake.pile.push_cycle import PushCycle, simulate_cycle
from pile_drake.pile.pymunk_engine import PilePhysics
from pile_drake.pile.state import PusherPose
from pile_drake.systems import PilePlant


def median_ms(fn, repeats):
    return 1e3 * median_seconds(fn, repeats)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=50)
    args = parser.parse_args()
    print(
        f"{'carrots':>8} {'plant update':>13} {'step (cffi)':>12} {'step (pymunk)':>14} {'ratio':>6} {'push cycle':>11}"
    )
    for count in (100, 300):
        physics, state = PilePhysics.random(PileParams(count=count), 0)
        # Mid-push state: the bar is in the pile and pieces are moving.
        cycle = PushCycle()
        _, states = simulate_cycle(physics, state, [-0.2, 0.0, 0.0, 0.2], cycle, record=True)
        mid = states[int((cycle.latch_delay + cycle.push_start + 1.0) / physics.params.time_step)]
        bar = physics.layout.pusher(mid)
        bar_next = PusherPose(bar.x + 0.005, bar.y, bar.theta, bar.z)

        plant = PilePlant(physics, mid)
        ctx = plant.CreateDefaultContext()
        X_WP = RigidTransform(RotationMatrix.MakeZRotation(bar_next.theta), [bar_next.x, bar_next.y, bar_next.z])
        port = plant.GetInputPort("pusher_pose")

        def plant_update():
            port.FixValue(ctx, X_WP)  # invalidates the cached update, so each call computes
            return plant.EvalUniquePeriodicDiscreteUpdate(ctx)

        t_plant = median_ms(plant_update, args.repeats)
        t_fast = median_ms(lambda: physics.step(mid, bar_next), args.repeats)
        ref = PilePhysics(physics.params, physics.shapes)
        ref.step_space = chipmunk_space.step_space_reference
        t_ref = median_ms(lambda: ref.step(mid, bar_next), args.repeats)
        assert np.array_equal(ref.step(mid, bar_next), physics.step(mid, bar_next))
        t_cycle = median_ms(
            lambda: simulate_cycle(physics, state, [-0.2, 0.0, 0.0, 0.2], cycle), max(5, args.repeats // 5)
        )
        print(
            f"{count:>8} {t_plant:>10.2f} ms {t_fast:>9.2f} ms {t_ref:>11.2f} ms {t_ref / t_fast:>5.1f}x {t_cycle:>8.1f} ms"
        )


if __name__ == "__main__":
    main()

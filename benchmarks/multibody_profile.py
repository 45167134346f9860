"""Where a multibody push's time goes, beside pymunk on the same pile and pushes.

    python benchmarks/multibody_profile.py [--carrots 100] [--pushes 5] [--top 12] [--json F]

The shipped linear model drives the pymunk pile of seed 0 in closed loop for ``--pushes``
pushes; the same actions are then played (``simulate_cycle``: the plant's updates alone,
no camera, no controller) on the pymunk pile and the multibody pile of that seed, push by
push in turn, so that a change of load on a shared machine falls on both. Prints wall
seconds per push of each and their ratio; then the multibody pushes played again under
cProfile: the ``--top`` entries by own time (Drake's C++ shows as the pydrake calls that
enter it: ``ExecuteForcedEvents`` is the SAP steps, ``ComputePointPairPenetration`` the
contact query) with their share of the profiled time, and the calls per update of the
update's parts; and one simulated update in which every piece sleeps (the bar lowered
at a corner it reaches no piece from): what the plant's size alone costs an update.
"""

import argparse
import cProfile
import json
import pstats
import time

from timing import machine, median_seconds

from pile_drake.loops.core_loop import run_core_loop
from pile_drake.multibody.layout import BAR_DOF
from pile_drake.multibody.physics import MultibodyPilePhysics
from pile_drake.pile.params import PileParams
from pile_drake.pile.push_cycle import PushCycle, simulate_cycle
from pile_drake.pile.pymunk_engine import PilePhysics
from pile_drake.pile.state import PUSHER_DOF, PusherPose
from pile_drake.scenario import ClosedLoopScenario


def side_by_side(actions, params: PileParams, cycle: PushCycle) -> dict:
    """Wall seconds per push of pymunk and multibody, push by push in turn, from seed 0."""
    engines = {"pymunk": PilePhysics.random(params, 0), "multibody": MultibodyPilePhysics.random(params, 0)}
    states = {name: state for name, (_, state) in engines.items()}
    seconds = dict.fromkeys(engines, 0.0)
    for a in actions:
        for name, (physics, _) in engines.items():
            t = time.perf_counter()
            states[name] = simulate_cycle(physics, states[name], a, cycle)
            seconds[name] += time.perf_counter() - t
    return {f"{name}_seconds_per_push": s / len(actions) for name, s in seconds.items()}


def idle_update_seconds(params: PileParams, repeats: int = 10) -> float | None:
    """Median wall seconds of one simulated update of the settled pile of seed 0 in which
    every piece sleeps (parked out of contact): the bar lowered, and already standing, at
    a board corner it reaches no piece from. What the plant's size costs with nothing to
    solve; None if no corner is clear of the pile."""
    physics, state = MultibodyPilePhysics.random(params, 0)
    inside = physics.params.board.half - 0.03
    for x, y in ((inside, inside), (-inside, inside), (inside, -inside), (-inside, -inside)):
        pusher = PusherPose(x, y, 0.0, 0.0)
        idle = state.copy()
        idle[:PUSHER_DOF] = pusher.as_array()
        physics.layout.bar(idle)[:] = 0.0
        physics.layout.bar(idle)[:BAR_DOF] = pusher.as_array()
        if not physics.awake(idle, pusher).any():
            return median_seconds(lambda: physics.step(idle, pusher), repeats)  # noqa: B023 (called here)
    return None


def entry_name(key: tuple) -> str:
    """A profile entry as ``file:line(function)``, or the C function's own name."""
    path, line, function = key
    if path == "~":
        return function
    return f"{path.split('/pile_drake/')[-1].split('/site-packages/')[-1]}:{line}({function})"


def profiled(actions, params: PileParams, cycle: PushCycle, top: int) -> dict:
    """The multibody pushes under cProfile: the top entries by own time and their share."""
    physics, state = MultibodyPilePhysics.random(params, 0)
    before = physics.steps_simulated
    profile = cProfile.Profile()
    t = time.perf_counter()
    profile.enable()
    for a in actions:
        state = simulate_cycle(physics, state, a, cycle)
    profile.disable()
    wall = time.perf_counter() - t
    stats = pstats.Stats(profile).stats  # {key: (primitive calls, calls, own s, cumulative s, callers)}
    total = sum(own for _, _, own, _, _ in stats.values())
    rows = sorted(stats.items(), key=lambda kv: kv[1][2], reverse=True)[:top]
    updates = physics.steps_simulated - before
    return {
        "profiled_seconds_per_push": wall / len(actions),
        "updates_simulated_per_push": updates / len(actions),
        "top": [
            {
                "entry": entry_name(key),
                "calls_per_update": calls / max(updates, 1),
                "own_s_per_push": own / len(actions),
                "share": own / total,
                "cumulative_share": cumulative / total,
            }
            for key, (_, calls, own, cumulative, _) in rows
        ],
    }


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--carrots", type=int, default=100)
    parser.add_argument("--pushes", type=int, default=5)
    parser.add_argument("--top", type=int, default=12)
    parser.add_argument("--json")
    args = parser.parse_args()
    params, cycle = PileParams(count=args.carrots), PushCycle()
    actions = [s["action"] for s in run_core_loop(ClosedLoopScenario(pushes=args.pushes, pile=params))["steps"]]
    out = {**machine(), "carrots": args.carrots, "pushes": len(actions), **side_by_side(actions, params, cycle)}
    out["ratio"] = out["multibody_seconds_per_push"] / out["pymunk_seconds_per_push"]
    print(f"{out['cpu']}, {out['cores']} cores, flags {' '.join(out['flags'])}")
    print(
        f"{args.carrots} carrots, {len(actions)} pushes: pymunk {out['pymunk_seconds_per_push']:.3f} s/push, "
        f"multibody {out['multibody_seconds_per_push']:.2f} s/push, ratio {out['ratio']:.0f}"
    )
    out.update(profiled(actions, params, cycle, args.top))
    out["simulated_update_s"] = out["multibody_seconds_per_push"] / out["updates_simulated_per_push"]
    out["idle_update_s"] = idle_update_seconds(params)
    print(
        f"under cProfile: {out['profiled_seconds_per_push']:.2f} s/push, "
        f"{out['updates_simulated_per_push']:.0f} updates simulated a push, "
        f"{1000 * out['simulated_update_s']:.1f} ms each"
    )
    if out["idle_update_s"] is not None:
        print(
            f"an update with every piece asleep: {1000 * out['idle_update_s']:.1f} ms, "
            f"{out['idle_update_s'] / out['simulated_update_s']:.0%} of a simulated push update"
        )
    print(f"{'own s/push':>10} {'share':>6} {'cumul.':>6} {'calls/update':>12}  entry")
    for row in out["top"]:
        print(
            f"{row['own_s_per_push']:>10.3f} {100 * row['share']:>5.1f}% {100 * row['cumulative_share']:>5.1f}% "
            f"{row['calls_per_update']:>12.2f}  {row['entry']}"
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()

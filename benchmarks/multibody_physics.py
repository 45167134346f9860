"""The multibody pile's physics checks, as numbers.

    python benchmarks/multibody_physics.py [--seeds 10] [--runs DIR [--only-runs]] [--json F]
    python benchmarks/multibody_physics.py --replay 'DIR/multibody_linear_*.json' [--set rest_each_piece=false ...]
    python benchmarks/multibody_physics.py --landing [--set FIELD=VALUE ...]

- creep: each seed's settled 100-piece pile left alone for 5 s with the rest freeze off
  (the physics alone): the largest displacement of any piece;
- the wall test: 100 pieces packed against the +x rim, pushed into it at 0.1, 0.5 and
  1 m/s: pieces off the board, layers, how deep a piece got into the rim, the fastest piece
  at the end of the period, faults;
- with ``--runs`` (the transfer study's run files, ``<work>/transfer/runs``): over every
  multibody push of the study made with today's multibody settings (runs kept from other
  settings are counted, not mixed in), the faults, pieces off the board, the fastest piece
  at image time and the layer count.
- with ``--replay`` (run files): each run's actions played again on the multibody pile of
  its scenario (``simulate_cycle``, no camera), with ``--set`` overriding
  ``MultibodyPileConfig`` fields: the pushes with a piece faster than 1 and 10 mm/s at the
  period's end, the fastest, the layers, faults, and the wall time per push (nothing
  else: the creep and wall tests are skipped).
- with ``--landing``: the bar set down onto pieces, 90 times (30 random pieces of each
  of three settled 60-piece piles, under the bar's middle or ends, any heading), each a
  whole push cycle: the fastest piece while the bar lowers (until the push starts) and
  after, the highest rise of a piece, faults, the landings where the bar rides (over
  5 mm above the board) for more than half of the push, how far the pieces moved in
  all against the same push on the pymunk pile the multibody one starts from, and the
  bar's height on a free landing as the push starts. Rows: the default; the bar as heavy
  and as strong as before (``bar_mass`` 0.2 kg, ``bar_press_limit`` 2 N, still
  weightless); the default bar pressing with 0.6 and 1 N; then ``--set``'s row.
"""

import argparse
import glob
import json
import time

import numpy as np

from pile_drake.multibody.bodies import extruded_prism
from pile_drake.multibody.config import MultibodyPileConfig
from pile_drake.multibody.physics import MultibodyPilePhysics
from pile_drake.pile.params import PileParams
from pile_drake.pile.push_cycle import PushCycle, simulate_cycle
from pile_drake.pile.pymunk_engine import PilePhysics
from pile_drake.scenario import ClosedLoopScenario
from pile_drake.util.faults import PileFault


def creep(seeds: int) -> list[float]:
    out = []
    config = MultibodyPileConfig(rest_speed=0.0, rest_angular_speed=0.0)
    for seed in range(seeds):
        physics, state = MultibodyPilePhysics.random(PileParams(count=100), seed, config)
        start = physics.layout.pieces(state)[:, 4:7].copy()
        for _ in range(100):
            state = physics.step(state, physics.layout.pusher(state))
        out.append(float(np.linalg.norm(physics.layout.pieces(state)[:, 4:7] - start, axis=1).max()))
    return out


def rim_depth(physics, state) -> float:
    """How far the deepest prism corner is beyond the board's edge (m; negative: inside)."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix

    deepest = -np.inf
    for verts, row in zip(physics.shapes.vertices, physics.layout.pieces(state)):
        R = RotationMatrix(Quaternion(row[:4] / np.linalg.norm(row[:4]))).matrix()
        pts = R @ extruded_prism(verts, physics.config.height) + row[4:7, None]
        deepest = max(deepest, float(np.abs(pts[:2]).max()) - physics.params.board.half)
    return deepest


def wall_test() -> list[dict]:
    params = PileParams(count=100)
    physics = MultibodyPilePhysics(params, PilePhysics.random(params, 3)[0].shapes)
    pymunk = PilePhysics(params, physics.shapes)
    rows = []
    for speed in (0.1, 0.5, 1.0):
        rng = np.random.default_rng(0)
        state = physics.settle(
            physics.from_planar_state(pymunk.settle(pymunk.spawn(rng, center=(0.19, 0.0), half_size=0.05)))
        )
        row = {"speed": speed}
        try:
            state = simulate_cycle(physics, state, np.array([0.0, 0.0, 0.0, 0.25]), PushCycle(speed=speed))
            row.update(
                fault=None,
                off_board=physics.off_board_count(state),
                layers=physics.layers(state),
                rim_depth_mm=1000 * rim_depth(physics, state),
                max_speed_mm_s=1000 * float(physics.layout.speeds(state)[0].max()),
            )
        except PileFault as fault:
            row["fault"] = str(fault)
        rows.append(row)
    return rows


def study(folder: str) -> dict:
    """The physics figures over the study's multibody runs made with today's multibody
    settings; runs kept from other settings are counted apart, never mixed in."""
    today = MultibodyPileConfig().to_dict()
    runs, other = [], 0
    for f in sorted(glob.glob(f"{folder}/multibody_*.json")):
        run = json.load(open(f))
        if MultibodyPileConfig.from_dict(run["scenario"]["multibody"]).to_dict() == today:
            runs.append(run)
        else:
            other += 1
    if not runs:
        raise SystemExit(f"no multibody run in {folder} was made with today's multibody settings ({other} with others)")
    steps = [s for r in runs for s in r["steps"]]
    return {
        "runs": len(runs),
        "runs_with_other_settings": other,
        "pushes": len(steps),
        "faults": sum(1 for r in runs if r.get("fault")),
        "off_board": sum(r["final"]["carrots_off_board"] or 0 for r in runs),
        "max_piece_speed_mm_s": 1000 * max(s["max_piece_speed"] for s in steps),
        "pushes_not_at_rest": sum(s["max_piece_speed"] > 0 for s in steps),
        "max_layers": max(s["layers"] for s in steps),
        "pushes_with_two_layers": sum(s["layers"] >= 2 for s in steps),
    }


def replay(pattern: str, overrides: dict) -> dict:
    speeds, layers, faults, pushes, started = [], 1, 0, 0, time.perf_counter()
    for path in sorted(glob.glob(pattern)):
        run = json.load(open(path))
        scenario = ClosedLoopScenario.from_dict(run["scenario"])
        config = MultibodyPileConfig.from_dict({**scenario.to_dict()["multibody"], **overrides})
        physics, state = MultibodyPilePhysics.random(scenario.pile, scenario.seed, config)
        try:
            for step in run["steps"]:
                state = simulate_cycle(physics, state, np.array(step["action"]), scenario.push_cycle)
                pushes += 1
                speeds.append(float(physics.layout.speeds(state)[0].max()))
                layers = max(layers, physics.layers(state))
        except PileFault:
            faults += 1
    v = 1000 * np.array(speeds)
    return {
        "overrides": overrides,
        "pushes": pushes,
        "faults": faults,
        "share_faster_than_1_mm_s": float(np.mean(v > 1)),
        "faster_than_10_mm_s": int(np.sum(v > 10)),
        "fastest_mm_s": float(v.max()),
        "max_layers": layers,
        "seconds_per_push": (time.perf_counter() - started) / max(pushes, 1),
    }


LANDING_PUSH = 0.05  # m


def landing(overrides: dict) -> dict:
    config = MultibodyPileConfig.from_dict({**MultibodyPileConfig().to_dict(), **overrides})
    cycle = PushCycle()
    lowering, pushing, rise, riding, moved, faults, started = [], [], [], [], [], 0, time.perf_counter()
    # the updates up to the one that puts the bar down for the push, and to the push's end
    taus = cycle.update_taus(PileParams().time_step)
    lowered = int(np.searchsorted(taus, cycle.push_start)) + 1
    pushed = int(np.searchsorted(taus, cycle.push_start + LANDING_PUSH / cycle.speed))
    for seed in range(3):
        params = PileParams(count=60)
        physics, state = MultibodyPilePhysics.random(params, seed, config)
        planar, planar_state = PilePhysics.random(params, seed)  # the pymunk pile it starts from
        rest, poses = physics.layout.heights(state).max(), physics.carrot_poses(state)
        rng = np.random.default_rng(seed)
        for _ in range(30):
            i, heading, along = rng.integers(len(poses)), rng.uniform(-np.pi, np.pi), rng.uniform(-0.035, 0.035)
            x, y = poses[i, :2] + along * np.array([-np.sin(heading), np.cos(heading)])
            action = np.array([x, y, heading, LANDING_PUSH])
            try:
                after, states = simulate_cycle(physics, state, action, cycle, record=True)
            except PileFault:
                faults += 1
                continue
            fastest = [physics.layout.speeds(s)[0].max() for s in states]
            lowering.append(max(fastest[:lowered]))
            pushing.append(max(fastest[lowered:]))
            rise.append(max(physics.layout.heights(s).max() for s in states) - rest)
            riding.append(np.mean([physics.bar_pose(s).z > 0.005 for s in states[lowered:pushed]]))
            planar_after = simulate_cycle(planar, planar_state, action, cycle)
            moved.append(
                (
                    displacement(physics.carrot_poses(state), physics.carrot_poses(after)),
                    displacement(planar.layout.carrot_poses(planar_state), planar.layout.carrot_poses(planar_after)),
                )
            )
    physics, state = MultibodyPilePhysics.random(PileParams(count=3), 0, config)  # the board nearly empty
    _, states = simulate_cycle(physics, state, np.array([0.2, 0.2, 0.0, 0.05]), cycle, record=True)
    lowering, pushing, riding, moved = np.array(lowering), np.array(pushing), np.array(riding), np.array(moved)
    return {
        "overrides": overrides,
        "landings": len(lowering) + faults,
        "faults": faults,
        "lowering_fastest_m_s": float(lowering.max()),
        "lowering_above_0.3_m_s": int(np.sum(lowering > 0.3)),
        "pushing_fastest_m_s": float(pushing.max()),
        "pushing_above_0.3_m_s": int(np.sum(pushing > 0.3)),
        "highest_rise_mm": 1000 * float(max(rise)),
        "rises_above_10_mm": int(np.sum(np.array(rise) > 0.01)),
        "bar_rides_half_the_push": int(np.sum(riding > 0.5)),
        "moved_over_pymunk": float(moved[:, 0].sum() / moved[:, 1].sum()),
        "moved_under_half_pymunk": int(np.sum(moved[:, 0] < 0.5 * moved[:, 1])),
        "free_landing_bar_height_mm": 1000 * physics.bar_pose(states[lowered - 1]).z,
        "seconds": time.perf_counter() - started,
    }


def displacement(before: np.ndarray, after: np.ndarray) -> float:
    """How far the pieces moved in all (m, the sum of their centres' displacements)."""
    return float(np.linalg.norm(after[:, :2] - before[:, :2], axis=1).sum())


def override(text: str) -> tuple:
    key, _, value = text.partition("=")
    return key, json.loads(value)  # true/false, numbers


def write_json(out, path: str | None) -> None:
    if path:
        with open(path, "w") as f:
            json.dump(out, f, indent=1)


def emit(out, path: str | None) -> None:
    """Print a result (a row per line), and write it as JSON to ``path`` if given."""
    for row in out if isinstance(out, list) else [out]:
        print(row, flush=True)
    write_json(out, path)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--runs", help="the transfer study's run folder (<work>/transfer/runs)")
    parser.add_argument("--replay", help="run files to play again (a glob)")
    parser.add_argument(
        "--set", action="append", default=[], type=override, help="with --replay or --landing: FIELD=VALUE"
    )
    parser.add_argument("--landing", action="store_true", help="the bar set down onto pieces")
    parser.add_argument(
        "--only-runs",
        action="store_true",
        help="with --runs: the study's figures only, added to --json's file (no creep or wall test)",
    )
    parser.add_argument("--json")
    args = parser.parse_args()
    if args.landing:
        # the default, the bar as heavy and as strong as before, and the trade-off between
        # them: pressed harder, the bar rides less and moves more, but throws pieces
        rows = [{}, {"bar_mass": 0.2, "bar_press_limit": 2.0}, {"bar_press_limit": 0.6}, {"bar_press_limit": 1.0}]
        emit([landing(o) for o in rows + ([dict(args.set)] if args.set else [])], args.json)
        return
    if args.replay:
        emit(replay(args.replay, dict(args.set)), args.json)
        return
    out = {}
    if args.runs:
        out["study"] = study(args.runs)
        print("over the study's multibody runs:", out["study"])
        if args.only_runs:
            if args.json:
                try:
                    with open(args.json) as f:
                        out = {**json.load(f), "study": out["study"]}
                except FileNotFoundError:
                    pass
            write_json(out, args.json)
            return
    out["creep_m"] = creep(args.seeds)
    print(
        f"creep of a resting 100-piece pile in 5 s, seeds 0-{args.seeds - 1}: max "
        f"{1000 * max(out['creep_m']):.3g} mm, median {1000 * float(np.median(out['creep_m'])):.3g} mm"
    )
    out["wall"] = wall_test()
    for row in out["wall"]:
        print("wall test:", row)
    write_json(out, args.json)


if __name__ == "__main__":
    main()

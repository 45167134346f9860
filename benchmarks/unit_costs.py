"""The per-unit costs of the report's cost model (pile_drake/loops/costs.py and
pile_drake/report/plan.py), measured on this machine: what to paste there when the
project's machine changes.

Each kind of closed loop runs twice in this process, with 1 and with ``--pushes`` pushes
(the worker's own entry point, ``run_scenario_job``): the difference is its seconds per
push, the rest its start (building the pile, loading the model, a Drake diagram). Then a
collection chunk per engine and the local-support NNLS fit, per pair.

    python benchmarks/unit_costs.py            # ~6 min on 2 cores
    python benchmarks/unit_costs.py --quick    # the pymunk loops only, ~1 min
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def loop_seconds(pushes: int, **fields) -> float:
    from pile_drake.loops.core_loop import run_scenario_job
    from pile_drake.report.common import scenario

    job = scenario(seed=0, pushes=pushes, **fields)
    t = time.perf_counter()
    run_scenario_job(job)
    return time.perf_counter() - t


def per_push(pushes: int, **fields) -> tuple[float, float]:
    """(seconds per push, start seconds) of a kind of loop: a run of no push is its start
    (the pile, the model, a diagram), a run of ``pushes`` the rest."""
    start = loop_seconds(0, **fields)
    return (loop_seconds(pushes, **fields) - start) / pushes, start


def arm_per_push(pushes: int, model: str = "linear") -> tuple[float, float]:
    from pile_drake.loops.core_loop import run_scenario_job
    from pile_drake.scenario import ClosedLoopScenario, arm_scenario

    walls = []
    for n in (0, pushes):
        job = arm_scenario(ClosedLoopScenario(model=model, seed=0, pushes=n)).to_dict()
        t = time.perf_counter()
        run_scenario_job(job)
        walls.append(time.perf_counter() - t)
    return (walls[1] - walls[0]) / pushes, walls[0]


def collection_seconds(plant: str, pairs: int) -> float:
    import tempfile

    from pile_drake.data.dataset import collect
    from pile_drake.report.common import pairs_store
    from pile_drake.scenario import collection_engine

    walls = []
    for n in (pairs, 2 * pairs):  # the difference: the pairs alone, not the store's creation
        with tempfile.TemporaryDirectory() as d:
            config, path = pairs_store("push-frame", n, 7, d, plant, (30, 200))
            config.chunk = n
            physics = collection_engine(config)
            t = time.perf_counter()
            collect(config, path, workers=1, progress=False, physics_class=physics)
            walls.append(time.perf_counter() - t)
    return (walls[1] - walls[0]) / pairs


def fit_seconds(pairs: int) -> float:
    import tempfile

    from pile_drake.data.dataset import PushDataset, collect
    from pile_drake.foresight.switched_linear.fit import fit_switched_linear
    from pile_drake.report.common import BOARD, pairs_store

    with tempfile.TemporaryDirectory() as d:
        config, path = pairs_store("push-frame", pairs, 8, d)
        collect(config, path, workers=1, progress=False)
        data = PushDataset(path)
        t = time.perf_counter()
        fit_switched_linear(data.arrays(), config.action_grid.lengths, "nnls", BOARD, progress=False, support="local")
        return (time.perf_counter() - t) / pairs


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pushes", type=int, default=8)
    p.add_argument("--quick", action="store_true")
    a = p.parse_args(argv)
    rows = []
    for model in ("identity", "linear", "object-centric", "oracle"):
        rows.append((f"{model}, pymunk, raster, 100", *per_push(a.pushes, model=model, carrots=100)))
    rows.append(
        (
            "oracle (24 simulated), pymunk, raster, 100",
            *per_push(4, model="oracle", carrots=100, oracle_max_simulated=24),
        )
    )
    for n in (30, 300):
        rows.append((f"linear, pymunk, raster, {n}", *per_push(a.pushes, model="linear", carrots=n)))
    rows.append(("oracle, pymunk, raster, 300", *per_push(4, model="oracle", carrots=300)))
    rows.append(("linear H=2 beam 4, 100", *per_push(a.pushes, model="linear", carrots=100, horizon=2, beam=4)))
    if not a.quick:
        for model in ("dvf-affine", "dvf-original"):
            rows.append((f"{model}, pymunk, raster, 100", *per_push(3, model=model, carrots=100)))
        rows.append(
            ("linear, pymunk, rendered, 100", *per_push(a.pushes, model="linear", carrots=100, camera="rendered"))
        )
        rows.append(
            (
                "linear, multibody, rendered, 100",
                *per_push(3, model="linear", carrots=100, plant="multibody", camera="rendered"),
            )
        )
        rows.append(("linear, arm, rendered, 100", *arm_per_push(4)))
    print(f"{'closed loop':<36} {'s / push':>9} {'start s':>8}")
    for name, push, start in rows:
        print(f"{name:<36} {push:>9.3f} {start:>8.2f}")
    print(f"collect, pymunk: {collection_seconds('pymunk', 40):.3f} s a pair (30-200 pieces)")
    if not a.quick:
        print(f"collect, multibody: {collection_seconds('multibody', 2):.3f} s a pair (30-200 pieces)")
    print(f"local-support NNLS fit: {1000 * fit_seconds(300):.2f} ms a pair (one process)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

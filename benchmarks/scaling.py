"""Scaling of the switched-linear pipeline: fit cost vs resolution and samples, collection
throughput vs workers (local pool and Ray), control-step latency at 64 x 64.

    python benchmarks/scaling.py --data 32=data/push5000.zarr --data 48=data/push5000_48.zarr \\
        --data 64=data/push5000_64.zarr [--rows 128] [--ray]

Fit cost: for each resolution and each sample count (250, 500, 1000 pairs of the longest
push bin), the local-support NNLS of ``--rows`` random rows is timed in this process; the
per-row cost times N^2 rows gives the time of one bin on one core, and times 5 bins / W
workers an estimate for W workers (stated as an estimate: Ray's per-task overhead is not
in it). Collection: 120 pairs at 32 x 32 with 1 and 2 local workers and, with ``--ray``,
through a local Ray instance of 2 CPUs. Control: median of 30 compiled control steps
(3,240 actions) with the shipped 64 x 64 model.
"""

import argparse
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from pile_drake.data.collect import CollectConfig
from pile_drake.data.dataset import PushDataset, collect
from pile_drake.foresight.registry import shipped_model_path
from pile_drake.foresight.switched_linear import lstsq
from pile_drake.foresight.switched_linear.fit import push_frame_pairs
from pile_drake.foresight.switched_linear.model import SwitchedLinearModel
from pile_drake.pile.actions import ActionGridSpec
from pile_drake.pile.board import Board
from pile_drake.task.lyapunov import LyapunovFunction
from pile_drake.task.targets import make_target
from pile_drake.util.executor import RayExecutor


def fit_costs(path, rows, counts, rng):
    data = PushDataset(path)
    a = data.arrays()
    n = data.resolution
    length = max(data.config.action_grid.lengths)
    idx = np.flatnonzero(np.isclose(a["action"][:, 3], length))
    board = data.config.pile.board
    px = board.side / n
    support = lstsq.push_frame_support(n, length / px, 0.5 * data.config.pile.bar_width / px + 1)
    out = []
    for count in counts:
        if count > len(idx):
            continue
        sel = idx[:count]
        X, Y = push_frame_pairs(a["before"][sel], a["after"][sel], a["action"][sel], board)
        occupied = np.flatnonzero(Y.any(axis=0))
        chosen = rng.choice(occupied, min(rows, len(occupied)), replace=False)
        t = time.perf_counter()
        lstsq._nnls_rows((X, Y, chosen, None, [support(i) for i in chosen]))
        per_row = (time.perf_counter() - t) / len(chosen)
        occupied_fraction = len(occupied) / (n * n)
        out.append((n, count, per_row, per_row * n * n * occupied_fraction, len(support((n // 2) * n + n // 2))))
    return out


def collection_rate(executor_factory, tmp):
    cfg = CollectConfig(kind="random", samples=120, seed=9, resolution=32, chunk=10)
    path = Path(tmp) / f"rate_{time.monotonic_ns()}.zarr"
    t = time.perf_counter()
    collect(cfg, path, progress=False, **executor_factory())
    seconds = time.perf_counter() - t
    digest = PushDataset(path).digest()
    shutil.rmtree(path)
    return cfg.samples / seconds, digest


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--data", action="append", default=[], help="N=PATH of a push-frame store (repeatable)")
    parser.add_argument("--rows", type=int, default=128)
    parser.add_argument("--counts", default="250,500,1000")
    parser.add_argument("--ray", action="store_true", help="also time collection through a local Ray instance")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    counts = [int(c) for c in args.counts.split(",")]

    print("fit cost, local-support NNLS, longest push bin (one core)")
    print(
        f"{'N':>3} {'pairs':>6} {'vars/row':>8} {'ms/row':>7} {'bin on 1 core (s)':>18} {'5 bins, 2 workers (s)':>22} {'5 bins, 32 workers (s)':>23}"
    )
    per_row_64 = None
    for spec in args.data:
        _, path = spec.split("=", 1)
        for n, count, per_row, bin_seconds, nvars in fit_costs(path, args.rows, counts, rng):
            print(
                f"{n:>3} {count:>6} {nvars:>8} {1e3 * per_row:>7.2f} {bin_seconds:>18.1f} {5 * bin_seconds / 2:>22.1f} {5 * bin_seconds / 32:>23.1f}"
            )
            if n == 64 and count == max(counts):
                per_row_64 = per_row
    if per_row_64 is not None:
        print(
            f"extrapolation (an estimate, not a measurement): N = 64, 1,000 pairs a bin, 32-worker Ray cluster: "
            f"{5 * per_row_64 * 4096 / 32:.1f} s of row work per worker, plus Ray task overheads"
        )

    print("\ncollection throughput, 120 random pairs at 32 x 32 (process start-up included)")
    with tempfile.TemporaryDirectory() as tmp:
        rates = {}
        rates["local, 1 worker"] = collection_rate(lambda: {"workers": 1}, tmp)
        rates["local, 2 workers"] = collection_rate(lambda: {"workers": 2}, tmp)
        if args.ray:
            import ray

            executor = RayExecutor("local", num_cpus=2)
            collection_rate(lambda: {"executor": executor}, tmp)  # warm the workers up
            rates["Ray local, 2 CPUs"] = collection_rate(lambda: {"executor": executor}, tmp)
            ray.shutdown()
        base = rates["local, 1 worker"][0]
        digests = {d for _, d in rates.values()}
        for name, (rate, _) in rates.items():
            print(f"{name:>20}: {rate:6.1f} pairs/s ({rate / base:4.2f}x)")
        print(f"identical datasets on every executor: {len(digests) == 1}")

    path64 = shipped_model_path("linear", 64)
    if path64.exists():
        model = SwitchedLinearModel.load(path64)
        lyap = LyapunovFunction(make_target("square"), 64)
        actions = ActionGridSpec().build(Board())
        t = time.perf_counter()
        scorer = model.compile(actions, lyap)
        compile_s = time.perf_counter() - t
        image = np.random.default_rng(1).uniform(size=(64, 64))
        times = []
        for _ in range(30):
            t = time.perf_counter()
            int(np.argmin(scorer.scores(image)))
            times.append(time.perf_counter() - t)
        print(
            f"\ncontrol step at 64 x 64, {len(actions)} actions: median {1e3 * statistics.median(times):.2f} ms "
            f"(compile once per target: {compile_s:.1f} s)"
        )


if __name__ == "__main__":
    main()

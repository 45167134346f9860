"""Compiling the switched-linear scorer against loading it from the scorer cache.

    python benchmarks/scorer_cache.py [--model models/foresight/linear_nnls_32.npz] [--repeats 3] [--target square] [--json F]

Side by side in this process, alternating, on the 3,240-action grid: a model freshly
loaded from its file compiles its scorer (the push-frame operators of every action built
anew, as in a new process, then ``G`` and ``H``), and a model freshly loaded from the same
file reads the same scorer from the cache (``scorer_cache``; a temporary folder, so the
user's cache is not touched). Prints the medians, their ratio (compile / load), the
entry's size, and checks the loaded weights equal the compiled ones bit for bit.
"""

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from pile_drake.foresight import push_frame
from pile_drake.foresight.registry import shipped_model_path
from pile_drake.foresight.switched_linear.model import SwitchedLinearModel
from pile_drake.pile.actions import ActionGridSpec
from pile_drake.pile.params import PileParams
from pile_drake.task.lyapunov import LyapunovFunction
from pile_drake.task.targets import make_target


def compile_seconds(path, actions, lyapunov, cache: str) -> tuple[float, np.ndarray]:
    """Seconds for the scorer of a freshly loaded model, with ``PILE_DRAKE_CACHE=cache``
    (``off``: compiled as in a new process, with no push-frame operators memoised)."""
    model = SwitchedLinearModel.load(path)
    os.environ["PILE_DRAKE_CACHE"] = cache
    push_frame._FRAMES.clear()
    t = time.perf_counter()
    scorer = model.compile(actions, lyapunov)
    return time.perf_counter() - t, scorer.weights


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--model", default=str(shipped_model_path("linear")))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--target", default="square")
    parser.add_argument("--json", help="write the numbers to this file")
    args = parser.parse_args()

    board = PileParams().board
    model = SwitchedLinearModel.load(args.model)  # what the file holds, for the header
    lyapunov = LyapunovFunction(make_target(args.target, board), model.resolution)
    actions = ActionGridSpec().build(board)
    with tempfile.TemporaryDirectory() as folder:
        compile_seconds(args.model, actions, lyapunov, folder)  # fills the cache
        times = {"compile": [], "cached load": []}
        for _ in range(args.repeats):
            t, compiled = compile_seconds(args.model, actions, lyapunov, "off")
            times["compile"].append(t)
            t, loaded = compile_seconds(args.model, actions, lyapunov, folder)
            times["cached load"].append(t)
        entry = sum(p.stat().st_size for p in (Path(folder) / "scorers").iterdir())
    identical = bool(np.array_equal(compiled, loaded))
    median = {name: statistics.median(ts) for name, ts in times.items()}
    ratio = median["compile"] / median["cached load"]
    print(
        f"{len(actions)} actions at {model.resolution}x{model.resolution}, blend {model.blend}, target {args.target}; "
        f"cache entry {entry / 1e6:.1f} MB"
    )
    for name, t in median.items():
        print(f"{name:>12}: median {1e3 * t:8.1f} ms of {args.repeats}")
    print(f"compile / cached load: {ratio:.0f}x; loaded weights bit-identical to the compiled ones: {identical}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {
                    "model": os.path.basename(args.model),
                    "actions": len(actions),
                    "resolution": model.resolution,
                    "target": args.target,
                    "repeats": args.repeats,
                    "cores": os.cpu_count(),
                    "entry_bytes": entry,
                    "seconds": times,
                    "median_seconds": median,
                    "compile_over_load": ratio,
                    "bit_identical": identical,
                },
                f,
                indent=1,
            )
    if not identical:
        raise SystemExit("the cached weights differ from the compiled ones")


if __name__ == "__main__":
    main()

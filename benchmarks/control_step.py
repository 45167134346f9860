"""Latency of one control step of the switched-linear model, against its memory limit.

    python benchmarks/control_step.py [--model models/foresight/linear_nnls_32.npz] [--repeats 200]

One control step = score the whole action grid (default 3,240 actions at 32 x 32) and
take the argmin. Measured side by side in this process, on the same image, first quiet,
then with a busy process spinning on another core:

- the project's step (``CompiledScorer.scores`` + argmin: float32 weights, scipy's CSR
  kernel called directly on the carrot pixels, so it reads only their rows, one thread);
- the limit: the bare float32 product of those pixels' rows, gathered beforehand, on one
  BLAS thread;
- the step as it was (float64 ``G`` and ``H`` stacked, one dense BLAS product on every
  thread).

It prints the ratios (project / limit quiet and loaded; loaded / quiet), and checks on
several piles (50, 100, 200 carrots) that the compiled scores agree with the naive path
(warp, multiply, unwarp, blend and evaluate ``V`` action by action, float64) to 1e-5
relative and choose the same push; ``--naive-repeats`` times the naive path too.
"""

import argparse
import subprocess
import sys

import numpy as np
from threadpoolctl import ThreadpoolController
from timing import median_seconds

from pile_drake.foresight.registry import shipped_model_path
from pile_drake.foresight.switched_linear.model import SwitchedLinearModel
from pile_drake.pile.actions import ActionGridSpec
from pile_drake.pile.params import PileParams
from pile_drake.pile.pymunk_engine import PilePhysics
from pile_drake.task.lyapunov import LyapunovFunction, ratio_values
from pile_drake.task.targets import make_target
from pile_drake.vision.raster import PileRasterizer

BLAS = ThreadpoolController().select(user_api="blas")


def naive_scores(model, image, actions, lyapunov):
    """Warp, multiply, unwarp, blend and evaluate V, one action at a time."""
    return np.array([lyapunov.values(model.predict(image, a[None]))[0] for a in actions])


def pile_image(model, count: int, seed: int) -> np.ndarray:
    physics, state = PilePhysics.random(PileParams(count=count), seed)
    return PileRasterizer(physics.shapes, physics.params.board, model.resolution).render(physics.carrot_poses(state))


def agreement(model, scorer, actions, lyapunov, images) -> list[dict]:
    """Per pile: the largest relative difference from the naive float64 scores, and
    whether both choose the same push."""
    rows = []
    for name, image in images.items():
        compiled, naive = scorer.scores(image), naive_scores(model, image, actions, lyapunov)
        rel = np.abs(compiled - naive) / np.maximum(np.abs(naive), 1e-12)
        rows.append(
            {"pile": name, "max_rel": float(rel.max()), "same_push": int(np.argmin(compiled)) == int(np.argmin(naive))}
        )
    return rows


def timings(scorer, image, repeats: int) -> dict:
    """Seconds (median) of the project's step, the limit and the float64 step."""
    y = np.asarray(image, dtype=np.float32).ravel()
    carrots = np.flatnonzero(y)
    rows, values = scorer.weights[carrots].copy(), y[carrots]
    stacked = np.ascontiguousarray(scorer.weights.T, dtype=float)  # G over H, float64, as before
    y64 = y.astype(float)

    def limit():
        with BLAS.limit(limits=1):
            return values @ rows

    def before():
        out = stacked @ y64
        return int(np.argmin(ratio_values(out[: scorer.count], out[scorer.count :])))

    return {
        "project": median_seconds(lambda: int(np.argmin(scorer.scores(image))), repeats),
        "limit": median_seconds(limit, repeats),
        "float64 BLAS": median_seconds(before, repeats),
    }


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--model", default=str(shipped_model_path("linear")))
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--naive-repeats", type=int, default=0)
    parser.add_argument("--target", default="square")
    args = parser.parse_args()

    model = SwitchedLinearModel.load(args.model)
    board = PileParams().board
    lyapunov = LyapunovFunction(make_target(args.target, board), model.resolution)
    actions = ActionGridSpec().build(board)
    scorer = model.compile(actions, lyapunov)
    image = pile_image(model, 100, 0)
    print(
        f"{len(actions)} actions at {model.resolution}x{model.resolution}, blend {model.blend}, target {args.target}; "
        f"{np.count_nonzero(image)} of {image.size} pixels hold carrots; weights {scorer.weights.nbytes / 1e6:.1f} MB "
        f"{scorer.weights.dtype}"
    )

    images = {f"{n} carrots, seed {s}": pile_image(model, n, s) for n in (50, 100, 200) for s in (0, 1)}
    for row in agreement(model, scorer, actions, lyapunov, images):
        print(
            f"  {row['pile']}: max relative difference from float64 {row['max_rel']:.1e}, same push {row['same_push']}"
        )

    quiet = timings(scorer, image, args.repeats)
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        loaded = timings(scorer, image, args.repeats)
    finally:
        busy.kill()
        busy.wait()
    for name in quiet:
        print(
            f"{name:>13}: quiet {1e3 * quiet[name]:.3f} ms, loaded {1e3 * loaded[name]:.3f} ms "
            f"(loaded / quiet {loaded[name] / quiet[name]:.2f})"
        )
    print(
        f"project / limit: quiet {quiet['project'] / quiet['limit']:.2f}, loaded {loaded['project'] / loaded['limit']:.2f}; "
        f"float64 BLAS / project: quiet {quiet['float64 BLAS'] / quiet['project']:.1f}, "
        f"loaded {loaded['float64 BLAS'] / loaded['project']:.1f}"
    )
    if args.naive_repeats:
        t = median_seconds(lambda: int(np.argmin(naive_scores(model, image, actions, lyapunov))), args.naive_repeats)
        print(
            f"naive control step (median of {args.naive_repeats}): {1e3 * t:.1f} ms, "
            f"{t / quiet['project']:.0f}x the project's"
        )


if __name__ == "__main__":
    main()

"""Latency of one control step of the switched-linear model: compiled vs naive.

    python benchmarks/control_step.py [--model models/foresight/linear_nnls_32.npz] [--repeats 50]

One control step = score the whole action grid (default 3,240 actions at 32 x 32) and
take the argmin. The compiled path is two matrix-vector products (one stacked GEMV) with
matrices precomputed once per target set; the naive path warps the image into each
action's push frame, multiplies by the bin's matrix, warps back, blends and evaluates V,
action by action. Both run in this process on the same image; the script prints both
medians and their ratio, and asserts the two paths agree on every score to 1e-5 relative.
"""

import argparse
import time

import numpy as np

from pile_drake.core.actions import ActionGridSpec
from pile_drake.core.lyapunov import LyapunovFunction
from pile_drake.core.pile import PileParams, PilePhysics
from pile_drake.core.raster import PileRasterizer
from pile_drake.core.targets import make_target
from pile_drake.foresight.registry import shipped_model_path
from pile_drake.foresight.switched_linear import SwitchedLinearModel
from timing import median_seconds


def naive_scores(model, image, actions, lyapunov):
    """Warp, multiply, unwarp, blend and evaluate V, one action at a time."""
    return np.array([lyapunov.values(model.predict(image, a[None]))[0] for a in actions])


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--model", default=str(shipped_model_path("linear")))
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--naive-repeats", type=int, default=3)
    parser.add_argument("--target", default="square")
    args = parser.parse_args()

    model = SwitchedLinearModel.load(args.model)
    physics, state = PilePhysics.random(PileParams(count=100), 0)
    board = physics.params.board
    image = PileRasterizer(physics.shapes, board, model.resolution).render(physics.carrot_poses(state))
    lyapunov = LyapunovFunction(make_target(args.target, board), model.resolution)
    actions = ActionGridSpec().build(board)

    t = time.perf_counter()
    scorer = model.compile(actions, lyapunov)
    compile_s = time.perf_counter() - t
    compiled = scorer.scores(image)
    naive = naive_scores(model, image, actions, lyapunov)
    rel = np.abs(compiled - naive) / np.maximum(np.abs(naive), 1e-12)
    assert rel.max() <= 1e-5, f"compiled and naive scores differ by {rel.max():.2e} relative"
    assert int(np.argmin(compiled)) == int(np.argmin(naive))

    t_compiled = median_seconds(lambda: int(np.argmin(scorer.scores(image))), args.repeats)
    t_naive = median_seconds(lambda: int(np.argmin(naive_scores(model, image, actions, lyapunov))), args.naive_repeats)
    print(f"{len(actions)} actions at {model.resolution}x{model.resolution}, blend {model.blend}, target {args.target}")
    print(f"compile once per target set: {compile_s:.2f} s")
    print(f"compiled control step (median of {args.repeats}): {1e3 * t_compiled:.3f} ms")
    print(f"naive control step (median of {args.naive_repeats}):   {1e3 * t_naive:.1f} ms")
    print(f"ratio naive / compiled: {t_naive / t_compiled:.0f}x; max relative score difference {rel.max():.1e}")


if __name__ == "__main__":
    main()

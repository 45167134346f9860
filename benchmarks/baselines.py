"""Every model on the same data and grid: the paper's Table 1, control-step latency.

    python benchmarks/baselines.py --test data/random1000.zarr [--models identity,linear,object-centric,dvf-original,dvf-affine]

Prediction error: mean and standard deviation of ||I_{k+1} - f(I_k, u)||_F over the test
pairs, with each model's parameter count and training-sample count (from its metadata).
Latency: median over ``--repeats`` control steps of scoring the default grid (3,240
actions) and taking the argmin, on the same 100-carrot image, in this process.
"""

import argparse
import statistics
import time

import numpy as np

from pile_drake.data.dataset import PushDataset
from pile_drake.foresight import make_model
from pile_drake.foresight.evaluation import prediction_errors, summarize
from pile_drake.pile.actions import ActionGridSpec
from pile_drake.pile.board import Board
from pile_drake.pile.params import PileParams
from pile_drake.pile.pymunk_engine import PilePhysics
from pile_drake.task.lyapunov import LyapunovFunction
from pile_drake.task.targets import make_target
from pile_drake.vision.raster import PileRasterizer


def describe(name, model):
    if name == "linear":
        return (
            sum(A.shape[0] * A.shape[1] for A in model.matrices),
            model.metadata.get("training_pairs"),
            sum(A.nnz for A in model.matrices),
        )
    if name == "dvf-original":
        return model.metadata.get("parameters"), model.metadata.get("training_pairs"), None
    if name == "dvf-affine":
        from pile_drake.foresight.dvf_nets import parameter_count

        return sum(parameter_count(n) for n in model.nets), model.metadata.get("training_pairs"), None
    if name == "object-centric":
        return len(model.front_depths), model.metadata.get("fitted_from"), None
    return 0, 0, None


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--test", required=True)
    parser.add_argument("--models", default="identity,linear,object-centric,dvf-original,dvf-affine")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    test = PushDataset(args.test).arrays()
    board = Board()
    physics, state = PilePhysics.random(PileParams(count=100), 0)
    image = PileRasterizer(physics.shapes, board, 32).render(physics.carrot_poses(state))
    lyap = LyapunovFunction(make_target("square", board), 32)
    actions = ActionGridSpec().build(board)
    print(f"{len(test['action'])} test pairs of {args.test}; grid of {len(actions)} actions")
    print(
        f"{'model':>15} {'mean ||.||_F':>13} {'std':>7} {'parameters':>12} {'(non-zero)':>11} {'train pairs':>11} {'control step':>13}"
    )
    for name in args.models.split(","):
        model = make_model(name, board=board, resolution=32)
        err = summarize(prediction_errors(model, test))
        model.prepare(actions, lyap)
        times = []
        for _ in range(args.repeats):
            t = time.perf_counter()
            int(np.argmin(model.lyapunov_values(image, actions, lyap)))
            times.append(time.perf_counter() - t)
        params, pairs, nnz = describe(name, model)
        ms = 1e3 * statistics.median(times)
        print(
            f"{name:>15} {err['mean_frobenius']:>13.3f} {err['std_frobenius']:>7.3f} {params:>12,} "
            f"{'' if nnz is None else f'{nnz:,}':>11} {pairs or '':>11} {ms:>10.1f} ms"
        )


if __name__ == "__main__":
    main()

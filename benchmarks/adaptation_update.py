"""Cost of learning from one push online, against compiling the scorer again.

    python benchmarks/adaptation_update.py [--pushes 10]

On a 100-carrot pile of friction 0.2 (outside the shipped model's range), each push is
observed by :class:`~pile_drake.foresight.switched_linear.adaptation.OnlineAdaptation` (the row updates
and ``CompiledScorer.update_rows`` for the 3,240-action grid); the baseline compiles the
adapted model's scorer afresh, as a loop without incremental updates would have to.
Prints both medians and their ratio, and checks that the updated scorer's scores equal the
fresh compile's to 1e-5 relative.
"""

import argparse
import statistics
import time

import numpy as np

from pile_drake.foresight.registry import shipped_model_path
from pile_drake.foresight.switched_linear.adaptation import OnlineAdaptation
from pile_drake.foresight.switched_linear.model import CompiledScorer, SwitchedLinearModel
from pile_drake.pile.actions import ActionGridSpec
from pile_drake.pile.params import PileParams
from pile_drake.pile.push_cycle import PushCycle, simulate_cycle
from pile_drake.pile.pymunk_engine import PilePhysics
from pile_drake.task.lyapunov import LyapunovFunction
from pile_drake.task.targets import make_target
from pile_drake.vision.raster import PileRasterizer


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--pushes", type=int, default=10)
    args = parser.parse_args()

    model = SwitchedLinearModel.load(shipped_model_path("linear"))
    physics, state = PilePhysics.random(PileParams(count=100, friction=0.2), 0)
    board = physics.params.board
    raster = PileRasterizer(physics.shapes, board, model.resolution)
    lyapunov = LyapunovFunction(make_target("square", board), model.resolution)
    actions = ActionGridSpec().build(board)
    online = OnlineAdaptation(model)
    scorer = online.model.compile(actions, lyapunov)
    rng = np.random.default_rng(0)
    observe, rows = [], []
    for _ in range(args.pushes):
        image = raster.render(physics.carrot_poses(state))
        action = (
            actions[int(np.argmin(scorer.scores(image)))]
            if rng.uniform() < 0.5
            else actions[rng.integers(len(actions))]
        )
        state = simulate_cycle(physics, state, action, PushCycle())
        after = raster.render(physics.carrot_poses(state))
        t = time.perf_counter()
        rows.append(online.observe(image, action, after))
        observe.append(time.perf_counter() - t)
    t = time.perf_counter()
    fresh = CompiledScorer(online.model, actions, lyapunov, updatable=True)
    compile_s = time.perf_counter() - t
    image = raster.render(physics.carrot_poses(state))
    a, b = scorer.scores(image), fresh.scores(image)
    rel = float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-12)))
    assert rel <= 1e-5, f"updated and fresh scorers differ by {rel:.1e}"
    med = statistics.median(observe)
    print(
        f"{len(actions)} actions, {args.pushes} pushes observed, median {statistics.median(rows):.0f} rows updated a push"
    )
    print(f"observe one push (row updates + scorer update): median {1e3 * med:.1f} ms")
    print(f"compile the scorer afresh: {1e3 * compile_s:.0f} ms")
    print(f"ratio compile / observe: {compile_s / med:.0f}x; updated vs fresh scores agree to {rel:.1e} relative")


if __name__ == "__main__":
    main()

"""Beyond the paper: how well each model ranks the pushes, against their simulated true
``V``."""

from __future__ import annotations

import numpy as np

from ...pile.actions import ActionGridSpec
from ...pile.params import PileParams
from ...pile.push_cycle import PushCycle, simulate_cycle
from ...pile.pymunk_engine import PilePhysics
from ...task.lyapunov import LyapunovFunction
from ...task.targets import make_target
from ...vision.raster import PileRasterizer
from .. import figures
from ..common import BOARD, fmt
from ..study import Context, Study


def run(ctx: Context) -> dict:
    """Per model: Spearman correlation between predicted and true V over a random subset
    of the grid at several states, and the true-V regret of the model's choice."""
    from scipy.stats import spearmanr

    from ...foresight import make_model

    cfg = ctx.cfg
    cycle = PushCycle()
    lyap = LyapunovFunction(make_target("square", BOARD), 32)
    grid = ActionGridSpec().build(BOARD)
    names = ("linear", "object-centric", "dvf-original", "dvf-affine", "identity")
    models = {n: make_model(n, board=BOARD) for n in names}
    per_model = {n: {"spearman": [], "regret": []} for n in names}
    rng = np.random.default_rng(0)
    for s in range(cfg.ranking_states):
        physics, state = PilePhysics.random(PileParams(), 1000 + s)
        raster = PileRasterizer(physics.shapes, BOARD, 32)
        image = raster.render(physics.layout.carrot_poses(state))
        actions = grid[rng.choice(len(grid), cfg.ranking_actions, replace=False)]
        true_v = np.array(
            [
                lyap.value(raster.render(physics.layout.carrot_poses(simulate_cycle(physics, state, a, cycle))))
                for a in actions
            ]
        )
        for n, m in models.items():
            m.prepare(actions, lyap)
            pred = np.asarray(m.lyapunov_values(image, actions, lyap), dtype=float)
            rho = spearmanr(pred, true_v).correlation if np.ptp(pred) > 0 else float("nan")
            per_model[n]["spearman"].append(float(rho))
            per_model[n]["regret"].append(float(true_v[int(np.argmin(pred))] - true_v.min()))
    out = {
        n: {
            "spearman": v["spearman"],
            "regret": v["regret"],
            "spearman_mean": float(np.nanmean(v["spearman"])) if np.any(np.isfinite(v["spearman"])) else float("nan"),
            "regret_mean": float(np.mean(v["regret"])),
        }
        for n, v in per_model.items()
    }
    figures.ranking_bars(out, ctx.fig_dir / "ranking.png")
    return out


def plan(ctx: Context, costs) -> list:
    """The simulated pushes and their scores, on the head."""
    from ..plan import UNIT_SECONDS

    cfg = ctx.cfg
    return [
        costs.head(
            "ranking", UNIT_SECONDS["ranking"] + UNIT_SECONDS["ranking push"] * cfg.ranking_states * cfg.ranking_actions
        )
    ]


def render(ranking: dict, cfg) -> str:
    """The section's table and figure."""
    L = [
        "## Beyond the paper: how well each model ranks the pushes",
        "",
        f"At {cfg.ranking_states} settled 100-carrot piles (seeds 1000+), {cfg.ranking_actions} random actions of "
        "the grid, each simulated to get its true `V`: the Spearman correlation between the model's predicted `V` "
        "and the true one, and the regret (true `V` of the model's choice minus the best true `V`).",
        "",
        "| model | Spearman (mean) | regret (mean, mm) |",
        "|---|---|---|",
    ]
    for m, k in ranking.items():
        L.append(f"| {m} | {fmt(k['spearman_mean'])} | {1000 * k['regret_mean']:.2f} |")
    L += ["", "![ranking](results/ranking.png)", ""]
    return "\n".join(L)


STUDY = Study("ranking", "ranking", run, render, plan=plan)

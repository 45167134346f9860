"""Compute per control step: the wall time of one decision over the whole 3,240-action
grid per model, one 100-carrot state, beside the paper's figures."""

from __future__ import annotations

import statistics
import time

from ...pile.actions import ActionGridSpec
from ...pile.params import PileParams
from ...pile.push_cycle import PushCycle
from ...pile.pymunk_engine import PilePhysics
from ...task.lyapunov import LyapunovFunction
from ...task.targets import make_target
from ...vision.raster import PileRasterizer
from ..common import BOARD, yes
from ..study import Context, Study

PAPER_SECONDS = {
    "linear": "1.00 s (CPU)",
    "object-centric": "27.00 s (CPU)",
    "dvf-affine": "4.00 s (CPU)",
    "dvf-original": "0.17 s (GPU)",
}


def run(ctx: Context) -> dict:
    """Wall time of one control step (the whole 3,240-action grid) per model, one state."""
    from ...control.greedy import greedy_action
    from ...foresight import make_model

    cfg = ctx.cfg
    physics, state = PilePhysics.random(PileParams(), 0)
    raster = PileRasterizer(physics.shapes, BOARD, 32)
    image = raster.render(physics.layout.carrot_poses(state))
    lyap = LyapunovFunction(make_target("square", BOARD), 32)
    grid = ActionGridSpec().build(BOARD)
    out = {}
    for name in ("linear", "object-centric", "dvf-affine", "dvf-original", "oracle"):
        model = make_model(
            name,
            physics=physics,
            cycle=PushCycle(),
            board=BOARD,
            oracle_max_simulated=cfg.oracle_max_simulated,
            oracle_proposal=cfg.oracle_proposal,
        )
        model.prepare(grid, lyap)
        greedy_action(model, image, grid, lyap, state)  # warm-up (caches, first-call costs)
        times = []
        for _ in range(cfg.timing_repeats):
            t = time.perf_counter()
            greedy_action(model, image, grid, lyap, state)
            times.append(time.perf_counter() - t)
        out[name] = {"seconds": statistics.median(times), "paper": PAPER_SECONDS.get(name, "-")}
    return out


def plan(ctx: Context, costs) -> list:
    """Every model's timed control steps (and a warm-up), on the head."""
    from ..plan import UNIT_SECONDS

    return [
        costs.head("compute", UNIT_SECONDS["compute"] + UNIT_SECONDS["compute repeat"] * (ctx.cfg.timing_repeats + 1))
    ]


def render(compute: dict, cfg) -> str:
    """The section's table, beside the paper's figures."""
    L = [
        "## Compute per control step",
        "",
        "One decision over the whole 3,240-action grid, 100 carrots, this "
        f"machine's CPU (median of {cfg.timing_repeats} after a warm-up), beside the paper's figures.",
        "",
        "| model | this run | paper |",
        "|---|---|---|",
    ]
    for m, c in compute.items():
        L.append(f"| {m} | {1000 * c['seconds']:.1f} ms | {c['paper']} |")
    L += [""]
    return "\n".join(L)


def claims(compute: dict) -> list[tuple[str, str, str]]:
    """Whether the linear model's control step is the cheapest of the learned models."""
    learned = {k: v["seconds"] for k, v in compute.items() if k != "oracle"}
    if "linear" not in learned:
        return []
    return [
        (
            "the linear model's control step is the cheapest (paper: 1 s vs 27 s and 4 s)",
            ", ".join(f"{k} {1000 * v:.0f} ms" for k, v in learned.items()),
            yes(min(learned, key=learned.get) == "linear"),
        )
    ]


STUDY = Study("compute", "compute", run, render, claims, plan=plan)

"""Generalisation: the shipped linear model (trained on 30-200 pieces of radius 10 mm,
friction 0.6) on piles outside that range."""

from __future__ import annotations

from ...loops.results import summarize_runs
from ...pile.params import PileParams
from ..common import CARROT_AREA, SQUARE_AREA, STUCK_METHOD, fmt, scenario, stuck_cell, too_small
from ..study import Context, Study

CONDITIONS = {
    "training range (100 pieces)": PileParams(),
    "300 pieces": PileParams(count=300),
    "15 pieces": PileParams(count=15),
    "radius 14 mm": PileParams(carrot_radius=0.014),
    "radius 7 mm": PileParams(carrot_radius=0.007),
    "friction 0.2": PileParams(friction=0.2),
    "friction 1.2": PileParams(friction=1.2),
}


def jobs(cfg) -> list[tuple[str, dict]]:
    """``(condition, scenario)`` of every closed loop: each pile, each seed."""
    return [
        (
            name,
            scenario(
                pile=pile,
                model="linear",
                seed=s,
                pushes=cfg.pushes,
                target="square",
                oracle_max_simulated=48,
                oracle_proposal="auto",
            ),
        )
        for name, pile in CONDITIONS.items()
        for s in range(cfg.generalisation_seeds)
    ]


def plan(ctx: Context, costs) -> list:
    """One map of closed loops."""
    return [costs.loops("generalisation", [job for _, job in jobs(ctx.cfg)])]


def run(ctx: Context) -> dict:
    """The shipped linear model's closed loops on each pile outside its training range."""
    from ..cached_runs import run_shipped_loops

    conditions = CONDITIONS
    items = jobs(ctx.cfg)
    by_name = {name: [] for name in conditions}
    results = run_shipped_loops([job for _, job in items], ctx.executor, "generalisation", ctx.progress)
    for (name, _), r in zip(items, results, strict=True):
        by_name[name].append(r)
    return {name: summarize_runs(runs) for name, runs in by_name.items()}


def render(g: dict, cfg) -> str:
    """The section's table, with a note when a pile cannot fit the square target."""
    L = [
        "## Generalisation",
        "",
        f"The shipped linear model (trained on 30-200 pieces of radius 10 mm, friction "
        f"0.6) on piles outside that range; square target, {cfg.pushes} pushes, seeds 0-{cfg.generalisation_seeds - 1}. "
        + STUCK_METHOD,
        "",
        "| pile | final / initial V_true | converged (<= 20%) | stuck |",
        "|---|---|---|---|",
    ]
    for name, s in g.items():
        L.append(f"| {name} | {fmt(s['mean'])} +- {fmt(s['std'])} | {s['converged']}/{s['runs']} | {stuck_cell(s)} |")
    L += [""]
    if any(name.endswith("pieces") and int(name.split()[0]) * CARROT_AREA > SQUARE_AREA for name in g):
        L += [too_small(300, "its row measures the target, not the model"), ""]
    return "\n".join(L)


def stuck(g: dict) -> list[tuple[str, str, dict]]:
    """The linear model's stuck streaks on every pile (pymunk, the raster camera)."""
    return [("pymunk", "linear", s) for s in g.values()]


STUDY = Study("generalisation", "generalisation", run, render, stuck=stuck, plan=plan)

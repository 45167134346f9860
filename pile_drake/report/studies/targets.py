"""Non-convex targets: the L, the ring and an ``S`` mask image written by the report, at
100 carrots."""

from __future__ import annotations

from pathlib import Path

from ...loops.results import summarize_runs
from .. import figures
from ..common import STUCK_METHOD, fmt, letter_target, run_loops, scenario, stuck_cell
from ..study import Context, Study


def target_specs(cfg, work: Path, write: bool = True) -> dict[str, str]:
    """Each target's name and its ``--target`` (the letter: its mask image in ``work``,
    written unless ``write`` is false)."""
    return {t: letter_target(work, write) if t == "letter" else t for t in cfg.targets}


def jobs(cfg, specs: dict) -> list[dict]:
    """The closed loops: every target, model and seed."""
    return [
        scenario(
            carrots=100,
            model=m,
            seed=s,
            pushes=cfg.target_pushes,
            target=spec,
            oracle_max_simulated=48,
            oracle_proposal="auto",
        )
        for spec in specs.values()
        for m in cfg.target_models
        for s in range(cfg.target_seeds)
    ]


def plan(ctx: Context, costs) -> list:
    """One map of closed loops."""
    return [costs.loops("non-convex targets", jobs(ctx.cfg, target_specs(ctx.cfg, ctx.work, write=False)))]


def run(ctx: Context) -> dict:
    """Each target model's closed loops on each non-convex target, and their figures."""
    cfg = ctx.cfg
    specs = target_specs(cfg, ctx.work)
    runs = run_loops(jobs(cfg, specs), ctx.executor, ctx.progress, "non-convex targets")
    out = {}
    for name, spec in specs.items():
        by_model = {m: [r for r in runs if r["model"] == m and r["target"] == spec] for m in cfg.target_models}
        figures.descent_curves(by_model, ctx.fig_dir / f"target_{name}.png", f"target {name}, 100 carrots")
        out[name] = {m: summarize_runs(rs) for m, rs in by_model.items()}
    return out


def render(targets: dict, cfg) -> str:
    """The section's table and figures."""
    L = [
        "## Non-convex targets",
        "",
        f"{cfg.target_pushes} pushes, seeds 0-{cfg.target_seeds - 1}, 100 carrots; "
        "`letter` is an `S` mask image written by the report (any square mask image works as a target). "
        + STUCK_METHOD,
        "",
        "| target | model | final / initial V_true | converged (<= 20%) | stuck |",
        "|---|---|---|---|---|",
    ]
    for t, by_model in targets.items():
        for m, s in by_model.items():
            L.append(
                f"| {t} | {m} | {fmt(s['mean'])} +- {fmt(s['std'])} | {s['converged']}/{s['runs']} | {stuck_cell(s)} |"
            )
    L += [""] + [f"![{t}](results/target_{t}.png)" for t in targets] + [""]
    return "\n".join(L)


def stuck(targets: dict) -> list[tuple[str, str, dict]]:
    """Every model's stuck streaks on every target (pymunk, the raster camera)."""
    return [("pymunk", m, s) for by_model in targets.values() for m, s in by_model.items()]


STUDY = Study("targets", "targets", run, render, stuck=stuck, plan=plan)

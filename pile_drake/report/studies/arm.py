"""The experiment: the iiwa executes the pushes and a rendered RGB camera gives the image
(docs/arm.md), the models trained on raster images only."""

from __future__ import annotations

import statistics

from ...loops.results import summarize_runs
from ...scenario import ClosedLoopScenario
from ..common import STUCK_METHOD, fmt, stuck_cell, yes
from ..study import Context, Study


def jobs(cfg) -> list[dict]:
    """The closed loops through the arm and the rendered camera: each model, each seed."""
    from ...scenario import arm_scenario

    return [
        arm_scenario(ClosedLoopScenario(model=model, seed=s, pushes=cfg.arm_pushes)).to_dict()
        for model in cfg.arm_models
        for s in range(cfg.arm_seeds)
    ]


def plan(ctx: Context, costs) -> list:
    """One map of closed loops."""
    return [costs.loops("arm loops", jobs(ctx.cfg))]


def run(ctx: Context) -> dict:
    """Per model: the closed loops through the arm and the rendered camera (each one a
    worker's task, as every study's loops), their tracking and speed."""
    from ..cached_runs import run_shipped_loops

    cfg = ctx.cfg
    scenarios = jobs(cfg)
    results = run_shipped_loops(scenarios, ctx.executor, "arm loops", ctx.progress)
    out = {}
    for model in cfg.arm_models:
        runs = [r for s, r in zip(scenarios, results, strict=True) if s["model"] == model]
        out[model] = {
            **summarize_runs(runs, converge_at=0.3),
            "max_tracking_mm": max(1000 * r["arm_tracking"]["max_contact_tracking_error_m"] for r in runs),
            "max_speed_ratio": max(r["arm_tracking"]["max_joint_speed_over_limit"] for r in runs),
            "unreachable": sum(r["arm_tracking"]["unreachable_pushes"] for r in runs),
            "camera_diff": statistics.mean(r["camera_vs_raster_mean_abs"] for r in runs),
            "seconds_per_push": statistics.mean(r["wall_seconds_per_push"] for r in runs),
        }
    return out


def render(arm: dict, cfg) -> str:
    """The section's table."""
    L = [
        "## The experiment: arm and rendered camera",
        "",
        f"The iiwa executes the pushes, a rendered RGB camera and `RgbToPileImage` give the image; the models "
        f"were trained on raster images only (docs/arm.md). {cfg.arm_pushes} pushes, seeds 0-{cfg.arm_seeds - 1}; "
        "*converged*: final `V_true` <= 30% of initial. " + STUCK_METHOD,
        "",
        "| model | final / initial V_true | converged | max tracking (mm) | max joint speed / limit | unreachable "
        "| camera vs raster | s / push | stuck |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for m, a in arm.items():
        L.append(
            f"| {m} | {fmt(a['mean'])} +- {fmt(a['std'])} | {a['converged']}/{a['runs']} | {a['max_tracking_mm']:.2f} "
            f"| {a['max_speed_ratio']:.2f} | {a['unreachable']} | {a['camera_diff']:.4f} | {a['seconds_per_push']:.1f} "
            f"| {stuck_cell(a)} |"
        )
    L += [""]
    return "\n".join(L)


def claims(arm: dict) -> list[tuple[str, str, str]]:
    """Whether the linear model works with the arm and camera without retraining."""
    if "linear" not in arm:
        return []
    a = arm["linear"]
    return [
        (
            "models trained on simulated 2D images work on the arm + camera setup without retraining",
            f"linear with the arm: {a['converged']}/{a['runs']} seeds at <= 30% of the initial V_true",
            yes(a["converged"] >= 0.8 * a["runs"]),
        )
    ]


def stuck(arm: dict) -> list[tuple[str, str, dict]]:
    """Every model's stuck streaks with the arm and the rendered camera (pymunk)."""
    return [("pymunk, arm and rendered camera", m, a) for m, a in arm.items()]


STUDY = Study("arm", "arm", run, render, claims, stuck=stuck, plan=plan)

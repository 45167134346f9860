"""Closed loop: descent curves of every model on the square target, per pile size, and
predicted against realised change of ``V`` per push (the core loop of ``pile-drake
sweep``, identical to the Drake diagram)."""

from __future__ import annotations

from ...loops.results import summarize_runs
from .. import figures
from ..common import CARROT_AREA, SQUARE_AREA, STUCK_METHOD, fmt, run_loops, scenario, stuck_cell, too_small, yes
from ..study import Context, Study


def jobs(cfg, count: int) -> list[dict]:
    """The closed loops of one pile size: every model, every seed."""
    return [
        scenario(
            carrots=count,
            model=m,
            seed=s,
            pushes=cfg.pushes,
            target="square",
            oracle_max_simulated=cfg.oracle_max_simulated,
            oracle_proposal=cfg.oracle_proposal,
        )
        for m in cfg.loop_models
        for s in range(cfg.seeds)
    ]


def plan(ctx: Context, costs) -> list:
    """A map of closed loops per pile size."""
    return [costs.loops(f"closed loops, {n} carrots", jobs(ctx.cfg, n)) for n in ctx.cfg.pile_sizes]


def run(ctx: Context) -> dict:
    """Per pile size: each model's run statistics; the descent figures and the ``dV``
    scatter of the largest pile."""
    cfg = ctx.cfg
    out = {}
    for count in cfg.pile_sizes:
        runs = run_loops(jobs(cfg, count), ctx.executor, ctx.progress, f"closed loops, {count} carrots")
        by_model = {m: [r for r in runs if r["model"] == m] for m in cfg.loop_models}
        figures.descent_curves(
            by_model,
            ctx.fig_dir / f"descent_{count}.png",
            f"{count} carrots, square target, {cfg.seeds} initial conditions",
        )
        out[count] = {"summary": {m: summarize_runs(rs) for m, rs in by_model.items()}, "runs": by_model}
    largest = out[max(cfg.pile_sizes)]["runs"]
    figures.delta_v_scatter(largest, ctx.fig_dir / "delta_v.png")
    return {str(k): v["summary"] for k, v in out.items()}


def _oracle_subset(cfg) -> str:
    n = cfg.oracle_max_simulated
    if cfg.oracle_proposal == "random":
        return f"a random {n} of the candidates"
    model = "switched-linear" if cfg.oracle_proposal in ("auto", "linear") else cfg.oracle_proposal
    return f"the {n} candidates the {model} model predicts best"


def render(loops: dict, cfg) -> str:
    """The section's table per pile size, its figures and notes."""
    L = [
        "## Closed loop: descent curves",
        "",
        f"Square target, {cfg.pushes} pushes, seeds 0-{cfg.seeds - 1} (the pile's initial condition), the core loop "
        f"of `pile-drake sweep` (identical to the Drake diagram); the oracle simulates "
        f"{_oracle_subset(cfg)} at each step. *Converged*: final `V_true` <= 20% of initial. " + STUCK_METHOD,
        "",
    ]
    for count, summary in loops.items():
        L += [
            f"### {count} carrots",
            "",
            "| model | final / initial V_true (mean +- std) | converged | stuck: longest streak (runs ending stuck: "
            "final / initial V_true against the rest) | control step (median) |",
            "|---|---|---|---|---|",
        ]
        for m, s in summary.items():
            L.append(
                f"| {m} | {fmt(s['mean'])} +- {fmt(s['std'])} | {s['converged']}/{s['runs']} | {stuck_cell(s)} "
                f"| {1000 * s['median_control_seconds']:.0f} ms |"
            )
        L += ["", f"![descent {count}](results/descent_{count}.png)", ""]
        if int(count) * CARROT_AREA > SQUARE_AREA:
            L += [too_small(int(count), "these rows measure the target as much as the controller"), ""]
    L += ["Predicted against realised change of `V` per push (largest pile):", "", "![dV](results/delta_v.png)", ""]
    return "\n".join(L)


def claims(loops: dict) -> list[tuple[str, str, str]]:
    """Convergence on the largest pile and the oracle as the upper bound (DVF-Original's
    stuck streaks are the page's claim over every study, :mod:`pile_drake.report.stuck`)."""
    out = []
    largest = max(loops, key=int)
    big = loops[largest]
    if "linear" in big and "oracle" in big:
        out.append(
            (
                f"the switched-linear loop drives the pile into the target ({largest} carrots)",
                f"converged linear {big['linear']['converged']}/{big['linear']['runs']}, oracle "
                f"{big['oracle']['converged']}/{big['oracle']['runs']}",
                yes(big["linear"]["converged"] >= 0.8 * big["linear"]["runs"]),
            )
        )
    rows = []
    for n, by_model in loops.items():
        learned = [m for m in by_model if m not in ("oracle", "identity")]
        if "oracle" in by_model and learned:
            best = min(learned, key=lambda m: by_model[m]["mean"])
            rows.append((n, by_model["oracle"]["mean"], best, by_model[best]["mean"]))
    if rows:
        out.append(
            (
                "(design) the oracle is the upper bound: no learned model ends lower on average",
                "; ".join(f"{n} carrots: oracle {o:.3f}, best model {b} {v:.3f}" for n, o, b, v in rows),
                yes(all(o <= v for _, o, _, v in rows)),
            )
        )
    return out


def stuck(loops: dict) -> list[tuple[str, str, dict]]:
    """Every model's stuck streaks on every pile size (pymunk, the raster camera)."""
    return [("pymunk", m, s) for summary in loops.values() for m, s in summary.items()]


STUDY = Study("loops", "closed loops", run, render, claims, stuck=stuck, plan=plan)

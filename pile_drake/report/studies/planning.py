"""The report's planning study: the switched-linear model planning ``H`` pushes ahead
(:mod:`pile_drake.control.planning`) against the greedy step, other models' greedy step and
the oracle, on targets that fit the pile (a square sized so that the carrots cover
``planning_fill`` of it, at 100, 200 and 300 carrots: the fair large-pile benchmark) and
on the non-convex targets at 100 carrots. Every run is kept in the work
folder as it finishes (:mod:`pile_drake.report.cached_runs`)."""

from __future__ import annotations

from pathlib import Path

from .. import figures
from ..cached_runs import loop_seconds, run_cached_loops
from ..common import FLOOR, STUCK_METHOD, fmt, letter_target, scenario, stuck_cell, summary_row
from ..study import Context, Study


def settings(cfg, work: Path, write: bool = True) -> dict[str, dict]:
    """Each condition of the study by name: its piece count, target and fill (the
    letter's mask image written into ``work`` unless ``write`` is false)."""
    out = {
        f"{n} carrots, sized square": {"carrots": n, "target": "square", "fill": cfg.planning_fill}
        for n in cfg.planning_sizes
    }
    for t in cfg.planning_targets:
        spec = letter_target(work, write) if t == "letter" else t
        out[f"target {t}, 100 carrots"] = {"carrots": 100, "target": spec, "fill": 0.0}
    return out


def compared_models(cfg) -> list[tuple]:
    """The other models on the same piles: ``(model, horizons, seeds, sized squares only)``."""
    return [(m, tuple(hs), int(n), bool(sized)) for m, hs, n, sized in cfg.planning_compare]


def jobs(cfg, conditions: dict) -> list[tuple]:
    """``((condition, row label), run name, scenario)`` of every closed loop, seed by
    seed."""
    jobs = []
    # seed by seed: a study stopped part way has whole seeds of every row
    compare = compared_models(cfg)
    for seed in range(max([cfg.planning_seeds, cfg.planning_oracle_seeds] + [n for _, _, n, _ in compare])):
        for name, setting in conditions.items():
            rows = [(f"linear, H={h}", "linear", h) for h in cfg.planning_horizons if seed < cfg.planning_seeds]
            rows += [
                (f"{m} (H={h})", m, h)
                for m, hs, n, sized in compare
                for h in hs
                if seed < n and (setting["fill"] or not sized)
            ]
            rows += [("oracle (H=1)", "oracle", 1)] if seed < cfg.planning_oracle_seeds else []
            for label, model, h in rows:
                jobs.append(
                    (
                        (name, label),
                        f"{name}_{label}_{seed}",
                        scenario(
                            carrots=setting["carrots"],
                            model=model,
                            seed=seed,
                            pushes=cfg.planning_pushes,
                            target=setting["target"],
                            target_fill=setting["fill"],
                            horizon=h,
                            beam=cfg.planning_beam,
                            oracle_max_simulated=cfg.oracle_max_simulated,
                            oracle_proposal=cfg.oracle_proposal,
                        ),
                    )
                )
    return jobs


def plan(ctx: Context, costs) -> list:
    """One map of closed loops (those kept in the work folder are not run again)."""
    work = Path(ctx.work) / "planning"
    return [costs.cached_loops("planning loops", jobs(ctx.cfg, settings(ctx.cfg, work, write=False)), work / "runs")]


def run(ctx: Context) -> dict:
    """The planning table (condition x horizon, and the oracle) and a descent figure per
    condition."""
    cfg = ctx.cfg
    work = Path(ctx.work) / "planning"
    conditions = settings(cfg, work)
    compare = compared_models(cfg)
    runs = run_cached_loops(jobs(cfg, conditions), work / "runs", ctx.executor, "planning loops", ctx.progress)
    table = {}
    for i, name in enumerate(conditions):
        by_label = {label: sorted(rs, key=lambda r: r["seed"]) for (n, label), rs in sorted(runs.items()) if n == name}
        figures.descent_curves(by_label, ctx.fig_dir / f"planning_{i}.png", name)
        table[name] = {label: summary_row(rs) for label, rs in by_label.items()}
    return {
        "seeds": cfg.planning_seeds,
        "oracle_seeds": cfg.planning_oracle_seeds,
        "pushes": cfg.planning_pushes,
        "compare": [{"model": m, "horizons": list(hs), "seeds": n, "sized_only": sized} for m, hs, n, sized in compare],
        "beam": cfg.planning_beam,
        "fill": cfg.planning_fill,
        "table": table,
        "loop_seconds": loop_seconds(runs),
        "figures": [f"planning_{i}.png" for i in range(len(conditions))],
    }


def _row(label: str, c: dict) -> str:
    p20 = "-" if c["pushes_to_20"] is None else f"{c['pushes_to_20']:.0f} ({c['reached']}/{c['runs']})"
    return (
        f"| {label} | {fmt(c['mean'])} +- {fmt(c['std'])} | {c['converged']}/{c['runs']} | {p20} | "
        f"{c['ms_per_step']:.1f} | {stuck_cell(c)} |"
    )


def _within(table: dict, name: str, label: str) -> str:
    """The aim's check for one condition: the planner's final V_true and pushes to 20%
    within 1.3x of the oracle's (a final V_true under ``FLOOR`` of the initial counts as
    the oracle's when the oracle's is too)."""
    rows = table[name]
    if "oracle (H=1)" not in rows or label not in rows:
        return ""
    p, o = rows[label], rows["oracle (H=1)"]
    v_ok = p["mean"] <= max(1.3 * o["mean"], FLOOR)
    k_ok = (
        p["pushes_to_20"] is not None and o["pushes_to_20"] is not None and p["pushes_to_20"] <= 1.3 * o["pushes_to_20"]
    )
    pk = "never" if p["pushes_to_20"] is None else f"{p['pushes_to_20']:.0f}"
    ok = "never" if o["pushes_to_20"] is None else f"{o['pushes_to_20']:.0f}"
    return (
        f"{name}: the best linear row ({label}) ends at {p['mean']:.3f} of the initial `V_true` against the "
        f"oracle's {o['mean']:.3f}, and reaches 20% in {pk} pushes against {ok}: "
        f"{'within' if v_ok and k_ok else 'not within'} the aim of 1.3x the oracle's (below {FLOOR} of the "
        "initial `V_true` a pile is in the target, and ratios mean nothing)."
    )


def render(t: dict | None, cfg) -> str:
    """The study's section (none in runs older than the study)."""
    if t is None:
        return ""
    # the other models that planned beyond one push ("object-centric (H=2)")
    planners = sorted(
        {lab.split(" (H=")[0] for rows in t["table"].values() for lab in rows if " (H=" in lab and "(H=1)" not in lab}
    )
    L = [
        "## Planning several pushes ahead",
        "",
        "The switched-linear model predicts images, so it can plan: a beam search keeps the "
        f"{t['beam']} best push sequences at each depth, scores every next push on each predicted image with the "
        "compiled scorer, and executes the first push of the best sequence after H pushes (`--horizon H --beam K`; "
        "H=1 is the paper's greedy step); any model that predicts images plans the same way"
        + (f" (here: {', '.join(planners)})" if planners else "")
        + ". The oracle simulates the true pile, one push ahead: planning with it would simulate its "
        "candidates again on each of the K kept piles at every depth, about K+1 times its seconds a step, hours "
        "for this study. Sized square: the "
        f"default square scaled so that the pile's carrots cover {t['fill']:.0%} of it (`--target-fill`): the "
        "default square cannot hold 200 carrots. "
        f"{t['pushes']} pushes, seeds 0-{t['seeds'] - 1} ("
        + "; ".join(
            [f"the oracle: 0-{t['oracle_seeds'] - 1}"]
            + [
                f"{c['model']}: 0-{c['seeds'] - 1}" + (", sized squares only" if c.get("sized_only") else "")
                for c in t.get("compare", [])
                if c["seeds"] != t["seeds"] or c.get("sized_only")
            ]
        )
        + "); *converged*: final "
        "`V_true` <= 20% of initial; *pushes to 20%*: median over the runs that got there (how many); *ms per "
        "step*: median wall time of one decision. " + STUCK_METHOD,
        "",
    ]
    for i, (name, rows) in enumerate(t["table"].items()):
        L += [
            f"**{name}**",
            "",
            "| controller | final / initial V_true | converged | pushes to 20% | ms per step | stuck |",
            "|---|---|---|---|---|---|",
        ]
        L += [_row(label, c) for label, c in rows.items()]
        best = min((lab for lab in rows if lab.startswith("linear")), key=lambda lab: rows[lab]["mean"], default=None)
        verdict = _within(t["table"], name, best) if best else ""
        L += ["", *([verdict, ""] if verdict else []), f"![{name}](results/{t['figures'][i]})", ""]
    return "\n".join(L + _planning_reading(t["table"]))


def _planning_reading(table: dict) -> list[str]:
    """What planning ahead bought the linear model, read from the table: the conditions
    where its best H > 1 row ended lower than H=1 by more than the spread of H=1's runs
    (and above ``FLOOR``, where a difference means something), and what a decision cost."""
    better, compared, ms_greedy, ms_planned = [], 0, [], []
    for name, rows in table.items():
        greedy = rows.get("linear, H=1")
        planned = [c for lab, c in rows.items() if lab.startswith("linear, H=") and lab != "linear, H=1"]
        if not greedy or not planned:
            continue
        compared += 1
        best = min(planned, key=lambda c: c["mean"])
        if best["mean"] < greedy["mean"] - greedy["std"] and greedy["mean"] > FLOOR:
            better.append(name)
        ms_greedy.append(greedy["ms_per_step"])
        ms_planned += [c["ms_per_step"] for c in planned]
    if not compared:
        return []
    return [
        f"Planning ahead with the linear model ended lower than its greedy step, by more than the greedy runs' "
        f"spread, on {len(better)} of {compared} conditions"
        + (f" ({', '.join(better)})" if better else "")
        + f"; a planned decision took {min(ms_planned):.0f}-{max(ms_planned):.0f} ms against the greedy step's "
        f"{min(ms_greedy):.1f}-{max(ms_greedy):.1f} ms.",
        "",
    ]


def model_of(label: str) -> str:
    """The model of a row's label: ``linear, H=2`` and ``object-centric (H=1)`` by model."""
    return label.split(",")[0].split(" (")[0]


def stuck(t: dict | None) -> list[tuple[str, str, dict]]:
    """Every controller's stuck streaks on every condition (pymunk, the raster camera),
    by model."""
    return [("pymunk", model_of(label), c) for rows in (t or {}).get("table", {}).values() for label, c in rows.items()]


STUDY = Study("planning", "planning", run, render, stuck=stuck, optional=True, alone=True, plan=plan)

"""The transfer study across physics engines: the paper's sim-to-real test with Drake's
multibody pile standing in for the real one.

Models trained on pymunk data run unchanged in closed loop on both piles, seen by the
rendered camera; then the linear model is fitted again on push-frame pairs collected on
each engine, and every fit is tested on every engine's random-action pairs (trained on A,
tested on B). Every closed-loop run is kept in the work folder as soon as it finishes, so
an interrupted report resumes where it stopped.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import figures
from ..cached_runs import loop_seconds, run_cached_loops
from ..common import BOARD, STUCK_METHOD, collect_pairs, fitted_model, fmt, scenario, stuck_cell, summary_row, yes
from ..study import Context, Study

ENGINES = ("pymunk", "multibody")
#: collection seeds per engine: (push-frame, random)
SEEDS = {"pymunk": (200, 201), "multibody": (300, 301)}


def engine_collection(engine: str, kind: str, cfg, work) -> tuple:
    """:func:`~..common.collect_pairs`' arguments (after the executor's) of the study's
    pairs of ``kind`` (push-frame or random) on ``engine``'s pile."""
    n, seed = {
        "push-frame": (cfg.transfer_pairs, SEEDS[engine][0]),
        "random": (cfg.transfer_test_pairs, SEEDS[engine][1]),
    }[kind]
    return kind, n, seed, Path(work) / "transfer", engine, cfg.transfer_collect_carrots


def engine_pairs(engine: str, kind: str, cfg, work, executor, progress: bool) -> dict:
    """The study's pairs of ``kind`` (push-frame or random) on ``engine``'s pile, in the
    transfer study's folder of ``work`` (collected once, resumed if interrupted)."""
    kind, n, seed, folder, plant, carrots = engine_collection(engine, kind, cfg, work)
    return collect_pairs(kind, n, seed, folder, executor, progress, plant, carrots)


def loop_jobs(cfg, labels: dict) -> list[tuple]:
    """``((engine, label), run name, scenario)`` of the closed loops of ``labels``
    (label: (model, model file or "")) on both engines, seed by seed (a study stopped part
    way has whole seeds of every model and engine)."""
    jobs = []
    seeds = {
        label: cfg.transfer_dvf_seeds
        if model.startswith("dvf")
        else cfg.transfer_refit_seeds
        if path
        else cfg.transfer_seeds
        for label, (model, path) in labels.items()
    }
    for seed in range(max(seeds.values(), default=0)):
        for label, (model, path) in labels.items():
            for engine in ENGINES:
                if seed < seeds[label]:
                    jobs.append(
                        (
                            (engine, label),
                            f"{engine}_{label}_{seed}",
                            scenario(
                                carrots=cfg.transfer_carrots,
                                model=model,
                                seed=seed,
                                pushes=cfg.transfer_pushes,
                                plant=engine,
                                camera="rendered",
                                model_path=path,
                            ),
                        )
                    )
    return jobs


def label_groups(cfg, multibody_fit: str) -> list[dict]:
    """The study's closed loops in the order it runs them, as groups of labels: the
    cheapest first, the DVF models (a decision costs seconds) after the datasets, and the
    loops of the linear model fitted on multibody pairs (at ``multibody_fit``), which the
    issue did not ask for, last: an interrupted study keeps the most."""
    labels = {m: (m, "") for m in cfg.transfer_models}
    return [
        {k: v for k, v in labels.items() if not v[0].startswith("dvf")},
        {k: v for k, v in labels.items() if v[0].startswith("dvf")},
        {"linear (fit on multibody)": ("linear", multibody_fit)} if cfg.transfer_refit_seeds else {},
    ]


def plan(ctx: Context, costs) -> list:
    """The loops of the shipped models, the datasets and fits per engine, the DVF loops,
    the multibody fit's loops (the runs, chunks and fits the work folder holds are kept),
    and the prediction table on the head."""
    from ..common import fitted_path, pairs_store
    from ..plan import UNIT_SECONDS

    cfg, folder = ctx.cfg, Path(ctx.work) / "transfer" / "runs"

    def loops(labels):
        return costs.cached_loops("transfer loops", loop_jobs(cfg, labels), folder)

    stores = {
        (e, kind): pairs_store(*engine_collection(e, kind, cfg, ctx.work))
        for e in ENGINES
        for kind in ("push-frame", "random")
    }
    cheap, dvf, refit = label_groups(cfg, str(fitted_path(stores["multibody", "push-frame"][1])))
    out = [loops(cheap)]
    out += [costs.collection(f"collect {kind}, {e}", *store) for (e, kind), store in stores.items()]
    for e in ENGINES:
        out += costs.fit(f"fit on {e}", cfg.transfer_pairs, path=fitted_path(stores[e, "push-frame"][1]))
    out += [loops(dvf), loops(refit)]
    return out + [costs.head("transfer predictions", 4 * 2 * cfg.transfer_test_pairs * UNIT_SECONDS["prediction pair"])]


def run(ctx: Context) -> dict:
    """The study: datasets and linear fits per engine, the cross-engine prediction table,
    and the closed loops (models x engines x seeds) with their descent curves."""
    from ...foresight import make_model
    from ...foresight.evaluation import prediction_errors, summarize

    cfg, executor, progress, workers = ctx.cfg, ctx.executor, ctx.progress, ctx.workers
    root, work = Path(ctx.work), Path(ctx.work) / "transfer"

    def loops(labels: dict) -> dict:
        return run_cached_loops(loop_jobs(cfg, labels), work / "runs", executor, "transfer loops", progress)

    # The shipped models were trained on pymunk data only.
    cheap, dvf, _ = label_groups(cfg, "")
    runs = loops(cheap)
    data = {
        engine: {kind: engine_pairs(engine, kind, cfg, root, executor, progress) for kind in ("push-frame", "random")}
        for engine in ENGINES
    }
    fits = {engine: fitted_model(data[engine]["push-frame"], workers, progress, executor) for engine in ENGINES}
    runs.update(loops(dvf))
    refit = label_groups(cfg, fits["multibody"])[2]
    runs.update(loops(refit))
    labels = {**{m: (m, "") for m in cfg.transfer_models}, **refit}

    predictors = {
        "identity": make_model("identity", board=BOARD),
        "linear (shipped)": make_model("linear", board=BOARD),
    }
    predictors.update({f"linear (fit on {e})": make_model("linear", board=BOARD, model_path=fits[e]) for e in ENGINES})
    prediction = {
        name: {
            e: summarize(prediction_errors(model, data[e]["random"]["data"].arrays()))["mean_frobenius"]
            for e in ENGINES
        }
        for name, model in predictors.items()
    }

    table = {}
    for engine in ENGINES:
        by_label = {label: sorted(runs[(engine, label)], key=lambda r: r["seed"]) for label in labels}
        figures.descent_curves(
            by_label,
            ctx.fig_dir / f"transfer_descent_{engine}.png",
            f"{engine} pile, rendered camera, {cfg.transfer_carrots} carrots, "
            f"{cfg.transfer_seeds} initial conditions ({cfg.transfer_dvf_seeds} for DVF"
            + (f", {cfg.transfer_refit_seeds} for the multibody fit)" if refit else ")"),
        )
        for label, rs in by_label.items():
            table.setdefault(label, {})[engine] = {
                **summary_row(rs),
                "faults": sum(1 for r in rs if r.get("fault")),
                "seconds_per_push": float(np.mean([r["wall_seconds_per_push"] for r in rs])),
                "max_piece_speed": max((st.get("max_piece_speed", 0.0) for r in rs for st in r["steps"]), default=0.0),
                "max_layers": max((st.get("layers", 1) for r in rs for st in r["steps"]), default=1),
                "off_board": sum(r["final"]["carrots_off_board"] or 0 for r in rs),
            }
    return {
        "carrots": cfg.transfer_carrots,
        "seeds": cfg.transfer_seeds,
        "dvf_seeds": cfg.transfer_dvf_seeds,
        "refit_seeds": cfg.transfer_refit_seeds,
        "pushes": cfg.transfer_pushes,
        "datasets": {
            e: {k: {kk: vv for kk, vv in v.items() if kk != "data"} for k, v in d.items()} for e, d in data.items()
        },
        "fits": fits,
        "prediction": prediction,
        "loops": table,
        "loop_seconds": loop_seconds(runs),
    }


def _fewer_seeds(t: dict) -> str:
    """The rows run on fewer seeds than the study's, as a parenthesis ('' if none)."""
    fewer = [
        f"0-{n - 1} for {what}"
        for n, what in (
            (t.get("dvf_seeds", t["seeds"]), "the DVF models, whose decisions take seconds on a CPU"),
            (t.get("refit_seeds", t["seeds"]), "the multibody fit"),
        )
        if 0 < n != t["seeds"]
    ]
    return f" ({'; '.join(fewer)})" if fewer else ""


def _paper_question(loops: dict, engines: list) -> list[str]:
    """The paper's question, answered from the table: on the second engine, does DVF-Affine
    fail where the linear model succeeds?"""
    if "linear" not in loops or "dvf-affine" not in loops or len(engines) < 2:
        return []
    other = engines[-1]

    def said(label):
        c = loops[label][other]
        return f"{label} converged in {c['converged']} of {c['runs']} runs (final / initial `V_true` {fmt(c['mean'])})"

    lin, aff = loops["linear"][other], loops["dvf-affine"][other]
    verdict = (
        "DVF-Affine fails where the linear model succeeds, as on the paper's real pile"
        if lin["converged"] / lin["runs"] >= 0.8 and aff["converged"] / aff["runs"] <= 0.5
        else "unlike the paper's real pile, DVF-Affine does not fail where the linear model succeeds"
        if aff["converged"] / aff["runs"] >= lin["converged"] / lin["runs"] - 0.2
        else "DVF-Affine does worse than the linear model, though it does not fail outright"
    )
    return [f"**The paper's question, on the {other} pile:** {said('linear')}; {said('dvf-affine')}: {verdict}.", ""]


def _stuck_table(loops: dict, engines: list) -> list[str]:
    """Every model's stuck streaks per engine (rows of runs kept from before the pushes'
    displacement was recorded: n/a)."""
    L = [STUCK_METHOD, "", "| model | " + " | ".join(f"{e}: stuck" for e in engines) + " |"]
    L.append("|---|" + "---|" * len(engines))
    L += [f"| {label} | " + " | ".join(stuck_cell(per[e]) for e in engines) + " |" for label, per in loops.items()]
    return L + [""]


def render(t: dict | None, cfg) -> str:
    """The study's section (none in runs older than the study)."""
    if t is None:
        return ""
    engines = list(next(iter(t["prediction"].values())))
    L = [
        "## Across physics engines: the paper's sim-to-real test with Drake's multibody pile",
        "",
        "The paper trains in simulation and tests on the real pile. Here the second pile is Drake's: the same piece "
        "shapes and initial piles as pymunk's, as free bodies in a `MultibodyPlant` pushed by a PD-driven bar "
        f"(docs/multibody.md), seen by the rendered camera. {t['carrots']} carrots, square target, "
        f"{t['pushes']} pushes, seeds 0-{t['seeds'] - 1}{_fewer_seeds(t)}; "
        "*converged*: final `V_true` <= 20% of initial; "
        "*pushes to 20%*: median over the runs that got there. "
        + (
            "Every model but the last row was trained on pymunk data only."
            if t.get("refit_seeds", 1)
            else "Every model was trained on pymunk data only."
        ),
        "",
        "| model | "
        + " | ".join(f"{e}: final / initial V_true | {e}: converged | {e}: pushes to 20%" for e in engines)
        + " |",
        "|---|" + "---|---|---|" * len(engines),
    ]
    for label, per in t["loops"].items():
        cells = []
        for e in engines:
            c = per[e]
            p20 = "-" if c["pushes_to_20"] is None else f"{c['pushes_to_20']:.0f}"
            cells.append(f"{fmt(c['mean'])} +- {fmt(c['std'])} | {c['converged']}/{c['runs']} | {p20}")
        L.append(f"| {label} | " + " | ".join(cells) + " |")
    L += [
        "",
        *_paper_question(t["loops"], engines),
        *_stuck_table(t["loops"], engines),
        *[f"![{e} descent](results/transfer_descent_{e}.png)" for e in engines],
        "",
    ]
    mb = [c["multibody"] for c in t["loops"].values() if "multibody" in c]
    if mb:
        L += [
            f"Multibody physics over these runs: {sum(c['faults'] for c in mb)} runs stopped by a pile fault, "
            f"{sum(c['off_board'] for c in mb)} pieces off the board at the end, fastest piece at image time "
            f"{1000 * max(c['max_piece_speed'] for c in mb):.2f} mm/s, at most {max(c['max_layers'] for c in mb)} "
            f"layer(s); {sum(c['seconds_per_push'] for c in mb) / len(mb):.1f} s of wall time per push "
            "(camera and model included).",
            "",
        ]
    d = t["datasets"]
    L += [
        "Prediction error `||f(I, u) - I'||_F` (mean) of the linear model fitted on each engine's push-frame pairs "
        "(local-support NNLS, as shipped), tested on each engine's random-action pairs: "
        + "; ".join(
            f"{e}: {d[e]['push-frame']['pairs']} training pairs (seed {d[e]['push-frame']['seed']}), "
            f"{d[e]['random']['pairs']} test pairs (seed {d[e]['random']['seed']})"
            for e in engines
        )
        + ".",
        "",
        "| trained on \\ tested on | " + " | ".join(engines) + " |",
        "|---|" + "---|" * len(engines),
    ]
    for name, per in t["prediction"].items():
        L.append(f"| {name} | " + " | ".join(fmt(per[e]) for e in engines) + " |")
    L += [""]
    return "\n".join(L)


def claims(t: dict | None) -> list[tuple[str, str, str]]:
    """Whether the linear model works on the multibody pile where DVF-Affine does not."""
    loops = (t or {}).get("loops", {})
    if not all("multibody" in loops.get(m, {}) for m in ("linear", "dvf-affine")):
        return []
    lin, aff = loops["linear"]["multibody"], loops["dvf-affine"]["multibody"]
    return [
        (
            "sim-to-real: the linear model, trained in simulation, still works on another pile where "
            "DVF-Affine does not (here: pymunk-trained, on Drake's multibody pile)",
            f"final / initial V_true on the multibody pile: linear {lin['mean']:.3f} "
            f"({lin['converged']}/{lin['runs']} converged), DVF-Affine {aff['mean']:.3f} "
            f"({aff['converged']}/{aff['runs']})",
            yes(lin["converged"] >= 0.8 * lin["runs"] and aff["mean"] > lin["mean"]),
        )
    ]


def stuck(t: dict | None) -> list[tuple[str, str, dict]]:
    """Every model's stuck streaks on each engine's pile, seen by the rendered camera."""
    return [
        (f"{engine}, rendered camera", label, cell)
        for label, per in (t or {}).get("loops", {}).items()
        for engine, cell in per.items()
    ]


STUDY = Study("transfer", "transfer", run, render, claims, stuck=stuck, optional=True, alone=True, plan=plan)

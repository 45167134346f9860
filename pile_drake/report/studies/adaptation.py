"""The report's adaptation study: the shipped switched-linear model learning online from
the pushes it executes (:mod:`pile_drake.foresight.switched_linear.adaptation`), on piles outside its
training range, against the same model fixed. Per pile kind: the next push's prediction
error of the adapted and the fixed model over the same pushes of the adapting loops (pushes
1-10 and 21-30), and both loops' final / initial ``V_true``.

Beside them, on the same pushes, the *reference*: the shipped recipe fitted on the pile's
own push-frame pairs (``adaptation_reference_pairs`` of them; for the multibody pile the
transfer study's fit), which learns nothing during the run. It is what a switched-linear
model can reach on that pile, so it bounds what adaptation can gain: the rest of the error
is what no linear map of the image predicts (where each piece lands)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...pile.params import PileParams
from ...scenario import RlsAdaptation
from .. import figures
from ..cached_runs import loop_seconds, run_cached_loops, slug
from ..common import (
    FLOOR,
    STUCK_METHOD,
    collect_pairs,
    fitted_model,
    fitted_path,
    fmt,
    pairs_store,
    scenario,
    stuck_cell,
    summary_row,
)
from ..study import Context, Study
from .transfer import engine_collection

#: the piles, by name: (pile parameters, plant, target fill)
PILES = {
    "radius 14 mm": (PileParams(carrot_radius=0.014), "pymunk", 0.0),
    "friction 0.2": (PileParams(friction=0.2), "pymunk", 0.0),
    "friction 1.2": (PileParams(friction=1.2), "pymunk", 0.0),
    "300 carrots, sized square": (PileParams(count=300), "pymunk", 0.6),
    "multibody pile": (PileParams(), "multibody", 0.0),
}


#: push-frame collection seed of each pile's reference fit (the pymunk piles)
REFERENCE_SEED = 500


def window(runs: list[dict], key: str, first: int, last: int) -> float | None:
    """Mean of ``key`` (``errors`` or ``fixed_errors``) over observed pushes ``first`` to
    ``last`` (1-based, inclusive) of the adapting runs (None if no run got that far)."""
    values = [e for r in runs for e in r["adaptation"].get(key, [])[first - 1 : last]]
    return float(np.mean(values)) if values else None


def reference_collections(cfg, work) -> dict:
    """Per pile: :func:`~..common.collect_pairs`' arguments (after the executor's) of the
    pairs of its reference fit (the multibody pile: the transfer study's)."""
    folder = Path(work) / "adaptation"
    out = {}
    for i, (name, (pile, plant, _)) in enumerate(PILES.items()):
        if plant == "multibody":
            out[name] = engine_collection("multibody", "push-frame", cfg, work)
        else:
            count = (pile.count, pile.count) if pile.count > 200 else None  # the collection's own range holds the rest
            args = ("push-frame", cfg.adaptation_reference_pairs, REFERENCE_SEED + i, folder)
            out[name] = (*args, "pymunk", count, pile, slug(name))
    return out


def reference_fits(cfg, work, workers: int, executor, progress: bool) -> dict:
    """Per pile: (the reference model's path, the pairs it was fitted on)."""
    fits = {}
    for name, (kind, n, seed, folder, *rest) in reference_collections(cfg, work).items():
        data = collect_pairs(kind, n, seed, folder, executor, progress, *rest)
        fits[name] = (fitted_model(data, workers, progress, executor), data["pairs"])
    return fits


def plan(ctx: Context, costs) -> list:
    """Each pile's reference collection and fit (what the work folder holds is kept),
    then one map of closed loops."""
    cfg, out, references = ctx.cfg, [], {}
    for name, (kind, n, seed, folder, *rest) in reference_collections(cfg, ctx.work).items():
        config, store = pairs_store(kind, n, seed, folder, *rest)
        fit = fitted_path(store)
        out.append(costs.collection(f"collect {name}", config, store))
        out += costs.fit(f"fit on {name}", n, path=fit)
        references[name] = (str(fit) if fit.is_file() else "", n)  # not fitted yet: its loops cost the same, none kept
    loops = costs.cached_loops("adaptation loops", jobs(cfg, references), Path(ctx.work) / "adaptation" / "runs")
    return [*out, loops]


def jobs(cfg, references: dict) -> list[tuple]:
    """``((pile, adapting?), run name, scenario)`` of every closed loop, seed by seed."""
    jobs = []
    for seed in range(cfg.adaptation_seeds):
        for name, (pile, plant, fill) in PILES.items():
            if plant == "multibody" and seed >= cfg.adaptation_multibody_seeds:
                continue
            for adapt in (False, True):
                jobs.append(
                    (
                        (name, adapt),
                        f"{name}_{'adapted' if adapt else 'fixed'}_{seed}",
                        scenario(
                            pile=pile,
                            seed=seed,
                            pushes=cfg.adaptation_pushes,
                            plant=plant,
                            target_fill=fill,
                            adapt=adapt,
                            adapt_reference=references[name][0] if adapt else "",
                        ),
                    )
                )
    return jobs


def run(ctx: Context) -> dict:
    """The reference fits, the fixed and adapting loops, their table and the error curves."""
    cfg, work, executor, progress, workers = ctx.cfg, ctx.work, ctx.executor, ctx.progress, ctx.workers
    references = reference_fits(cfg, work, workers, executor, progress)
    todo = jobs(cfg, references)
    runs = run_cached_loops(todo, Path(work) / "adaptation" / "runs", executor, "adaptation loops", progress)
    table = {}
    n = cfg.adaptation_pushes
    early, late = (1, min(10, n)), (max(n - 9, 1), n)
    for name in PILES:
        adapted, fixed = runs.get((name, True), []), runs.get((name, False), [])
        if not adapted:
            continue
        errors = {
            f"{which}_{a}_{b}": window(adapted, key, a, b)
            for which, key in (("adapted", "errors"), ("fixed", "fixed_errors"), ("reference", "reference_errors"))
            for a, b in (early, late)
        }
        table[name] = {
            **errors,
            "early": list(early),
            "late": list(late),
            "reference_pairs": references[name][1],
            "closed_loop": {"fixed": summary_row(fixed), "adapted": summary_row(adapted)},
        }
    figures.adaptation_curves({name: runs[(name, True)] for name in table}, ctx.fig_dir / "adaptation.png")
    return {
        "seeds": cfg.adaptation_seeds,
        "multibody_seeds": cfg.adaptation_multibody_seeds,
        "pushes": n,
        "forgetting": RlsAdaptation().forgetting,
        "prior": RlsAdaptation().prior,
        "table": table,
        "loop_seconds": loop_seconds(runs),
    }


def _change(value, base) -> str:
    """``value`` against ``base`` as a signed percentage."""
    return f"{100 * (value / base - 1):+.0f}%" if base else "n/a"


def render(t: dict | None, cfg) -> str:
    """The study's section (none in runs older than the study)."""
    if t is None:
        return ""
    referenced = any(c.get(f"reference_{c['late'][0]}_{c['late'][1]}") is not None for c in t["table"].values())
    L = [
        "## Online adaptation",
        "",
        "Every executed push is one more push-frame pair: with `--adapt`, the rows of the push's bin that the push "
        "touched are updated by recursive least squares from the fitted row (prior covariance "
        f"{t['prior']:g} I, forgetting factor {t['forgetting']:g}), projected onto non-negative weights, and the "
        "compiled scorer follows without a recompile. On piles outside the training range (30-200 pieces of radius "
        "10 mm, friction 0.6, pymunk): the next push's prediction error `||f(I, u) - I'||_F`, before the model "
        "learns from that push, of the adapted and the fixed model on the same pushes of the adapting loops; and the "
        f"closed loops with and without adaptation. {t['pushes']} pushes, seeds 0-{t['seeds'] - 1} "
        f"(the multibody pile: 0-{t['multibody_seeds'] - 1}). "
        + STUCK_METHOD
        + (
            " *Reference*: the same fit made on the pile's own push-frame pairs (how many: in brackets; the multibody "
            "pile's is the transfer study's fit), scored on the same pushes and learning nothing: what a "
            "switched-linear model can reach on that pile, and so a bound on what adaptation can gain."
            if referenced
            else ""
        ),
        "",
        "| pile | error, pushes 1-10: fixed / adapted | error, last 10 pushes: fixed / adapted (change) | "
        + ("reference, last 10 pushes (change) | " if referenced else "")
        + "fixed loop: final / initial V_true, converged | adapted loop | stuck: fixed / adapted loop |",
        "|---|---|---|---|---|---|" + ("---|" if referenced else ""),
    ]
    for name, c in t["table"].items():
        a, b = c["early"]
        x, y = c["late"]
        fe, ae, fl, al = (c[f"fixed_{a}_{b}"], c[f"adapted_{a}_{b}"], c[f"fixed_{x}_{y}"], c[f"adapted_{x}_{y}"])
        rl = c.get(f"reference_{x}_{y}")
        f, d = c["closed_loop"]["fixed"], c["closed_loop"]["adapted"]
        reference = f"{fmt(rl)} ({_change(rl, fl)}; {c.get('reference_pairs', '?')} pairs)" if rl is not None else "n/a"
        L.append(
            f"| {name} | {fmt(fe)} / {fmt(ae)} | {fmt(fl)} / {fmt(al)} ({_change(al, fl)}) | "
            + (f"{reference} | " if referenced else "")
            + f"{fmt(f['mean'])}, {f['converged']}/{f['runs']} | {fmt(d['mean'])}, {d['converged']}/{d['runs']} | "
            f"{stuck_cell(f)} / {stuck_cell(d)} |"
        )
    L += ["", *_adaptation_reading(t["table"]), "![adaptation](results/adaptation.png)", ""]
    return "\n".join(L)


def _adaptation_reading(table: dict) -> list[str]:
    """What the adaptation table says, read from it: the range of the last-10-push error
    change of the adapted model and of the reference, and the piles whose adapted loop
    ended worse than the fixed one (above ``FLOOR``, where a difference means something;
    or with fewer runs converged)."""
    change, ref, worse, as_good = [], [], [], 0
    for name, c in table.items():
        a, b = c["late"]
        fixed, adapted, reference = c[f"fixed_{a}_{b}"], c[f"adapted_{a}_{b}"], c.get(f"reference_{a}_{b}")
        if fixed and adapted is not None:
            change.append(adapted / fixed - 1)
        if fixed and reference is not None:
            ref.append(reference / fixed - 1)
            as_good += adapted is not None and adapted <= reference
        f, d = c["closed_loop"]["fixed"], c["closed_loop"]["adapted"]
        if max(d["mean"], FLOOR) > max(f["mean"], FLOOR) or d["converged"] < f["converged"]:
            worse.append(name)
    if not change:
        return []

    def span(xs):
        return f"{100 * min(xs):+.0f}% to {100 * max(xs):+.0f}%"

    out = f"Over the last 10 pushes, adapting changes the next push's prediction error by {span(change)}"
    if ref:
        out += (
            f"; the fit made on the pile's own pairs changes it by {span(ref)}, and the adapted model predicts "
            f"as well as or better than that fit on {as_good} of {len(ref)} piles: the rest of the error is out of "
            "reach of a switched-linear model of the pile (it is where each piece lands)"
        )
    out += (
        ". The adapted loop ends worse than the fixed one on "
        + (", ".join(worse) if worse else "no pile")
        + f" (final / initial `V_true` below {FLOOR} counts as in the target, or fewer runs converged)."
    )
    return [out, ""]


def stuck(t: dict | None) -> list[tuple[str, str, dict]]:
    """The linear model's stuck streaks, fixed and adapting, on each pile's engine (the
    raster camera)."""
    out = []
    for name, c in (t or {}).get("table", {}).items():
        if name not in PILES:  # a pile of an older study: its engine is not known
            continue
        engine = PILES[name][1]
        out += [
            (engine, "linear", c["closed_loop"]["fixed"]),
            (engine, "linear (adapted)", c["closed_loop"]["adapted"]),
        ]
    return out


STUDY = Study("adaptation", "adaptation", run, render, stuck=stuck, optional=True, alone=True, plan=plan)

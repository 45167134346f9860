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

from ..pile.params import PileParams
from ..scenario import ClosedLoopScenario
from . import figures
from .cached_runs import loop_seconds, run_cached_loops, slug
from .transfer import engine_pairs, fitted_model, summary_row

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


def _scenario(pile: PileParams, plant: str, fill: float, seed: int, adapt: bool, cfg, reference: str = "") -> dict:
    sc = ClosedLoopScenario(seed=seed, pushes=cfg.adaptation_pushes, plant=plant, target_fill=fill, adapt=adapt,
                            adapt_reference=reference if adapt else "")
    sc.pile = pile
    sc.validate()
    return sc.to_dict()


def window(runs: list[dict], key: str, first: int, last: int) -> float | None:
    """Mean of ``key`` (``errors`` or ``fixed_errors``) over observed pushes ``first`` to
    ``last`` (1-based, inclusive) of the adapting runs (None if no run got that far)."""
    values = [e for r in runs for e in r["adaptation"].get(key, [])[first - 1:last]]
    return float(np.mean(values)) if values else None


def reference_fits(cfg, work, workers: int, executor, progress: bool) -> dict:
    """Per pile: (the reference model's path, the pairs it was fitted on)."""
    from .sections import collect_pairs

    folder = Path(work) / "adaptation"
    fits = {}
    for i, (name, (pile, plant, _)) in enumerate(PILES.items()):
        if plant == "multibody":
            data = engine_pairs("multibody", "push-frame", cfg, work, executor, progress)
        else:
            count = (pile.count, pile.count) if pile.count > 200 else None  # the collection's own range holds the rest
            data = collect_pairs("push-frame", cfg.adaptation_reference_pairs, REFERENCE_SEED + i, folder, executor,
                                 progress, carrots=count, pile=pile, pile_name=slug(name))
        fits[name] = (fitted_model(data, workers, progress, executor), data["pairs"])
    return fits


def adaptation_section(cfg, work, fig_dir: Path, executor, progress: bool, workers: int = 1) -> dict:
    references = reference_fits(cfg, work, workers, executor, progress)
    jobs = []
    for seed in range(cfg.adaptation_seeds):
        for name, (pile, plant, fill) in PILES.items():
            if plant == "multibody" and seed >= cfg.adaptation_multibody_seeds:
                continue
            for adapt in (False, True):
                jobs.append(((name, adapt), f"{name}_{'adapted' if adapt else 'fixed'}_{seed}",
                             _scenario(pile, plant, fill, seed, adapt, cfg, references[name][0])))
    runs = run_cached_loops(jobs, Path(work) / "adaptation" / "runs", executor, "adaptation loops", progress)
    table = {}
    n = cfg.adaptation_pushes
    early, late = (1, min(10, n)), (max(n - 9, 1), n)
    for name in PILES:
        adapted, fixed = runs.get((name, True), []), runs.get((name, False), [])
        if not adapted:
            continue
        errors = {f"{which}_{a}_{b}": window(adapted, key, a, b)
                  for which, key in (("adapted", "errors"), ("fixed", "fixed_errors"), ("reference", "reference_errors"))
                  for a, b in (early, late)}
        table[name] = {**errors, "early": list(early), "late": list(late), "reference_pairs": references[name][1],
                       "closed_loop": {"fixed": summary_row(fixed), "adapted": summary_row(adapted)}}
    figures.adaptation_curves({name: runs[(name, True)] for name in table}, fig_dir / "adaptation.png")
    return {"seeds": cfg.adaptation_seeds, "multibody_seeds": cfg.adaptation_multibody_seeds, "pushes": n,
            "forgetting": ClosedLoopScenario().adapt_forgetting, "prior": ClosedLoopScenario().adapt_prior,
            "table": table, "loop_seconds": loop_seconds(runs)}

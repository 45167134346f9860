"""The report's adaptation study: the shipped switched-linear model learning online from
the pushes it executes (:mod:`pile_drake.foresight.adaptation`), on piles outside its
training range, against the same model fixed. Per pile kind: the next push's prediction
error of the adapted and the fixed model over the same pushes of the adapting loops (pushes
1-10 and 21-30), and both loops' final / initial ``V_true``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.pile import PileParams
from ..scenario import ClosedLoopScenario
from . import figures
from .cached_runs import loop_seconds, run_cached_loops
from .transfer import summary_row

#: the piles, by name: (pile parameters, plant, target fill)
PILES = {
    "radius 14 mm": (PileParams(carrot_radius=0.014), "pymunk", 0.0),
    "friction 0.2": (PileParams(friction=0.2), "pymunk", 0.0),
    "friction 1.2": (PileParams(friction=1.2), "pymunk", 0.0),
    "300 carrots, sized square": (PileParams(count=300), "pymunk", 0.6),
    "multibody pile": (PileParams(), "multibody", 0.0),
}


def _scenario(pile: PileParams, plant: str, fill: float, seed: int, adapt: bool, cfg) -> dict:
    sc = ClosedLoopScenario(seed=seed, pushes=cfg.adaptation_pushes, plant=plant, target_fill=fill, adapt=adapt)
    sc.pile = pile
    sc.validate()
    return sc.to_dict()


def window(runs: list[dict], key: str, first: int, last: int) -> float | None:
    """Mean of ``key`` (``errors`` or ``fixed_errors``) over observed pushes ``first`` to
    ``last`` (1-based, inclusive) of the adapting runs (None if no run got that far)."""
    values = [e for r in runs for e in r["adaptation"][key][first - 1:last]]
    return float(np.mean(values)) if values else None


def adaptation_section(cfg, work, fig_dir: Path, executor, progress: bool) -> dict:
    jobs = []
    for seed in range(cfg.adaptation_seeds):
        for name, (pile, plant, fill) in PILES.items():
            if plant == "multibody" and seed >= cfg.adaptation_multibody_seeds:
                continue
            for adapt in (False, True):
                jobs.append(((name, adapt), f"{name}_{'adapted' if adapt else 'fixed'}_{seed}",
                             _scenario(pile, plant, fill, seed, adapt, cfg)))
    runs = run_cached_loops(jobs, Path(work) / "adaptation" / "runs", executor, "adaptation loops", progress)
    table = {}
    n = cfg.adaptation_pushes
    early, late = (1, min(10, n)), (max(n - 9, 1), n)
    for name in PILES:
        adapted, fixed = runs.get((name, True), []), runs.get((name, False), [])
        if not adapted:
            continue
        errors = {f"{which}_{a}_{b}": window(adapted, key, a, b)
                  for which, key in (("adapted", "errors"), ("fixed", "fixed_errors")) for a, b in (early, late)}
        table[name] = {**errors, "early": list(early), "late": list(late),
                       "closed_loop": {"fixed": summary_row(fixed), "adapted": summary_row(adapted)}}
    figures.adaptation_curves({name: runs[(name, True)] for name in table}, fig_dir / "adaptation.png")
    return {"seeds": cfg.adaptation_seeds, "multibody_seeds": cfg.adaptation_multibody_seeds, "pushes": n,
            "forgetting": ClosedLoopScenario().adapt_forgetting, "prior": ClosedLoopScenario().adapt_prior,
            "table": table, "loop_seconds": loop_seconds(runs)}

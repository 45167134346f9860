"""The report's transfer study across physics engines: the paper's sim-to-real test with
Drake's multibody pile standing in for the real one.

Models trained on pymunk data run unchanged in closed loop on both piles, seen by the
rendered camera; then the linear model is fitted again on push-frame pairs collected on
each engine, and every fit is tested on every engine's random-action pairs (trained on A,
tested on B). Every closed-loop run is kept in the work folder as soon as it finishes, so
an interrupted report resumes where it stopped.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..loops.results import summarize_runs
from ..scenario import ClosedLoopScenario
from . import figures
from .cached_runs import loop_seconds, run_cached_loops

ENGINES = ("pymunk", "multibody")
CONVERGED_AT = 0.2  # "pushes to 20%": the first push after which V_true <= 20% of the initial one
#: collection seeds per engine: (push-frame, random)
SEEDS = {"pymunk": (200, 201), "multibody": (300, 301)}


def pushes_to(run: dict, fraction: float = CONVERGED_AT) -> int | None:
    """The number of pushes after which ``V_true`` first fell to ``fraction`` of its
    initial value (None if it never did)."""
    v0 = run["initial"]["V_true"]
    for s in run["steps"]:
        if s["V_true"] <= fraction * v0:
            return s["k"] + 1
    return None


def summary_row(runs: list[dict]) -> dict:
    """A table row: final / initial ``V_true`` (mean, spread), converged count, median
    pushes to 20% (over the runs that got there) and the median decision time."""
    s = summarize_runs(runs, converge_at=CONVERGED_AT)
    reached = [p for p in (pushes_to(r) for r in runs) if p is not None]
    return {"runs": s["runs"], "mean": s["mean"], "std": s["std"], "converged": s["converged"], "ratios": s["ratios"],
            "pushes_to_20": float(np.median(reached)) if reached else None, "reached": len(reached),
            "ms_per_step": 1e3 * s["median_control_seconds"]}


def fitted_model(data: dict, workers: int, progress: bool, executor) -> str:
    """The path of the linear model fitted on the push-frame pairs ``data`` (a
    :func:`~pile_drake.report.sections.collect_pairs` result), kept beside them: fitted
    once, and named after its data (other data, another fit)."""
    from .sections import refit_models

    store = Path(data["path"])
    name = f"linear_{store.stem}"
    path = store.parent / f"{name}.npz"
    if path.is_file():
        return str(path)
    return refit_models(data, store.parent, workers, progress, executor, name=name)["linear_refit"]


def engine_pairs(engine: str, kind: str, cfg, work, executor, progress: bool) -> dict:
    """The study's pairs of ``kind`` (push-frame or random) on ``engine``'s pile, in the
    transfer study's folder of ``work`` (collected once, resumed if interrupted)."""
    from .sections import collect_pairs

    n, seed = {"push-frame": (cfg.transfer_pairs, SEEDS[engine][0]), "random": (cfg.transfer_test_pairs, SEEDS[engine][1])}[kind]
    return collect_pairs(kind, n, seed, Path(work) / "transfer", executor, progress, engine, cfg.transfer_collect_carrots)


def _scenario(engine: str, model: str, seed: int, cfg, model_path: str = "") -> dict:
    sc = ClosedLoopScenario(model=model, seed=seed, pushes=cfg.transfer_pushes, plant=engine, camera="rendered",
                            model_path=model_path)
    sc.pile.count = cfg.transfer_carrots
    sc.validate()
    return sc.to_dict()


def transfer_section(cfg, work, fig_dir: Path, workers: int, executor, progress: bool) -> dict:
    """The study: datasets and linear fits per engine, the cross-engine prediction table,
    and the closed loops (models x engines x seeds) with their descent curves."""
    from ..foresight import make_model
    from ..foresight.evaluation import prediction_errors, summarize
    from .sections import BOARD

    root, work = Path(work), Path(work) / "transfer"

    def loops(labels: dict) -> dict:
        jobs = []
        seeds = {label: cfg.transfer_dvf_seeds if model.startswith("dvf") else
                 cfg.transfer_refit_seeds if path else cfg.transfer_seeds
                 for label, (model, path) in labels.items()}
        # seed by seed: a study stopped part way has whole seeds of every model and engine
        for seed in range(max(seeds.values(), default=0)):
            for label, (model, path) in labels.items():
                for engine in ENGINES:
                    if seed < seeds[label]:
                        jobs.append(((engine, label), f"{engine}_{label}_{seed}",
                                     _scenario(engine, model, seed, cfg, path)))
        return run_cached_loops(jobs, work / "runs", executor, "transfer loops", progress)

    # Cheapest first, the DVF models (a decision costs seconds) after the datasets, and
    # the multibody fit's loops, which the issue does not ask for, last: an interrupted
    # study keeps the most. The shipped models were trained on pymunk data only.
    labels = {m: (m, "") for m in cfg.transfer_models}
    runs = loops({k: v for k, v in labels.items() if not v[0].startswith("dvf")})
    data = {engine: {kind: engine_pairs(engine, kind, cfg, root, executor, progress) for kind in ("push-frame", "random")}
            for engine in ENGINES}
    fits = {engine: fitted_model(data[engine]["push-frame"], workers, progress, executor) for engine in ENGINES}
    runs.update(loops({k: v for k, v in labels.items() if v[0].startswith("dvf")}))
    refit = {"linear (fit on multibody)": ("linear", fits["multibody"])} if cfg.transfer_refit_seeds else {}
    runs.update(loops(refit))
    labels.update(refit)

    predictors = {"identity": make_model("identity", board=BOARD), "linear (shipped)": make_model("linear", board=BOARD)}
    predictors.update({f"linear (fit on {e})": make_model("linear", board=BOARD, model_path=fits[e]) for e in ENGINES})
    prediction = {name: {e: summarize(prediction_errors(model, data[e]["random"]["data"].arrays()))["mean_frobenius"]
                         for e in ENGINES} for name, model in predictors.items()}

    table = {}
    for engine in ENGINES:
        by_label = {label: sorted(runs[(engine, label)], key=lambda r: r["seed"]) for label in labels}
        figures.descent_curves(by_label, fig_dir / f"transfer_descent_{engine}.png",
                               f"{engine} pile, rendered camera, {cfg.transfer_carrots} carrots, "
                               f"{cfg.transfer_seeds} initial conditions ({cfg.transfer_dvf_seeds} for DVF"
                               + (f", {cfg.transfer_refit_seeds} for the multibody fit)" if refit else ")"))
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
        "carrots": cfg.transfer_carrots, "seeds": cfg.transfer_seeds, "dvf_seeds": cfg.transfer_dvf_seeds,
        "refit_seeds": cfg.transfer_refit_seeds,
        "pushes": cfg.transfer_pushes,
        "datasets": {e: {k: {kk: vv for kk, vv in v.items() if kk != "data"} for k, v in d.items()}
                     for e, d in data.items()},
        "fits": fits, "prediction": prediction, "loops": table, "loop_seconds": loop_seconds(runs),
    }

"""The report's experiments, one function each: they compute, write their figures and
return the measured numbers (JSON-ready). Markdown is written by :mod:`.build`."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from ..pile.actions import ActionGridSpec
from ..task.lyapunov import LyapunovFunction
from ..pile.params import PileParams
from ..pile.pymunk_engine import PilePhysics
from ..pile.push_cycle import PushCycle, simulate_cycle
from ..vision.raster import PileRasterizer
from ..task.targets import make_target
from ..loops.results import summarize_runs
from ..scenario import ClosedLoopScenario
from . import figures

BOARD = PileParams().board
PAPER_SECONDS = {"linear": "1.00 s (CPU)", "object-centric": "27.00 s (CPU)", "dvf-affine": "4.00 s (CPU)",
                 "dvf-original": "0.17 s (GPU)"}
PAPER_TABLE1 = {"identity": None, "linear": 1.858, "dvf-original": 2.062, "dvf-affine": 2.537}


def collect_data(cfg, work: Path, executor, progress: bool) -> dict:
    """Push-frame pairs (seed 100) and random-action test pairs (seed 101), at 32 x 32."""
    return {kind: collect_pairs(kind, n, seed, work, executor, progress)
            for kind, n, seed in (("push-frame", cfg.push_pairs, 100), ("random", cfg.test_pairs, 101))}


def collect_pairs(kind: str, n: int, seed: int, work: Path, executor, progress: bool, plant: str = "pymunk",
                  carrots: tuple | None = None, pile=None, pile_name: str = "") -> dict:
    """``n`` pairs of ``kind`` with ``seed`` in ``work`` (resumed if there), on ``plant``'s
    pile, of ``carrots`` (min, max) pieces (default the collection's own range), of
    ``pile`` (:class:`~pile_drake.pile.params.PileParams`, default the default pile; then
    ``pile_name`` names it in the store's name): the dataset (``data``), its path, size,
    seed and the seconds the collection took."""
    from ..data.collect import CollectConfig
    from ..data.dataset import PushDataset, collect
    from ..scenario import collection_engine

    config = CollectConfig(kind=kind, samples=n, seed=seed, plant=plant)
    if pile is not None:
        if not pile_name:
            raise ValueError("a collection of another pile needs its name")
        config.pile = pile
    physics_class = collection_engine(config)
    name = f"{pile_name}_{kind}_{n}_s{seed}" if pile_name else f"{kind}_{n}_s{seed}"
    if carrots is not None:
        config.carrots_min, config.carrots_max = (int(c) for c in carrots)
        config.validate()
        name = f"{plant}_{name}_c{config.carrots_min}-{config.carrots_max}"
    t = time.perf_counter()
    path = collect(config, Path(work) / f"{name}.zarr", executor=executor, progress=progress,
                   physics_class=physics_class)
    return {"path": str(path), "pairs": n, "seed": seed, "seconds": time.perf_counter() - t, "data": PushDataset(path)}


def lstsq_section(cfg, push_data, fig_dir: Path, workers: int, progress: bool) -> dict:
    from ..foresight.evaluation import lstsq_comparison
    from ..visualization.figures import save_lstsq_chart

    data = push_data["data"]
    lengths = data.config.action_grid.lengths
    length = lengths[len(lengths) // 2]
    arrays = data.arrays()
    n = arrays["before"].shape[-1]
    if cfg.lstsq_resolution != n:
        k = n // cfg.lstsq_resolution
        if k * cfg.lstsq_resolution != n:
            raise ValueError(f"lstsq_resolution {cfg.lstsq_resolution} must divide the data's {n}")
        m = cfg.lstsq_resolution
        arrays = {**arrays, **{key: arrays[key].reshape(-1, m, k, m, k).mean(axis=(2, 4)) for key in ("before", "after")}}
    result = lstsq_comparison(arrays, length, BOARD, cfg.lstsq_train, cfg.lstsq_test, seed=0, workers=workers,
                              progress=progress)
    save_lstsq_chart(result, fig_dir / "lstsq.png")
    return {"length": length, "resolution": cfg.lstsq_resolution, **{k: v for k, v in result.items() if k != "matrices"}}


def refit_models(push_data, work: Path, workers: int, progress: bool, executor, name: str = "linear_refit") -> dict:
    """The linear model refitted on this run's pairs (local-support NNLS, the shipped
    recipe), saved as ``work/<name>``."""
    from ..foresight.switched_linear.fit import fit_switched_linear

    data = push_data["data"]
    t = time.perf_counter()
    model = fit_switched_linear(data.arrays(), data.config.action_grid.lengths, "nnls", BOARD, workers=workers,
                                progress=progress, training_set=Path(push_data["path"]).name, support="local",
                                executor=executor)
    path, _ = model.save(Path(work) / name)
    return {"linear_refit": str(path), "seconds": time.perf_counter() - t}


def _parameters(name: str, model) -> tuple[str, str]:
    """(parameter count, training samples) as the table shows them."""
    meta = getattr(model, "metadata", {}) or {}
    if name.startswith("linear"):
        nnz = sum(int(m.nnz) for m in model.matrices)
        n = model.resolution ** 2
        return f"{len(model.matrices) * n * n:,} ({nnz:,} non-zero)", str(meta.get("training_pairs", meta.get("pairs", "")))
    if name == "object-centric":
        return f"{len(model.lengths)} front depths", str(meta.get("fitted_from", meta.get("training_pairs", "")))
    if name.startswith("dvf"):
        from ..foresight.dvf_nets import parameter_count

        nets = getattr(model, "nets", None) or [model.net]
        return f"{sum(parameter_count(n) for n in nets):,}", str(meta.get("training_pairs", ""))
    return "0", "-"


def prediction_section(test_data, refit: dict, fig_dir: Path, refit_row: bool = True) -> dict:
    """Table 1 on the random-action test pairs; ``refit_row`` adds the linear model refitted
    on this run's pairs beside the shipped one (not when the run trained it: then the
    ``linear`` row is the refit)."""
    from ..foresight import make_model
    from ..foresight.evaluation import prediction_errors, summarize

    arrays = test_data["data"].arrays()
    models = {name: make_model(name, board=BOARD) for name in ("identity", "linear", "object-centric", "dvf-original",
                                                                 "dvf-affine")}
    if refit_row:
        models["linear (refit)"] = make_model("linear", board=BOARD, model_path=refit["linear_refit"])
    table = {}
    for name, model in models.items():
        t = time.perf_counter()
        s = summarize(prediction_errors(model, arrays))
        params, samples = _parameters(name, model)
        table[name] = {"mean_frobenius": s["mean_frobenius"], "std_frobenius": s["std_frobenius"],
                       "parameters": params, "training_pairs": samples, "paper": PAPER_TABLE1.get(name),
                       "seconds": time.perf_counter() - t}
    figures.prediction_bars(table, fig_dir / "prediction_error.png")
    return {"pairs": int(len(arrays["action"])), "table": table}


def kernel_section(fig_dir: Path) -> dict:
    from ..foresight import make_model
    from ..visualization.figures import save_kernel_figure

    linear = make_model("linear", board=BOARD)
    save_kernel_figure(linear, fig_dir / "kernels.png", PileParams().bar_width, 2)
    image = np.full((32, 32), 0.3, np.float32)
    action = np.array([0.0, -0.1, np.pi / 2, 0.12])
    preds = {name: make_model(name, board=BOARD).predict(image[None], action[None])[0]
             for name in ("linear", "object-centric", "dvf-affine", "dvf-original")}
    figures.step_response(preds, image, action, fig_dir / "step_response.png")
    return {"mass_after": {k: float(v.sum()) for k, v in preds.items()}, "mass_before": float(image.sum())}


def _scenario_job(model, seed, pushes, count=100, target="square", pile=None, oracle_max=48, oracle_proposal="auto"):
    sc = ClosedLoopScenario(model=model, seed=seed, pushes=pushes, target=target, oracle_max_simulated=oracle_max,
                            oracle_proposal=oracle_proposal,
                            pile=pile or PileParams())
    sc.pile.count = count
    sc.validate()
    return sc.to_dict()


def run_loops(jobs, executor, progress: bool, desc: str) -> list[dict]:
    from ..util.executor import map_with_progress
    from ..loops.core_loop import run_scenario_job

    results = [r for _, r in map_with_progress(run_scenario_job, jobs, executor, desc, progress)]
    return sorted(results, key=lambda r: (r["model"], r["target"], r["carrots"], r["seed"]))


def loop_section(cfg, fig_dir: Path, executor, progress: bool) -> dict:
    out = {}
    for count in cfg.pile_sizes:
        jobs = [_scenario_job(m, s, cfg.pushes, count, oracle_max=cfg.oracle_max_simulated,
                              oracle_proposal=cfg.oracle_proposal)
                for m in cfg.loop_models for s in range(cfg.seeds)]
        runs = run_loops(jobs, executor, progress, f"closed loops, {count} carrots")
        by_model = {m: [r for r in runs if r["model"] == m] for m in cfg.loop_models}
        figures.descent_curves(by_model, fig_dir / f"descent_{count}.png",
                               f"{count} carrots, square target, {cfg.seeds} initial conditions")
        out[count] = {"summary": {m: summarize_runs(rs) for m, rs in by_model.items()}, "runs": by_model}
    largest = out[max(cfg.pile_sizes)]["runs"]
    figures.delta_v_scatter(largest, fig_dir / "delta_v.png")
    return out


def letter_mask(path: Path, letter: str = "S", size: int = 256) -> Path:
    import cv2

    img = np.zeros((size, size), np.uint8)
    (w, h), _ = cv2.getTextSize(letter, cv2.FONT_HERSHEY_SIMPLEX, 6.0, 40)
    cv2.putText(img, letter, ((size - w) // 2, (size + h) // 2), cv2.FONT_HERSHEY_SIMPLEX, 6.0, 255, 40)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), img)
    return path


def target_section(cfg, work: Path, fig_dir: Path, executor, progress: bool) -> dict:
    specs = {t: (str(letter_mask(work / "letter_S.png")) if t == "letter" else t) for t in cfg.targets}
    jobs = [_scenario_job(m, s, cfg.target_pushes, target=spec) for spec in specs.values()
            for m in cfg.target_models for s in range(cfg.target_seeds)]
    runs = run_loops(jobs, executor, progress, "non-convex targets")
    out = {}
    for name, spec in specs.items():
        by_model = {m: [r for r in runs if r["model"] == m and r["target"] == spec] for m in cfg.target_models}
        figures.descent_curves(by_model, fig_dir / f"target_{name}.png", f"target {name}, 100 carrots")
        out[name] = {m: summarize_runs(rs) for m, rs in by_model.items()}
    return out


def generalisation_section(cfg, executor, progress: bool) -> dict:
    """The shipped linear model (trained on 30-200 pieces of radius 10 mm, friction 0.6)
    on piles outside that range."""
    conditions = {
        "training range (100 pieces)": PileParams(),
        "300 pieces": PileParams(count=300),
        "15 pieces": PileParams(count=15),
        "radius 14 mm": PileParams(carrot_radius=0.014),
        "radius 7 mm": PileParams(carrot_radius=0.007),
        "friction 0.2": PileParams(friction=0.2),
        "friction 1.2": PileParams(friction=1.2),
    }
    items = [(name, _scenario_job("linear", s, cfg.pushes, pile.count, pile=pile))
             for name, pile in conditions.items() for s in range(cfg.generalisation_seeds)]
    from ..util.executor import map_with_progress

    by_name = {name: [] for name in conditions}
    for (name, _), r in map_with_progress(_named_job, items, executor, "generalisation", progress):
        by_name[name].append(r)
    return {name: summarize_runs(runs) for name, runs in by_name.items()}


def _named_job(item):
    from ..loops.core_loop import run_scenario_job

    return run_scenario_job(item[1])


def ranking_section(cfg, fig_dir: Path) -> dict:
    """Per model: Spearman correlation between predicted and true V over a random subset
    of the grid at several states, and the true-V regret of the model's choice."""
    from scipy.stats import spearmanr

    from ..foresight import make_model

    cycle = PushCycle()
    lyap = LyapunovFunction(make_target("square", BOARD), 32)
    grid = ActionGridSpec().build(BOARD)
    names = ("linear", "object-centric", "dvf-original", "dvf-affine", "identity")
    models = {n: make_model(n, board=BOARD) for n in names}
    per_model = {n: {"spearman": [], "regret": []} for n in names}
    rng = np.random.default_rng(0)
    for s in range(cfg.ranking_states):
        physics, state = PilePhysics.random(PileParams(), 1000 + s)
        raster = PileRasterizer(physics.shapes, BOARD, 32)
        image = raster.render(physics.layout.carrot_poses(state))
        actions = grid[rng.choice(len(grid), cfg.ranking_actions, replace=False)]
        true_v = np.array([lyap.value(raster.render(physics.layout.carrot_poses(simulate_cycle(physics, state, a, cycle))))
                           for a in actions])
        for n, m in models.items():
            if hasattr(m, "prepare"):
                m.prepare(actions, lyap)
            pred = np.asarray(m.lyapunov_values(image, actions, lyap), dtype=float)
            rho = spearmanr(pred, true_v).correlation if np.ptp(pred) > 0 else float("nan")
            per_model[n]["spearman"].append(float(rho))
            per_model[n]["regret"].append(float(true_v[int(np.argmin(pred))] - true_v.min()))
    out = {n: {"spearman": v["spearman"], "regret": v["regret"],
               "spearman_mean": float(np.nanmean(v["spearman"])) if np.any(np.isfinite(v["spearman"])) else float("nan"),
               "regret_mean": float(np.mean(v["regret"]))} for n, v in per_model.items()}
    figures.ranking_bars(out, fig_dir / "ranking.png")
    return out


def compute_section(cfg) -> dict:
    """Wall time of one control step (the whole 3,240-action grid) per model, one state."""
    from ..control.greedy import greedy_action
    from ..foresight import make_model

    physics, state = PilePhysics.random(PileParams(), 0)
    raster = PileRasterizer(physics.shapes, BOARD, 32)
    image = raster.render(physics.layout.carrot_poses(state))
    lyap = LyapunovFunction(make_target("square", BOARD), 32)
    grid = ActionGridSpec().build(BOARD)
    out = {}
    for name in ("linear", "object-centric", "dvf-affine", "dvf-original", "oracle"):
        model = make_model(name, physics=physics, cycle=PushCycle(), board=BOARD,
                           oracle_max_simulated=cfg.oracle_max_simulated, oracle_proposal=cfg.oracle_proposal)
        if hasattr(model, "prepare"):
            model.prepare(grid, lyap)
        greedy_action(model, image, grid, lyap, state)  # warm-up (caches, first-call costs)
        times = []
        for _ in range(cfg.timing_repeats):
            t = time.perf_counter()
            greedy_action(model, image, grid, lyap, state)
            times.append(time.perf_counter() - t)
        out[name] = {"seconds": statistics.median(times), "paper": PAPER_SECONDS.get(name, "-")}
    return out


def arm_section(cfg, progress: bool) -> dict:
    from ..loops.diagram_loop import run_closed_loop
    from ..scenario import arm_scenario

    out = {}
    for model in cfg.arm_models:
        runs = [run_closed_loop(arm_scenario(ClosedLoopScenario(model=model, seed=s, pushes=cfg.arm_pushes)),
                                progress=progress).result for s in range(cfg.arm_seeds)]
        out[model] = {
            **summarize_runs(runs, converge_at=0.3),
            "max_tracking_mm": max(1000 * r["arm_tracking"]["max_contact_tracking_error_m"] for r in runs),
            "max_speed_ratio": max(r["arm_tracking"]["max_joint_speed_over_limit"] for r in runs),
            "unreachable": sum(r["arm_tracking"]["unreachable_pushes"] for r in runs),
            "camera_diff": statistics.mean(r["camera_vs_raster_mean_abs"] for r in runs),
            "seconds_per_push": statistics.mean(r["wall_seconds_per_push"] for r in runs),
        }
    return out

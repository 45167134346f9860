"""What the report's studies share: the board, the scenario builder, the datasets and
linear fits (each kept in the work folder), the closed-loop runner and table row, the
target mask image, and the number formatter and notes of the page."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from ..loops.results import STUCK_END, STUCK_MOVE, summarize_runs
from ..pile.params import PileParams
from ..scenario import scenario_from_flat_dict

BOARD = PileParams().board

# a piece of the default pile covers about this much board (m^2: 0.043 for 200 pieces by
# their own areas); the default square target is 0.2 m x 0.2 m
CARROT_AREA = 0.043 / 200
SQUARE_AREA = 0.04

FLOOR = 0.01  # final / initial V_true below which a pile is in the target: ratios of such values mean nothing
CONVERGED_AT = 0.2  # "pushes to 20%": the first push after which V_true <= 20% of the initial one


def fmt(x, digits=3):
    """A number of the page: ``digits`` decimals, ``n/a`` for none or a non-finite one."""
    return "n/a" if x is None or (isinstance(x, float) and not np.isfinite(x)) else f"{x:.{digits}f}"


def yes(flag) -> str:
    """A claim's verdict: ``yes``, ``no``, or ``n/a`` when this run could not tell."""
    return "n/a" if flag is None else ("yes" if flag else "no")


def too_small(count: int, consequence: str) -> str:
    """The page's note under a pile too large for the default square target."""
    return (
        f"The default square ({SQUARE_AREA:.3f} m^2) cannot hold {count} carrots (about "
        f"{count * CARROT_AREA:.3f} m^2 of carrot): {consequence}. The planning section below gives such piles a "
        "square sized to them (the carrots cover 60% of it), the models beside the oracle on the same piles."
    )


def scenario(pile: PileParams | None = None, carrots: int | None = None, **fields) -> dict:
    """A closed loop of a study, as a worker's job (a scenario dict): a
    :class:`~pile_drake.scenario.ClosedLoopScenario` of ``fields`` (in the flat form,
    :func:`~pile_drake.scenario.flat_scenario_dict`), on ``pile`` (default
    the default pile) set to ``carrots`` pieces (default its own count), validated."""
    pile = pile if pile is not None else PileParams()
    if carrots is not None:
        pile = dataclasses.replace(pile, count=carrots)
    return scenario_from_flat_dict({**fields, "pile": pile}).to_dict()


def run_loops(jobs, executor, progress: bool, desc: str) -> list[dict]:
    """Closed loops of scenario dicts ``jobs`` on ``executor`` (not kept), sorted."""
    from .cached_runs import run_shipped_loops

    results = run_shipped_loops(list(jobs), executor, desc, progress)
    return sorted(results, key=lambda r: (r["model"], r["target"], r["carrots"], r["seed"]))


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
    pushes to 20% (over the runs that got there), the median decision time and the stuck
    streaks (:func:`~pile_drake.loops.results.summarize_runs`' ``stuck_streaks``,
    ``ends_stuck`` and ``stuck``)."""
    s = summarize_runs(runs, converge_at=CONVERGED_AT)
    reached = [p for p in (pushes_to(r) for r in runs) if p is not None]
    return {
        "runs": s["runs"],
        "mean": s["mean"],
        "std": s["std"],
        "converged": s["converged"],
        "ratios": s["ratios"],
        "pushes_to_20": float(np.median(reached)) if reached else None,
        "reached": len(reached),
        "ms_per_step": 1e3 * s["median_control_seconds"],
        **{k: s[k] for k in ("stuck_streaks", "ends_stuck", "stuck")},
    }


#: what a table's stuck column means, for a section's text
STUCK_METHOD = (
    f"*Stuck*: the longest streak of one push repeated while no piece moved {1000 * STUCK_MOVE:.0f} mm, before "
    f"the pile converged, and how many runs end in one (their last {STUCK_END} pushes), with the final / initial "
    "`V_true` of those runs against the rest."
)


def stuck_cell(s: dict) -> str:
    """A table cell of a summary's stuck streaks (:data:`STUCK_METHOD`): ``n/a`` for runs
    that do not record how far a push moved the pile (kept from before it was)."""
    st = s.get("stuck")
    if not st or not st["known"]:
        return "n/a"
    cell = f"{st['longest']} ({st['end_stuck']}/{st['known']} end stuck"
    if st["end_stuck"]:
        cell += f": {fmt(st['ratio_stuck'])} against {fmt(st['ratio_rest'])}"
    return cell + ")"


def pairs_store(
    kind: str,
    n: int,
    seed: int,
    work: Path,
    plant: str = "pymunk",
    carrots: tuple | None = None,
    pile=None,
    pile_name: str = "",
):
    """The collection :func:`collect_pairs` makes of these arguments, before any work:
    its :class:`~pile_drake.data.collect.CollectConfig` and the path of its store (what
    the report's cost model counts)."""
    from ..data.collect import CollectConfig

    config = CollectConfig(kind=kind, samples=n, seed=seed, plant=plant)
    if pile is not None:
        if not pile_name:
            raise ValueError("a collection of another pile needs its name")
        config.pile = pile
    name = f"{pile_name}_{kind}_{n}_s{seed}" if pile_name else f"{kind}_{n}_s{seed}"
    if carrots is not None:
        config.carrots_min, config.carrots_max = (int(c) for c in carrots)
        config.validate()
        name = f"{plant}_{name}_c{config.carrots_min}-{config.carrots_max}"
    return config, Path(work) / f"{name}.zarr"


def collect_pairs(
    kind: str,
    n: int,
    seed: int,
    work: Path,
    executor,
    progress: bool,
    plant: str = "pymunk",
    carrots: tuple | None = None,
    pile=None,
    pile_name: str = "",
) -> dict:
    """``n`` pairs of ``kind`` with ``seed`` in ``work`` (resumed if there), on ``plant``'s
    pile, of ``carrots`` (min, max) pieces (default the collection's own range), of
    ``pile`` (:class:`~pile_drake.pile.params.PileParams`, default the default pile; then
    ``pile_name`` names it in the store's name): the dataset (``data``), its path, size,
    seed and the seconds the collection took."""
    from ..data.dataset import PushDataset, collect
    from ..scenario import collection_engine

    config, path = pairs_store(kind, n, seed, work, plant, carrots, pile, pile_name)
    physics_class = collection_engine(config)
    t = time.perf_counter()
    path = collect(config, path, executor=executor, progress=progress, physics_class=physics_class)
    return {"path": str(path), "pairs": n, "seed": seed, "seconds": time.perf_counter() - t, "data": PushDataset(path)}


def refit_models(push_data, work: Path, workers: int, progress: bool, executor, name: str = "linear_refit") -> dict:
    """The linear model refitted on this run's pairs (local-support NNLS, the shipped
    recipe), saved as ``work/<name>``."""
    from ..foresight.switched_linear.fit import fit_switched_linear

    data = push_data["data"]
    t = time.perf_counter()
    model = fit_switched_linear(
        data.arrays(),
        data.config.action_grid.lengths,
        "nnls",
        BOARD,
        workers=workers,
        progress=progress,
        training_set=Path(push_data["path"]).name,
        support="local",
        executor=executor,
    )
    path, _ = model.save(Path(work) / name)
    return {"linear_refit": str(path), "seconds": time.perf_counter() - t}


def fitted_path(store) -> Path:
    """Where :func:`fitted_model` keeps the linear model fitted on the pairs of ``store``."""
    store = Path(store)
    return store.parent / f"linear_{store.stem}.npz"


def fitted_model(data: dict, workers: int, progress: bool, executor) -> str:
    """The path of the linear model fitted on the push-frame pairs ``data`` (a
    :func:`collect_pairs` result), kept beside them: fitted once, and named after its data
    (other data, another fit)."""
    path = fitted_path(data["path"])
    if path.is_file():
        return str(path)
    return refit_models(data, path.parent, workers, progress, executor, name=path.stem)["linear_refit"]


def letter_target(folder: Path, write: bool = True) -> str:
    """The ``letter`` target's ``--target``: its mask image in ``folder``, written there
    unless ``write`` is false (a plan names it without making it)."""
    path = Path(folder) / "letter_S.png"
    return str(letter_mask(path) if write else path)


def letter_mask(path: Path, letter: str = "S", size: int = 256) -> Path:
    """A square mask image of ``letter`` written to ``path``: the ``letter`` target."""
    import cv2

    img = np.zeros((size, size), np.uint8)
    (w, h), _ = cv2.getTextSize(letter, cv2.FONT_HERSHEY_SIMPLEX, 6.0, 40)
    cv2.putText(img, letter, ((size - w) // 2, (size + h) // 2), cv2.FONT_HERSHEY_SIMPLEX, 6.0, 255, 40)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), img)
    return path

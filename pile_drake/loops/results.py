"""What a closed-loop run reports, in one place: the JSON result both loops write, the
one-line summary the CLI prints, and the statistics over runs that ``sweep`` and the
report tabulate. Drake-free, so sweep workers and the report share it.

A result (``pile-drake run --json``) is :func:`result_header` (what was run) plus
``initial`` and ``final`` (``{V, V_true, coverage}``, final also ``carrots_off_board``),
``steps`` (:func:`step_record` per push) and ``wall_seconds``.

*Stuck* (the paper's failure mode of DVF-Original: a push that changes nothing feeds the
model the same image, so it chooses the same push again): a *stuck streak* is a run of
consecutive pushes of one action (to ``SAME_ACTION``), each of which moved no piece by
``STUCK_MOVE`` or more (``max_piece_displacement`` of its step), made before the pile
converged. A run *ends stuck* when its last ``STUCK_END`` pushes are one such streak.
"""

from __future__ import annotations

import math
import statistics

import numpy as np

from ..scenario_parts import effective_target_scale

# A run has converged when its final V_true is at most this fraction of the initial one.
CONVERGED = 0.2

#: A push moved the pile when some piece's centroid moved at least this far during it (m).
#: 1 mm is a tenth of a piece's radius and a sixteenth of a pixel of the 32 x 32 image of
#: the 0.5 m board: below it the model is fed the same image again (the paper's loop).
#: Measured: pushes that touch the pile move a piece 70-190 mm; pushes that miss it leave
#: the pieces still to 0.03 mm on pymunk (settling creep) and to 0 on the multibody pile.
STUCK_MOVE = 1e-3
#: A run ends stuck when its last this many pushes are one stuck streak: the same idle
#: push three times running is a loop the model does not leave, not one wasted push.
STUCK_END = 3
#: Two pushes are one action when their parameters agree to this (m, rad): the models
#: choose from a grid, so a repeated push is the same grid action up to JSON round-off.
SAME_ACTION = 1e-6


def finite_or_none(x: float):
    """``x`` as a float, or None (JSON null) where it is infinite or NaN."""
    return float(x) if math.isfinite(x) else None


def metrics_record(metrics: dict) -> dict:
    """``{V, V_true, coverage}`` of one state, JSON-ready."""
    return {k: finite_or_none(v) for k, v in metrics.items()}


def result_header(scenario, model_name: str, actions) -> dict:
    """The run-describing fields every result file starts with."""
    return {
        "model": model_name,
        "target": scenario.target,
        "seed": int(scenario.seed),
        "carrots": int(scenario.pile.count),
        "resolution": int(scenario.resolution),
        "norm": finite_or_none(float(scenario.norm)) or "inf",
        "actions_in_grid": int(len(actions)),
        "push_period_s": float(scenario.push_cycle.period),
        "plant": scenario.plant.kind,
        "horizon": int(scenario.planner.horizon),
        "beam": int(scenario.planner.beam) if scenario.planner.horizon > 1 else 1,
        "adapt": bool(scenario.adapts),
        "target_scale": float(effective_target_scale(scenario)),
    }


def step_record(
    k: int,
    action,
    metrics: dict,
    predicted_value: float,
    control_seconds: float,
    max_piece_displacement: float | None = None,
) -> dict:
    """One push: the action chosen, ``metrics`` (:func:`metrics_record` of the state once
    it settled), the ``V`` the model predicted for it, the decision's wall time and how far
    the push moved the pile (:func:`max_piece_displacement`, m; None where nobody knows
    the true pile, a real robot)."""
    return {
        "k": int(k),
        "action": [float(v) for v in action],
        **metrics,
        "predicted_V": finite_or_none(predicted_value),
        "control_seconds": float(control_seconds),
        "max_piece_displacement": None if max_piece_displacement is None else float(max_piece_displacement),
    }


def max_piece_displacement(before, after) -> float:
    """The farthest any piece's centroid moved from pose array ``before`` to ``after``
    (each (n, 3): x, y, theta of every piece, m and rad), in m; 0 for no pieces."""
    before, after = np.asarray(before, float), np.asarray(after, float)
    if before.shape != after.shape:
        raise ValueError(f"piece poses of shapes {before.shape} and {after.shape}: not the same pieces")
    if not len(before):
        return 0.0
    return float(np.linalg.norm(after[:, :2] - before[:, :2], axis=1).max())


def fault_record(k: int, action, fault: Exception) -> dict:
    """What stopped a run: the push (0-based) during which the pile simulation failed,
    its action and the fault's message. The pushes before it are the run's result."""
    return {"push": int(k), "action": [float(v) for v in action], "message": str(fault)}


def run_result(
    scenario,
    model_name: str,
    actions,
    initial: dict,
    steps: list[dict],
    carrots_off_board: int | None,
    wall_seconds: float,
) -> dict:
    """The whole result of a run (see the module docstring); ``carrots_off_board`` is None
    where nobody knows the true pile (a real robot)."""
    final = {key: (steps[-1] if steps else initial)[key] for key in ("V", "V_true", "coverage")}
    final["carrots_off_board"] = None if carrots_off_board is None else int(carrots_off_board)
    return {
        **result_header(scenario, model_name, actions),
        "initial": initial,
        "final": final,
        "steps": steps,
        "wall_seconds": wall_seconds,
    }


def summary_line(result: dict) -> str:
    """One line: model, seed, V_true initial -> final (ratio), coverage, wall time; the
    image's V instead where the true pile is unknown (a real robot)."""
    key = "V_true" if result["initial"]["V_true"] is not None else "V"
    v0, v1 = result["initial"][key], result["final"][key]
    if v0 == 0:  # the pile started inside the target: there is no ratio to give
        of_initial = "inside the target from the start" if v1 == 0 else "started inside the target"
    else:
        of_initial = f"{100 * v1 / v0:.1f}% of initial" if v0 is not None and v1 is not None else "nan% of initial"
    line = f"{result['model']} seed {result['seed']}: {key} {v0:.4f} -> {v1:.4f} m ({of_initial})"
    if result["initial"]["coverage"] is not None:
        line += f", coverage {result['initial']['coverage']:.2f} -> {result['final']['coverage']:.2f}"
    line += f", {len(result['steps'])} pushes in {result['wall_seconds']:.1f} s"
    arm = result.get("arm_tracking")
    if arm:
        line += (
            f"; arm: tracking <= {1000 * arm['max_contact_tracking_error_m']:.1f} mm, "
            f"{arm['unreachable_pushes']} unreachable"
        )
    if result.get("camera_vs_raster_mean_abs") is not None:
        line += f"; camera vs raster {result['camera_vs_raster_mean_abs']:.4f}"
    return line


def final_ratio(result: dict) -> float | None:
    """Final over initial ``V_true`` of a run: 0 for a pile inside the target from start
    to end (nothing to do, done), None for one that started inside and was pushed out
    (no ratio says how far)."""
    v0, v1 = result["initial"]["V_true"], result["final"]["V_true"]
    if v0 == 0:
        return 0.0 if v1 == 0 else None
    return v1 / v0


def summarize_runs(runs: list[dict], converge_at: float = CONVERGED) -> dict:
    """Statistics over runs of one model and condition: the final / initial ``V_true``
    ratios, their mean and spread, how many converged (ratio <= ``converge_at``), the
    median control step, and per run its longest stuck streak and whether it ends stuck
    (``stuck_streaks``, ``ends_stuck``: None for a run whose steps do not record how far
    each push moved the pile) with their statistics ``stuck`` (:func:`stuck_statistics`).
    A run without a ratio (:func:`final_ratio`) is left out of the mean and did not converge."""
    ratios = [final_ratio(r) for r in runs]
    known = [x for x in ratios if x is not None]
    ctrl = [s["control_seconds"] for r in runs for s in r["steps"]]
    per_push = [stuck_streaks(r) for r in runs]
    streaks = [_longest(s) for s in per_push]
    ends = [_ends(s) for s in per_push]
    return {
        "runs": len(runs),
        "ratios": ratios,
        "mean": statistics.mean(known) if known else None,
        "std": statistics.pstdev(known) if len(known) > 1 else 0.0,
        "converged": sum(x is not None and x <= converge_at for x in ratios),
        "median_control_seconds": statistics.median(ctrl) if ctrl else 0.0,
        "stuck_streaks": streaks,
        "ends_stuck": ends,
        "stuck": stuck_statistics(streaks, ends, ratios),
    }


def stuck_streaks(run: dict, move: float = STUCK_MOVE, converged: float = CONVERGED) -> list[int] | None:
    """Per push of ``run``, the length of the stuck streak it ends (0 where it is not
    stuck): a push is stuck when it moved no piece by ``move`` (m) or more and the pile
    before it had not converged (V_true > ``converged`` x initial: once the pile is in the
    target, pushes that touch nothing are harmless, and every model makes them); a stuck
    push of the previous push's action extends that push's streak. None where a step does
    not record ``max_piece_displacement`` (runs kept from before it was recorded, a real
    robot)."""
    moved = [s.get("max_piece_displacement") for s in run["steps"]]
    if any(m is None for m in moved):
        return None
    v0 = run["initial"]["V_true"]
    out, prev_a, prev_v = [], None, v0
    for s, m in zip(run["steps"], moved):
        stuck = m < move and prev_v > converged * v0
        repeat = prev_a is not None and np.allclose(s["action"], prev_a, rtol=0.0, atol=SAME_ACTION)
        if not stuck:
            out.append(0)
        else:
            out.append(out[-1] + 1 if repeat and out[-1] else 1)
        prev_a, prev_v = s["action"], s["V_true"]
    return out


def longest_stuck_streak(run: dict, move: float = STUCK_MOVE) -> int | None:
    """The most pushes of one stuck streak in ``run`` (:func:`stuck_streaks`; 0 for none,
    None where the steps do not record how far each push moved the pile)."""
    return _longest(stuck_streaks(run, move))


def _longest(streaks: list[int] | None) -> int | None:
    return None if streaks is None else max(streaks, default=0)


def ends_stuck(run: dict, end: int = STUCK_END, move: float = STUCK_MOVE) -> bool | None:
    """Whether ``run``'s last ``end`` pushes are one stuck streak (None where the steps do
    not record how far each push moved the pile)."""
    return _ends(stuck_streaks(run, move), end)


def _ends(streaks: list[int] | None, end: int = STUCK_END) -> bool | None:
    return None if streaks is None else bool(streaks) and streaks[-1] >= end


def stuck_statistics(streaks: list, ends: list, ratios: list) -> dict:
    """Stuck streaks over runs, from per-run lists aligned with each other (None: not
    known): ``known`` runs, their ``longest`` streak, how many ``end_stuck``, and the mean
    final / initial ``V_true`` of the runs that end stuck (``ratio_stuck``) and of the
    others (``ratio_rest``); None for a statistic of no runs. Lists of several summaries
    joined give the statistics of them all."""
    if not len(streaks) == len(ends) == len(ratios):
        raise ValueError(f"{len(streaks)} streaks, {len(ends)} endings and {len(ratios)} ratios: not the same runs")
    known = [(s, e, r) for s, e, r in zip(streaks, ends, ratios) if s is not None and e is not None]

    def mean(group):
        values = [r for _, e, r in known if e == group and r is not None]
        return statistics.mean(values) if values else None

    return {
        "known": len(known),
        "longest": max((s for s, _, _ in known), default=None),
        "end_stuck": sum(e for _, e, _ in known),
        "ratio_stuck": mean(True),
        "ratio_rest": mean(False),
    }


def group_runs(runs: list[dict], *keys: str) -> dict[tuple, list[dict]]:
    """Runs grouped by the values of ``keys`` (e.g. ``"model", "target"``), in first-seen order."""
    groups: dict[tuple, list[dict]] = {}
    for r in runs:
        groups.setdefault(tuple(r[k] for k in keys), []).append(r)
    return groups

"""What a closed-loop run reports, in one place: the JSON result both loops write, the
one-line summary the CLI prints, and the statistics over runs that ``sweep`` and the
report tabulate. Drake-free, so sweep workers and the report share it.

A result (``pile-drake run --json``) is :func:`result_header` (what was run) plus
``initial`` and ``final`` (``{V, V_true, coverage}``, final also ``carrots_off_board``),
``steps`` (:func:`step_record` per push) and ``wall_seconds``.
"""

from __future__ import annotations

import math
import statistics

import numpy as np

from ..scenario_parts import effective_target_scale

# A run has converged when its final V_true is at most this fraction of the initial one.
CONVERGED = 0.2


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


def step_record(k: int, action, metrics: dict, predicted_value: float, control_seconds: float) -> dict:
    """One push: the action chosen, ``metrics`` (:func:`metrics_record` of the state once
    it settled), the ``V`` the model predicted for it and the decision's wall time."""
    return {
        "k": int(k),
        "action": [float(v) for v in action],
        **metrics,
        "predicted_V": finite_or_none(predicted_value),
        "control_seconds": float(control_seconds),
    }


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
    median control step and the longest stuck streak (:func:`longest_stuck_streak`). A run
    without a ratio (:func:`final_ratio`) is left out of the mean and did not converge."""
    ratios = [final_ratio(r) for r in runs]
    known = [x for x in ratios if x is not None]
    ctrl = [s["control_seconds"] for r in runs for s in r["steps"]]
    stuck = [longest_stuck_streak(r) for r in runs]
    return {
        "runs": len(runs),
        "ratios": ratios,
        "mean": statistics.mean(known) if known else None,
        "std": statistics.pstdev(known) if len(known) > 1 else 0.0,
        "converged": sum(x is not None and x <= converge_at for x in ratios),
        "median_control_seconds": statistics.median(ctrl) if ctrl else 0.0,
        "max_repeats": max(stuck) if stuck else 0,
    }


def longest_stuck_streak(run: dict, converged: float = CONVERGED) -> int:
    """The longest streak of one action repeated while V_true does not change, before the
    pile has converged (V_true > ``converged`` x initial): once it is in the target, pushes
    that touch nothing are harmless, and every model makes them."""
    best = cur = 0
    v0 = run["initial"]["V_true"]
    prev_a, prev_v = None, v0
    for s in run["steps"]:
        same = (
            prev_a is not None
            and np.allclose(s["action"], prev_a)
            and abs(s["V_true"] - prev_v) < 1e-5
            and prev_v > converged * v0
        )
        cur = cur + 1 if same else 0
        best = max(best, cur)
        prev_a, prev_v = s["action"], s["V_true"]
    return best


def group_runs(runs: list[dict], *keys: str) -> dict[tuple, list[dict]]:
    """Runs grouped by the values of ``keys`` (e.g. ``"model", "target"``), in first-seen order."""
    groups: dict[tuple, list[dict]] = {}
    for r in runs:
        groups.setdefault(tuple(r[k] for k in keys), []).append(r)
    return groups

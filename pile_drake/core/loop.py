"""The closed loop without Drake: the same pile updates, camera, controller and figures
as the diagram of :mod:`pile_drake.diagrams`, for sweep workers that import cores only.

The diagram and this loop agree to round-off (``tests/test_core_loop.py``): the plant's
updates are :func:`~pile_drake.core.push_cycle.simulate_cycle`'s, the camera is the same
rasteriser and the controller the same greedy search.
"""

from __future__ import annotations

import math
import time


from .greedy import greedy_action
from .lyapunov import LyapunovFunction
from .pile import PilePhysics
from .push_cycle import simulate_cycle
from .raster import PileRasterizer
from .targets import make_target


def finite_or_none(x: float):
    return float(x) if math.isfinite(x) else None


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
    }


def run_core_loop(scenario, model=None) -> dict:
    """Run ``scenario`` and return the same JSON-ready result as
    :func:`pile_drake.closed_loop.run_closed_loop` (``wall_seconds`` included)."""
    from ..foresight.registry import make_model

    scenario.validate()
    physics, state = PilePhysics.random(scenario.pile, scenario.seed)
    board = scenario.pile.board
    lyapunov = LyapunovFunction(make_target(scenario.target, board, scenario.target_scale), scenario.resolution, scenario.norm)
    actions = scenario.action_grid.build(board)
    if model is None:
        model = make_model(scenario.model, physics=physics, cycle=scenario.push_cycle, resolution=scenario.resolution,
                           oracle_max_simulated=scenario.oracle_max_simulated, oracle_proposal=scenario.oracle_proposal,
                           seed=scenario.seed, model_path=scenario.model_path or None)
    if hasattr(model, "prepare"):
        model.prepare(actions, lyapunov)
    raster = PileRasterizer(physics.shapes, board, scenario.resolution)

    def metrics(s):
        poses = physics.layout.carrot_poses(s)
        return {k: finite_or_none(v) for k, v in lyapunov.metrics(raster.render(poses), poses).items()}

    started = time.perf_counter()
    initial = metrics(state)
    steps = []
    for k in range(scenario.pushes):
        image = raster.render(physics.layout.carrot_poses(state))
        t = time.perf_counter()
        choice = greedy_action(model, image, actions, lyapunov, state)
        seconds = time.perf_counter() - t
        state = simulate_cycle(physics, state, choice.action, scenario.push_cycle)
        steps.append({"k": k, "action": [float(v) for v in choice.action], **metrics(state),
                      "predicted_V": finite_or_none(choice.predicted_value), "control_seconds": seconds})
    final = {key: (steps[-1] if steps else initial)[key] for key in ("V", "V_true", "coverage")}
    final["carrots_off_board"] = physics.off_board_count(state)
    return {**result_header(scenario, getattr(model, "name", scenario.model), actions),
            "initial": initial, "final": final, "steps": steps, "wall_seconds": time.perf_counter() - started}


def run_scenario_job(job) -> dict:
    """Sweep work item: a scenario's fields as a dict (picklable, Drake-free)."""
    from ..scenario import ClosedLoopScenario
    from .actions import ActionGridSpec
    from .pile import PileParams
    from .push_cycle import PushCycle

    d = dict(job)
    d["pile"] = PileParams(**d["pile"])
    d["push_cycle"] = PushCycle(**d["push_cycle"])
    d["action_grid"] = ActionGridSpec(**d["action_grid"])
    return run_core_loop(ClosedLoopScenario(**d))

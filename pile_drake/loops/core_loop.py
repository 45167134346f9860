"""The closed loop without Drake: the same pile updates, camera, controller and figures
as the diagram of :mod:`pile_drake.diagrams`, for sweep workers that import cores only.

The diagram and this loop agree to round-off (``tests/test_core_loop.py``): the plant's
updates are :func:`~pile_drake.pile.push_cycle.simulate_cycle`'s, the camera is the same
rasteriser and the controller the same greedy search.
"""

from __future__ import annotations

import gc
import time

from .. import scenario_parts as parts
from ..control.decision import DecisionPolicy
from ..pile.push_cycle import simulate_cycle
from ..scenario import ClosedLoopScenario
from ..util import interrupts
from ..util.faults import PileFault
from ..vision.raster import PileRasterizer
from .results import fault_record, max_piece_displacement, metrics_record, run_result, step_record


def run_core_loop(scenario: ClosedLoopScenario, model=None) -> dict:
    """Run ``scenario`` and return the same JSON-ready result as
    :func:`~pile_drake.loops.diagram_loop.run_closed_loop` (``wall_seconds`` included;
    interrupted, the pushes that finished, with ``"partial": True``)."""
    physics, state, task = parts.prepare_run(scenario, model)
    lyapunov, model, actions, adaptation = task.lyapunov, task.model, task.actions, task.adaptation
    policy = DecisionPolicy(model, lyapunov, actions, scenario.planner.horizon, scenario.planner.beam, adaptation)
    raster = PileRasterizer(physics.shapes, scenario.pile.board, scenario.resolution)

    def metrics(s):
        poses = physics.layout.carrot_poses(s)
        return metrics_record(lyapunov.metrics(raster.render(poses), poses))

    started = time.perf_counter()
    initial = metrics(state)
    steps = []
    fault = None
    previous = None  # (image, action) of the last push executed, for the adaptation
    with interrupts.keep_finished() as stop:
        for k in range(scenario.pushes):
            image = raster.render(physics.layout.carrot_poses(state))
            decision = policy.decide(image, previous, state)
            try:
                after = simulate_cycle(physics, state, decision.action, scenario.push_cycle)
            except PileFault as err:
                fault = fault_record(k, decision.action, err)
                break
            moved = max_piece_displacement(physics.layout.carrot_poses(state), physics.layout.carrot_poses(after))
            steps.append(
                step_record(k, decision.action, metrics(after), decision.predicted_value, decision.seconds, moved)
            )
            previous = (image, decision.action)
            state = after
    result = run_result(
        scenario,
        getattr(model, "name", scenario.model),
        actions,
        initial,
        steps,
        physics.off_board_count(state),
        time.perf_counter() - started,
    )
    if adaptation is not None:
        result["adaptation"] = adaptation.history()
    if stop.interrupted or fault:
        result["partial"] = True
    if fault:
        result["fault"] = fault
    return result


def run_scenario_job(job: dict) -> dict:
    """Sweep work item: a scenario in its flat form (:func:`~pile_drake.scenario.flat_scenario_dict`, picklable).
    Raster-camera, arm-free scenarios run here, Drake-free; the others (a rendered camera,
    the arm) need the diagram and run in :func:`~pile_drake.loops.diagram_loop.run_closed_loop`."""
    scenario = ClosedLoopScenario.from_dict(job)
    try:
        if scenario.camera.kind == "raster" and not scenario.uses_arm:
            result = run_core_loop(scenario)
        else:
            from .diagram_loop import run_closed_loop

            result = run_closed_loop(scenario, progress=False).result
    finally:
        gc.collect()  # a Drake diagram is a reference cycle: a worker's runs would pile up
    if result.get("partial") and not result.get("fault"):
        # Interrupted: a loop keeps its pushes for one run, but a job of many runs (a sweep,
        # a report section, in this process when there is one worker) must stop, not go
        # on to the next run.
        raise KeyboardInterrupt(f"interrupted after {len(result['steps'])} pushes of seed {scenario.seed}")
    return result

"""Run the closed-loop diagram push by push and collect the per-push figures."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from pydrake.systems.analysis import Simulator
from tqdm import tqdm

from .. import scenario_parts as parts
from ..diagrams import ClosedLoop, build_closed_loop
from ..scenario import ClosedLoopScenario
from ..util import interrupts
from ..util.faults import PileFault
from ..util.files import atomic_write_text
from .results import fault_record, max_piece_displacement, metrics_record, run_result, step_record


@dataclass
class ClosedLoopRun:
    """The run's JSON-ready summary plus, if recorded, the image after every push."""

    result: dict
    images: list = field(default_factory=list)


def _metrics(loop: ClosedLoop, context) -> tuple[dict, object, object]:
    """The state's metrics, its image and its piece poses ((n, 3), a copy)."""
    diagram = loop.diagram
    image = diagram.GetOutputPort("image").Eval(context)
    poses = diagram.GetOutputPort("carrot_poses").Eval(context).reshape(-1, 3).copy()
    return metrics_record(loop.lyapunov.metrics(image, poses)), image, poses


def run_closed_loop(
    scenario: ClosedLoopScenario,
    model=None,
    progress: bool = True,
    record_images: bool = False,
    meshcat=None,
    record_html=None,
    interactive: bool = False,
    on_push=None,
) -> ClosedLoopRun:
    """Simulate ``scenario.pushes`` pushes and return the per-push figures.

    Step ``k`` (0-based) reports the action chosen from the image after push ``k - 1``,
    its ``predicted_V`` and ``control_seconds``, and ``V``, ``V_true``, ``coverage``
    measured once that push has settled. ``on_push(k, loop, context)`` is called after
    each push. Interrupted (KeyboardInterrupt, which ``pile-drake`` also raises on
    SIGTERM), it returns the pushes that finished, with ``result["partial"] = True``.

    With ``meshcat`` the scene, the image panels and the Lyapunov curve are drawn live;
    ``record_html`` also records the run and writes a self-contained replay page there;
    ``interactive`` pauses before every push for the Meshcat controls of
    :class:`~pile_drake.visualization.explorer.ActionExplorer` (step, run, stop, and
    sliders to try other actions and models)."""
    if (record_html or interactive) and meshcat is None:
        raise ValueError("recording and interactive mode need a Meshcat instance")
    loop = build_closed_loop(
        scenario,
        model=model,
        meshcat=meshcat,
        recording=record_html is not None,
        publish_period=0.1 if record_html else 0.05,  # recorded frames: 10 a second
    )
    simulator = Simulator(loop.diagram)
    context = simulator.get_mutable_context()
    if record_html:
        meshcat.StartRecording(1.0 / 0.1, True)
    simulator.Initialize()
    explorer = make_explorer(meshcat, loop) if interactive else None
    period = scenario.push_cycle.period
    decided = 0.5 * scenario.push_cycle.latch_delay or 1e-6

    initial, image, poses = _metrics(loop, context)
    images = [image.copy()] if record_images else []
    steps = []
    started = time.perf_counter()
    fault = None
    with (
        tqdm(total=scenario.pushes, desc=f"{scenario.model} pushes", unit="push", disable=not progress) as bar,
        interrupts.keep_finished() as stop,
    ):
        for k in range(scenario.pushes):
            simulator.AdvanceTo(k * period + decided)
            if explorer is not None and explorer.wait(context) == "stop":
                break
            out = loop.diagram
            action = out.GetOutputPort("action").Eval(context).copy()
            predicted = float(out.GetOutputPort("predicted_lyapunov_value").Eval(context)[0])
            seconds = float(
                loop.controller.GetOutputPort("control_seconds").Eval(loop.controller.GetMyContextFromRoot(context))[0]
            )
            try:
                simulator.AdvanceTo((k + 1) * period)
            except PileFault as err:
                fault = fault_record(k, action, err)
                break
            before = poses
            metrics, image, poses = _metrics(loop, context)
            step = {
                **step_record(k, action, metrics, predicted, seconds, max_piece_displacement(before, poses)),
                **_arm_and_camera_figures(loop, context, image),
            }
            # a push counts once it has settled and been measured, never half of one
            if record_images:
                images.append(image.copy())
            steps.append(step)
            if on_push is not None:
                on_push(k, loop, context)
            bar.update(1)
            bar.set_postfix(V=f"{metrics['V']:.4f}", V_true=f"{metrics['V_true']:.4f}")
    wall = time.perf_counter() - started
    if record_html:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        atomic_write_text(record_html, meshcat.StaticHtml())
    # interrupted mid-push, the Context is past the last measured push: count what that one left
    state = loop.plant.get_pile_state(loop.plant.GetMyContextFromRoot(context))
    result = run_result(
        scenario,
        getattr(loop.model, "name", str(scenario.model)),
        loop.actions,
        initial,
        steps,
        loop.physics.off_board_count(state),
        wall,
    )
    if loop.controller.adaptation is not None:
        result["adaptation"] = loop.controller.adaptation.history()
    if stop.interrupted or fault:
        result["partial"] = True
    if fault:
        result["fault"] = fault
    if scenario.uses_arm or scenario.camera.kind != "raster":
        result["arm"] = scenario.uses_arm
        result["camera"] = scenario.camera.kind
        result["wall_seconds_per_push"] = wall / max(len(steps), 1)
    if scenario.uses_arm:
        from ..arm.push_executor import ArmMetrics, ArmPushStatus  # the arm's own, imported only with it

        m = ArmMetrics(loop.diagram.GetOutputPort("arm_metrics").Eval(context))
        status = ArmPushStatus(loop.diagram.GetOutputPort("push_status").Eval(context))
        result["arm_tracking"] = {
            "max_contact_tracking_error_m": float(m.max_contact_tracking_error),
            "max_joint_speed_over_limit": float(m.max_joint_speed_over_limit),
            "max_joint_position_over_limit": float(m.max_joint_position_over_limit),
            "contact_samples": int(m.contact_samples),
            "pushes": int(status.pushes),
            "unreachable_pushes": int(status.unreachable_pushes),
        }
    if scenario.camera.kind == "rendered":
        diffs = [s["camera_vs_raster_mean_abs"] for s in steps]
        result["camera_vs_raster_mean_abs"] = float(sum(diffs) / len(diffs)) if diffs else None
    return ClosedLoopRun(result, images)


def _arm_and_camera_figures(loop: ClosedLoop, context, image) -> dict:
    """Per-push extras of the arm / rendered-camera / multibody runs: whether the push
    was executed, how far the camera's pile image is from the raster one, and the 3D
    pile's fastest piece (m/s) and layer count at image time."""
    out = {}
    if loop.arm is not None:
        from ..arm.push_executor import ArmPushStatus

        status = ArmPushStatus(loop.diagram.GetOutputPort("push_status").Eval(context))
        out["push_reachable"] = bool(status.last_reachable)
    physics = loop.physics
    if hasattr(physics, "layers"):  # a 3D pile: is it at rest, and how high, when the image is taken
        state = loop.plant.get_pile_state(loop.plant.GetMyContextFromRoot(context))
        out["max_piece_speed"] = float(physics.layout.speeds(state)[0].max())
        out["layers"] = int(physics.layers(state))
    if loop.rendered_camera is not None:
        raster = loop.diagram.GetOutputPort("raster_image").Eval(context)
        out["camera_vs_raster_mean_abs"] = float(abs(image - raster).mean())
    return out


def make_explorer(meshcat, loop: ClosedLoop):
    """Meshcat controls offering the loop's model plus every other model that can be built
    for its scenario."""
    from ..foresight import MODEL_NAMES
    from ..visualization.explorer import ActionExplorer

    models = {getattr(loop.model, "name", "model"): loop.model}
    for name in MODEL_NAMES:
        if name in models:
            continue
        try:
            models[name] = parts.make_model(loop.scenario.replace(model=name, model_path=""), loop.physics)
        except (ValueError, FileNotFoundError):
            continue  # e.g. no shipped file for a learned model
    return ActionExplorer(meshcat, loop, models)

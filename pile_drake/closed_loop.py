"""Run the closed-loop diagram push by push and collect the per-push figures."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from pydrake.systems.analysis import Simulator

from .core.loop import finite_or_none as _finite_or_none
from .core.loop import result_header
from .diagrams import ClosedLoop, build_closed_loop
from .scenario import ClosedLoopScenario


@dataclass
class ClosedLoopRun:
    """The run's JSON-ready summary plus, if recorded, the image after every push."""

    result: dict
    images: list = field(default_factory=list)




def _metrics(loop: ClosedLoop, context) -> dict:
    diagram = loop.diagram
    image = diagram.GetOutputPort("image").Eval(context)
    poses = diagram.GetOutputPort("carrot_poses").Eval(context).reshape(-1, 3)
    m = loop.lyapunov.metrics(image, poses)
    return {k: _finite_or_none(v) for k, v in m.items()}, image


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
    each push.

    With ``meshcat`` the scene, the image panels and the Lyapunov curve are drawn live;
    ``record_html`` also records the run and writes a self-contained replay page there;
    ``interactive`` pauses before every push for the Meshcat controls of
    :class:`~pile_drake.visualization.explorer.ActionExplorer` (step, run, stop, and
    sliders to try other actions and models)."""
    if (record_html or interactive) and meshcat is None:
        raise ValueError("recording and interactive mode need a Meshcat instance")
    loop = build_closed_loop(
        scenario, model=model, meshcat=meshcat, recording=record_html is not None,
        publish_period=0.1 if record_html else 0.05,  # recorded frames: 10 a second
    )
    simulator = Simulator(loop.diagram)
    context = simulator.get_mutable_context()
    if record_html:
        meshcat.StartRecording(1.0 / 0.1, True)
    simulator.Initialize()
    explorer = _make_explorer(meshcat, loop) if interactive else None
    period = scenario.push_cycle.period
    decided = 0.5 * scenario.push_cycle.latch_delay or 1e-6

    initial, image = _metrics(loop, context)
    images = [image.copy()] if record_images else []
    steps = []
    started = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=scenario.pushes, desc=f"{scenario.model} pushes", unit="push")
    try:
        for k in range(scenario.pushes):
            simulator.AdvanceTo(k * period + decided)
            if explorer is not None and explorer.wait(context) == "stop":
                break
            out = loop.diagram
            action = out.GetOutputPort("action").Eval(context).copy()
            predicted = float(out.GetOutputPort("predicted_lyapunov_value").Eval(context)[0])
            seconds = float(loop.controller.GetOutputPort("control_seconds").Eval(
                loop.controller.GetMyContextFromRoot(context))[0])
            simulator.AdvanceTo((k + 1) * period)
            metrics, image = _metrics(loop, context)
            if record_images:
                images.append(image.copy())
            steps.append(
                {
                    "k": k,
                    "action": [float(v) for v in action],
                    **metrics,
                    "predicted_V": _finite_or_none(predicted),
                    "control_seconds": seconds,
                    **_arm_and_camera_figures(loop, context, image),
                }
            )
            if on_push is not None:
                on_push(k, loop, context)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(V=f"{metrics['V']:.4f}", V_true=f"{metrics['V_true']:.4f}")
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - started
    if record_html:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        _write_text(record_html, meshcat.StaticHtml())
    state = loop.plant.get_pile_state(loop.plant.GetMyContextFromRoot(context))
    final = dict(steps[-1]) if steps else dict(initial)
    final = {key: final[key] for key in ("V", "V_true", "coverage")}
    final["carrots_off_board"] = loop.physics.off_board_count(state)
    result = {
        **result_header(scenario, getattr(loop.model, "name", str(scenario.model)), loop.actions),
        "initial": initial,
        "final": final,
        "steps": steps,
        "wall_seconds": wall,
    }
    if scenario.arm or scenario.camera != "raster":
        result["arm"] = scenario.arm
        result["camera"] = scenario.camera
        result["wall_seconds_per_push"] = wall / max(len(steps), 1)
    if scenario.arm:
        m = loop.diagram.GetOutputPort("arm_metrics").Eval(context)
        status = loop.diagram.GetOutputPort("push_status").Eval(context)
        result["arm_tracking"] = {
            "max_contact_tracking_error_m": float(m[0]),
            "max_joint_speed_over_limit": float(m[1]),
            "max_joint_position_over_limit": float(m[2]),
            "contact_samples": int(m[3]),
            "pushes": int(status[0]),
            "unreachable_pushes": int(status[1]),
        }
    if scenario.camera == "rendered":
        diffs = [s["camera_vs_raster_mean_abs"] for s in steps]
        result["camera_vs_raster_mean_abs"] = float(sum(diffs) / len(diffs)) if diffs else None
    return ClosedLoopRun(result, images)


def _arm_and_camera_figures(loop: ClosedLoop, context, image) -> dict:
    """Per-push extras of the arm / rendered-camera runs: whether the push was
    executed, and how far the camera's pile image is from the raster one."""
    out = {}
    if loop.arm is not None:
        out["push_reachable"] = bool(loop.diagram.GetOutputPort("push_status").Eval(context)[2])
    if loop.rendered_camera is not None:
        raster = loop.diagram.GetOutputPort("raster_image").Eval(context)
        out["camera_vs_raster_mean_abs"] = float(abs(image - raster).mean())
    return out


def _write_text(path, text: str) -> None:
    from pathlib import Path

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def _make_explorer(meshcat, loop):
    """Controls offering the loop's model plus every other model that can be built."""
    from .foresight import MODEL_NAMES, make_model
    from .visualization.explorer import ActionExplorer

    models = {getattr(loop.model, "name", "model"): loop.model}
    for name in MODEL_NAMES:
        if name in models:
            continue
        try:
            models[name] = make_model(name, physics=loop.physics, cycle=loop.scenario.push_cycle,
                                      resolution=loop.scenario.resolution, seed=loop.scenario.seed)
        except (ValueError, FileNotFoundError):
            continue  # e.g. no shipped file for a learned model
    return ActionExplorer(meshcat, loop, models)


def summary_line(result: dict) -> str:
    """One line: model, seed, V_true initial -> final (ratio), coverage, wall time."""
    v0, v1 = result["initial"]["V_true"], result["final"]["V_true"]
    ratio = v1 / v0 if v0 else float("nan")
    line = (
        f"{result['model']} seed {result['seed']}: V_true {v0:.4f} -> {v1:.4f} m "
        f"({100 * ratio:.1f}% of initial), coverage {result['initial']['coverage']:.2f} -> "
        f"{result['final']['coverage']:.2f}, {len(result['steps'])} pushes in {result['wall_seconds']:.1f} s"
    )
    arm = result.get("arm_tracking")
    if arm:
        line += (f"; arm: tracking <= {1000 * arm['max_contact_tracking_error_m']:.1f} mm, "
                 f"{arm['unreachable_pushes']} unreachable")
    if result.get("camera_vs_raster_mean_abs") is not None:
        line += f"; camera vs raster {result['camera_vs_raster_mean_abs']:.4f}"
    return line

"""The closed loop's builder: a chain of one-concern steps.

:func:`build_closed_loop` adds, in order, the SceneGraph, the iiwa station (with
``arm``), the pile, the pusher, the cameras, the controller, the exported ports and the
Meshcat views (with ``meshcat``); each ``_add_*`` step takes the builder and what it
needs and returns the handles the next steps need (:mod:`pile_drake.diagram_steps` holds
the steps other builders share). The order is the order the systems are added in, which
fixes the subsystems' order in the diagram and its Context.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.math import RigidTransform
from pydrake.systems.framework import Diagram, DiagramBuilder

from . import scenario_parts as parts
from .diagram_steps import ControlTask, add_controller, add_pile_plant, add_scene_graph
from .pile.pymunk_engine import PilePhysics
from .scenario import ClosedLoopScenario, MultibodyPile, RenderedCamera
from .systems import ForesightPredictor, LyapunovGreedyController, PilePlant, PileRasterCamera, ScriptedPusher
from .task.lyapunov import LyapunovFunction
from .vision.marker_layout import MarkerLayout


@dataclass
class ClosedLoop:
    """The closed-loop diagram and handles to its parts."""

    diagram: Diagram
    plant: PilePlant
    pusher: ScriptedPusher
    camera: PileRasterCamera
    controller: LyapunovGreedyController
    scene_graph: SceneGraph
    physics: PilePhysics
    initial_state: np.ndarray
    lyapunov: LyapunovFunction
    actions: np.ndarray
    model: object
    scenario: ClosedLoopScenario
    visualizer: object = None
    inspector: object = None  # pile_drake.visualization.inspector.PileInspector with meshcat
    arm: object = None  # pile_drake.arm.station.ArmStation with the Iiwa pusher
    rendered_camera: object = None  # pile_drake.arm.camera.RenderedCamera with a RenderedCamera


@dataclass
class _Cameras:
    """The raster camera, and with ``camera: rendered`` the rendered one; ``image`` is the
    one the controller reads."""

    raster: PileRasterCamera
    rendered: object = None  # pile_drake.arm.camera.RenderedCamera

    @property
    def image(self):
        return (self.rendered.to_image if self.rendered is not None else self.raster).GetOutputPort("image")


def build_closed_loop(
    scenario: ClosedLoopScenario,
    model=None,
    builder: DiagramBuilder | None = None,
    meshcat=None,
    recording: bool = False,
    publish_period: float = 0.05,
) -> ClosedLoop:
    """Pile plant <- pusher <- greedy controller <- camera <- pile plant.

    The pusher is the scripted bar, or with the ``Iiwa`` pusher the iiwa station
    (:func:`~pile_drake.arm.station.add_arm_station`: the arm's MultibodyPlant shares the
    SceneGraph, the tool's actual pose drives the pile). The camera is the raster one, or
    with the ``RenderedCamera`` an ``RgbdSensor`` and ``RgbToPileImage``; the
    raster image is then still exported (``raster_image``) for comparison.

    The pile (shapes and settled initial state) is drawn from ``scenario.seed``. ``model``
    overrides ``scenario.model`` with any object that has the foresight interface. With
    ``meshcat``, a ``MeshcatVisualizer`` is attached to the SceneGraph (publishing every
    ``publish_period`` s) and a ``ForesightPredictor`` feeds a ``PileInspector`` that draws
    the images, the push rectangle and the Lyapunov curve; ``recording`` keys every push's
    panels to its time for a recorded replay."""
    physics, initial_state, task = parts.prepare_run(scenario, model)
    builder = builder or DiagramBuilder()
    rendered = isinstance(scenario.camera, RenderedCamera)
    scene_graph = add_scene_graph(builder, scenario.camera if rendered else None)
    arm, arm_pile = _add_arm_station(builder, scene_graph, scenario, physics, initial_state, task.actions)
    X_WB = arm.X_WB if arm is not None else RigidTransform()
    # The simulated board carries the calibration markers a real one has (the rendered
    # camera can then be calibrated from its own frames).
    markers = MarkerLayout() if rendered else None
    pile = _add_pile(builder, scene_graph, physics, initial_state, X_WB, arm, arm_pile, markers)
    pusher = _add_pusher(builder, scenario, physics, arm, pile, pushes_pile=arm_pile is None)
    cameras = _add_camera(builder, scene_graph, scenario, physics, pile, X_WB)
    controller = _add_controller(builder, scenario, task, physics, cameras.image, pile, pusher, arm)
    _add_exports(builder, cameras, pile, controller, arm)
    visualizer = inspector = None
    if meshcat is not None:
        visualizer = _add_meshcat(
            builder, scene_graph, meshcat, scenario, physics, pile, arm is not None, recording, publish_period
        )
        inspector = _add_inspector(
            builder, meshcat, scenario, task, physics, pile, cameras, controller, X_WB, recording
        )
    diagram = builder.Build()
    diagram.set_name("closed_loop")
    return ClosedLoop(
        diagram,
        pile,
        pusher,
        cameras.raster,
        controller,
        scene_graph,
        physics,
        initial_state,
        task.lyapunov,
        task.actions,
        task.model,
        scenario,
        visualizer,
        inspector,
        arm,
        cameras.rendered,
    )


def _add_arm_station(builder, scene_graph, scenario, physics, initial_state, actions) -> tuple:
    """With the :class:`~pile_drake.scenario.Iiwa` pusher, the iiwa station and (with the multibody pile) the
    :class:`~pile_drake.arm.multibody_pile.ArmPile` whose pieces it holds; else (None, None).
    It comes before the pile: the arm's scene places the board, and a multibody pile's
    pieces must be in the arm's plant before that plant is finalised."""
    if not scenario.uses_arm:
        return None, None
    from .arm.station import add_arm_station

    arm_pile = None
    if isinstance(scenario.plant, MultibodyPile):  # the pieces in the arm's own plant, pushed by the tool
        from .arm.multibody_pile import ArmPile

        arm_pile = ArmPile(physics, initial_state)
    arm = add_arm_station(
        builder,
        scene_graph,
        scenario.push_cycle,
        scenario.pusher.arm,
        scenario.pile,
        actions,
        before_finalize=arm_pile.add if arm_pile else None,
    )
    return arm, arm_pile


def _add_pile(builder, scene_graph, physics, initial_state, X_WB, arm, arm_pile, markers):
    """The pile the cameras see: a ``PilePlant`` on the SceneGraph, or for the multibody
    pile in the arm's plant the ``MultibodyPileReader`` that reads it off that plant."""
    if arm_pile is None:
        return add_pile_plant(
            builder, scene_graph, physics, initial_state, X_WB, on_arm=arm is not None, markers=markers
        )
    from .systems.pile_plant import register_markers

    pile = arm_pile.finish(builder, arm.plant, scene_graph)
    if markers is not None:
        register_markers(scene_graph, markers, physics.params.board, X_WB)
    return pile


def _add_pusher(builder, scenario, physics, arm, pile, pushes_pile: bool):
    """What takes the controller's ``action``: the scripted bar, or the arm's push executor,
    whose tool's actual pose then drives the pile. ``pushes_pile`` False: the pile is in
    the arm's plant and the tool's own geometry pushes it, no pose to hand over."""
    if arm is None:
        pusher = builder.AddNamedSystem(
            "scripted_pusher", ScriptedPusher(scenario.push_cycle, scenario.pile, physics.home_pusher())
        )
        pose = pusher.GetOutputPort("pusher_pose")
    else:
        pusher, pose = arm.executor, arm.pusher_pose.GetOutputPort("pose")
    if pushes_pile:
        builder.Connect(pose, pile.GetInputPort("pusher_pose"))
    return pusher


def _add_camera(builder, scene_graph, scenario, physics, pile, X_WB) -> _Cameras:
    """The raster camera on the carrots' poses, and with ``camera: rendered`` the
    ``RgbdSensor`` and its ``RgbToPileImage`` (the controller then reads the rendered image;
    the raster one stays for comparison)."""
    board = scenario.pile.board
    raster = builder.AddNamedSystem("raster_camera", PileRasterCamera(physics.shapes, board, scenario.resolution))
    builder.Connect(pile.GetOutputPort("carrot_poses"), raster.GetInputPort("carrot_poses"))
    if not isinstance(scenario.camera, RenderedCamera):
        return _Cameras(raster)
    from .arm.camera import add_rendered_camera

    return _Cameras(
        raster,
        add_rendered_camera(
            builder, scene_graph, scenario.camera, X_WB, board, scenario.resolution, pile.carrot_height
        ),
    )


def _add_controller(builder, scenario, task: ControlTask, physics, image, pile, pusher, arm):
    """The controller, deciding once a push period on ``image`` and commanding ``pusher``;
    on the arm only among the pushes the arm can reach; the oracle also reads the true pile."""
    controller = add_controller(
        builder,
        scenario,
        task,
        scenario.push_cycle.period,
        action_mask=arm is not None,
        pile_state_size=physics.layout.size,
    )
    builder.Connect(image, controller.GetInputPort("image"))
    builder.Connect(controller.GetOutputPort("action"), pusher.GetInputPort("action"))
    if arm is not None:
        builder.Connect(arm.executor.GetOutputPort("allowed_actions"), controller.GetInputPort("allowed_actions"))
    if task.model.requires_pile_state:
        builder.Connect(pile.GetOutputPort("pile_state"), controller.GetInputPort("pile_state"))
    return controller


def _add_exports(builder, cameras: _Cameras, pile, controller, arm) -> None:
    """The diagram's outputs, in this order (their indices): the controller's image, the
    rendered camera's (raster and colour), the arm's, then the pile's and the controller's."""
    builder.ExportOutput(cameras.image, "image")
    if cameras.rendered is not None:
        builder.ExportOutput(cameras.raster.GetOutputPort("image"), "raster_image")
        builder.ExportOutput(cameras.rendered.sensor.color_image_output_port(), "color_image")
    if arm is not None:
        builder.ExportOutput(arm.monitor.GetOutputPort("metrics"), "arm_metrics")
        builder.ExportOutput(arm.executor.GetOutputPort("push_status"), "push_status")
    for system, port in (
        (pile, "carrot_poses"),
        (controller, "action"),
        (controller, "lyapunov_value"),
        (controller, "predicted_lyapunov_value"),
    ):
        builder.ExportOutput(system.GetOutputPort(port), port)


def _add_meshcat(
    builder, scene_graph, meshcat, scenario, physics, pile, on_arm: bool, recording: bool, publish_period: float
):
    """The ``MeshcatVisualizer`` of the SceneGraph and, ``recording``, the ``PileRecorder``."""
    from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

    from .visualization.pile_recorder import PileRecorder

    params = MeshcatVisualizerParams()
    # While recording, the visualizer would keyframe every carrot at every publish;
    # it then publishes once a push and PileRecorder records only what moves.
    params.publish_period = scenario.push_cycle.period if recording and not on_arm else publish_period
    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    if recording:
        recorder = builder.AddNamedSystem(
            "pile_recorder", PileRecorder(meshcat, physics.layout, pile.X_WB, publish_period)
        )
        builder.Connect(pile.GetOutputPort("pile_state"), recorder.GetInputPort("pile_state"))
    return visualizer


def _add_inspector(
    builder, meshcat, scenario, task: ControlTask, physics, pile, cameras: _Cameras, controller, X_WB, recording: bool
):
    """The ``PileInspector``'s panels, fed by a ``ForesightPredictor`` (the model's
    prediction for the chosen push), and with the rendered camera its ``CameraPanel``."""
    from .visualization.inspector import CameraPanel, PileInspector

    predictor = _add_predictor(builder, task, physics, pile, cameras.image, controller)
    cycle, board = scenario.push_cycle, scenario.pile.board
    inspector = builder.AddNamedSystem(
        "pile_inspector",
        PileInspector(
            meshcat,
            task.lyapunov,
            board,
            cycle.period,
            0.25 * cycle.latch_delay,
            scenario.pile.count,
            scenario.pile.bar_width,
            recording=recording,
            X_WB=X_WB,
        ),
    )
    builder.Connect(cameras.image, inspector.GetInputPort("image"))
    builder.Connect(predictor.GetOutputPort("predicted_image"), inspector.GetInputPort("predicted_image"))
    for port in ("action", "lyapunov_value", "predicted_lyapunov_value"):
        builder.Connect(controller.GetOutputPort(port), inspector.GetInputPort(port))
    builder.Connect(pile.GetOutputPort("carrot_poses"), inspector.GetInputPort("carrot_poses"))
    if cameras.rendered is not None:
        info = cameras.rendered.info
        panel = builder.AddNamedSystem(
            "camera_panel", CameraPanel(meshcat, board, info.width(), info.height(), cycle.period, 0.0, X_WB)
        )
        builder.Connect(cameras.rendered.sensor.color_image_output_port(), panel.GetInputPort("color_image"))
    return inspector


def _add_predictor(builder, task: ControlTask, physics, pile, image, controller) -> ForesightPredictor:
    """The model's prediction of the chosen push from the image it was chosen on."""
    predictor = builder.AddNamedSystem(
        "foresight_predictor", ForesightPredictor(task.model, pile_state_size=physics.layout.size)
    )
    builder.Connect(image, predictor.GetInputPort("image"))
    builder.Connect(controller.GetOutputPort("action"), predictor.GetInputPort("action"))
    if task.model.requires_pile_state:
        builder.Connect(pile.GetOutputPort("pile_state"), predictor.GetInputPort("pile_state"))
    return predictor

"""Builder functions that wire the systems into diagrams."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.math import RigidTransform
from pydrake.systems.framework import Diagram, DiagramBuilder

from .task.lyapunov import LyapunovFunction
from .vision.marker_layout import MarkerLayout
from .pile.pymunk_engine import PilePhysics
from .scenario import ClosedLoopScenario
from .systems import ForesightPredictor, LyapunovGreedyController, PilePlant, PileRasterCamera, ScriptedPusher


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
    arm: object = None  # pile_drake.arm.station.ArmStation when scenario.arm
    rendered_camera: object = None  # pile_drake.arm.camera.RenderedCamera when scenario.camera == "rendered"


def build_closed_loop(
    scenario: ClosedLoopScenario,
    model=None,
    builder: DiagramBuilder | None = None,
    meshcat=None,
    recording: bool = False,
    publish_period: float = 0.05,
) -> ClosedLoop:
    """Pile plant <- pusher <- greedy controller <- camera <- pile plant.

    The pusher is the scripted bar, or with ``scenario.arm`` the iiwa station
    (:func:`~pile_drake.arm.station.add_arm_station`: the arm's MultibodyPlant shares the
    SceneGraph, the tool's actual pose drives the pile). The camera is the raster one, or
    with ``scenario.camera == "rendered"`` an ``RgbdSensor`` and ``RgbToPileImage``; the
    raster image is then still exported (``raster_image``) for comparison.

    The pile (shapes and settled initial state) is drawn from ``scenario.seed``. ``model``
    overrides ``scenario.model`` with any object that has the foresight interface. With
    ``meshcat``, a ``MeshcatVisualizer`` is attached to the SceneGraph (publishing every
    ``publish_period`` s) and a ``ForesightPredictor`` feeds a ``PileInspector`` that draws
    the images, the push rectangle and the Lyapunov curve; ``recording`` keys every push's
    panels to its time for a recorded replay."""
    scenario.validate()
    scenario.check_memory()
    physics, initial_state = scenario.make_pile()
    board = scenario.pile.board
    lyapunov = scenario.make_lyapunov()
    actions = scenario.make_actions()
    if model is None:
        model = scenario.make_model(physics)
    model, adaptation = scenario.make_adaptation(model)

    builder = builder or DiagramBuilder()
    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    rendered = scenario.camera == "rendered"
    if rendered:
        from .arm.camera import add_renderer

        light = scenario.rendered_camera  # before any perception geometry is registered
        add_renderer(scene_graph, light.light_intensity, light.light_color)
    arm = arm_pile = None
    X_WB = RigidTransform()
    if scenario.arm:
        from .arm.station import add_arm_station

        if scenario.plant == "multibody":  # the pieces in the arm's own plant, pushed by the tool
            from .arm.multibody_pile import ArmPile

            arm_pile = ArmPile(physics, initial_state)
        arm = add_arm_station(builder, scene_graph, scenario.push_cycle, scenario.arm_cycle, scenario.pile, actions,
                              before_finalize=arm_pile.add if arm_pile else None)
        X_WB = arm.X_WB
    # The simulated board carries the calibration markers a real one has (the rendered
    # camera can then be calibrated from its own frames).
    markers = MarkerLayout() if rendered else None
    if arm_pile is not None:
        from .systems.pile_plant import register_markers

        plant = arm_pile.finish(builder, arm.plant, scene_graph)
        if markers is not None:
            register_markers(scene_graph, markers, physics.params.board, X_WB)
    else:
        plant = builder.AddNamedSystem("pile_plant", PilePlant(
            physics, initial_state, scene_graph, X_WB=X_WB, register_pusher_geometry=arm is None,
            register_board_geometry=arm is None, marker_layout=markers))
    if arm is None:
        pusher = builder.AddNamedSystem("scripted_pusher",
                                        ScriptedPusher(scenario.push_cycle, scenario.pile, physics.home_pusher()))
        pusher_action, pusher_pose = pusher.GetInputPort("action"), pusher.GetOutputPort("pusher_pose")
    else:
        pusher = arm.executor
        pusher_action, pusher_pose = pusher.GetInputPort("action"), arm.pusher_pose.GetOutputPort("pose")
    camera = builder.AddNamedSystem("raster_camera", PileRasterCamera(physics.shapes, board, scenario.resolution))
    rendered_camera = None
    if rendered:
        from .arm.camera import add_rendered_camera

        rendered_camera = add_rendered_camera(builder, scene_graph, scenario.rendered_camera, X_WB, board,
                                              scenario.resolution, plant.carrot_height)
    image = (rendered_camera.to_image if rendered else camera).GetOutputPort("image")
    controller = builder.AddNamedSystem("controller", LyapunovGreedyController(
        model, lyapunov, actions, scenario.push_cycle.period, pile_state_size=physics.layout.size,
        action_mask=arm is not None, horizon=scenario.horizon, beam=scenario.beam, adaptation=adaptation))

    if arm_pile is None:  # (the multibody pile in the arm's plant is pushed by the tool itself)
        builder.Connect(pusher_pose, plant.GetInputPort("pusher_pose"))
        builder.Connect(plant.GetOutputPort("geometry_pose"), scene_graph.get_source_pose_port(plant.source_id))
    builder.Connect(plant.GetOutputPort("carrot_poses"), camera.GetInputPort("carrot_poses"))
    builder.Connect(image, controller.GetInputPort("image"))
    builder.Connect(controller.GetOutputPort("action"), pusher_action)
    if arm is not None:
        builder.Connect(arm.executor.GetOutputPort("allowed_actions"), controller.GetInputPort("allowed_actions"))
    if model.requires_pile_state:
        builder.Connect(plant.GetOutputPort("pile_state"), controller.GetInputPort("pile_state"))
    builder.ExportOutput(image, "image")
    if rendered:
        builder.ExportOutput(camera.GetOutputPort("image"), "raster_image")
        builder.ExportOutput(rendered_camera.sensor.color_image_output_port(), "color_image")
    if arm is not None:
        builder.ExportOutput(arm.monitor.GetOutputPort("metrics"), "arm_metrics")
        builder.ExportOutput(arm.executor.GetOutputPort("push_status"), "push_status")
    for system, port in (
        (plant, "carrot_poses"),
        (controller, "action"),
        (controller, "lyapunov_value"),
        (controller, "predicted_lyapunov_value"),
    ):
        builder.ExportOutput(system.GetOutputPort(port), port)
    visualizer = inspector = None
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

        from .visualization.inspector import CameraPanel, PileInspector
        from .visualization.pile_recorder import PileRecorder

        params = MeshcatVisualizerParams()
        # While recording, the visualizer would keyframe every carrot at every publish;
        # it then publishes once a push and PileRecorder records only what moves.
        params.publish_period = scenario.push_cycle.period if recording and arm is None else publish_period
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
        if recording:
            recorder = builder.AddNamedSystem("pile_recorder",
                                              PileRecorder(meshcat, physics.layout, plant.X_WB, publish_period))
            builder.Connect(plant.GetOutputPort("pile_state"), recorder.GetInputPort("pile_state"))
        predictor = builder.AddNamedSystem("foresight_predictor",
                                           ForesightPredictor(model, pile_state_size=physics.layout.size))
        builder.Connect(image, predictor.GetInputPort("image"))
        builder.Connect(controller.GetOutputPort("action"), predictor.GetInputPort("action"))
        if model.requires_pile_state:
            builder.Connect(plant.GetOutputPort("pile_state"), predictor.GetInputPort("pile_state"))
        inspector = builder.AddNamedSystem("pile_inspector", PileInspector(
            meshcat, lyapunov, board, scenario.push_cycle.period, 0.25 * scenario.push_cycle.latch_delay,
            scenario.pile.count, scenario.pile.bar_width, recording=recording, X_WB=X_WB))
        builder.Connect(image, inspector.GetInputPort("image"))
        builder.Connect(predictor.GetOutputPort("predicted_image"), inspector.GetInputPort("predicted_image"))
        builder.Connect(controller.GetOutputPort("action"), inspector.GetInputPort("action"))
        builder.Connect(controller.GetOutputPort("lyapunov_value"), inspector.GetInputPort("lyapunov_value"))
        builder.Connect(controller.GetOutputPort("predicted_lyapunov_value"), inspector.GetInputPort("predicted_lyapunov_value"))
        builder.Connect(plant.GetOutputPort("carrot_poses"), inspector.GetInputPort("carrot_poses"))
        if rendered_camera is not None:
            info = rendered_camera.info
            panel = builder.AddNamedSystem("camera_panel", CameraPanel(meshcat, board, info.width(), info.height(),
                                                                       scenario.push_cycle.period, 0.0, X_WB))
            builder.Connect(rendered_camera.sensor.color_image_output_port(), panel.GetInputPort("color_image"))
    diagram = builder.Build()
    diagram.set_name("closed_loop")
    return ClosedLoop(
        diagram, plant, pusher, camera, controller, scene_graph, physics, initial_state, lyapunov, actions, model,
        scenario, visualizer, inspector, arm, rendered_camera,
    )

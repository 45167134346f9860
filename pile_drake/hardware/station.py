"""The simulated station: the iiwa behind Drake's simulated driver, the pile its tool
pushes and, optionally, the rendered camera, as one Diagram with named ports.

One station, two sides, as the manipulation course's ``MakeHardwareStation(scenario,
meshcat, hardware=...)``: :func:`build_sim_station` is the simulated side, and
``pile-drake robot-sim`` (:func:`pile_drake.hardware.robot_sim.build_robot_sim`) puts
the LCM bridges a real iiwa driver and camera would speak around it. Its exported ports:

- input ``iiwa.position`` (7): the commanded joint positions (position mode);
- outputs ``iiwa.position_commanded``, ``iiwa.position_measured``,
  ``iiwa.velocity_estimated``, ``iiwa.torque_commanded``, ``iiwa.torque_measured``,
  ``iiwa.torque_external`` (7 each): the driver's status;
- output ``pile.carrot_poses`` (3n: x, y, theta in B): the true poses, for evaluation
  only;
- output ``camera.rgb_image`` (RGBA8): only with ``camera=True``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.manipulation import IiwaDriver, SimIiwaDriver
from pydrake.systems.framework import Diagram, DiagramBuilder

from .. import scenario_parts as parts
from ..arm.camera import add_camera_sensor
from ..arm.config import RenderedCameraSpec
from ..arm.station import add_arm_at_home, add_pusher_pose
from ..diagram_steps import add_pile_plant, add_scene_graph
from ..scenario import ClosedLoopScenario, RenderedCamera
from ..systems import PilePlant
from ..vision.marker_layout import MarkerLayout

IIWA_STATUS_PORTS = (
    "position_commanded",
    "position_measured",
    "velocity_estimated",
    "torque_commanded",
    "torque_measured",
    "torque_external",
)

# Stiffer than the driver's default gains: a real iiwa's joint position control tracks
# fast wrist motions closely; the defaults lag a 3 rad/s wrist turn by ~0.5 rad.
SIM_KP = [4000.0, 3000.0, 3000.0, 3000.0, 3000.0, 1500.0, 1500.0]


@dataclass
class SimStation:
    """The station's Diagram and handles to its parts (their contexts are found from a
    root context with ``GetMyContextFromRoot``, however deep the station is nested)."""

    diagram: Diagram
    plant: object  # the arm's MultibodyPlant
    pile: PilePlant
    driver: object  # SimIiwaDriver
    scenario: ClosedLoopScenario
    planner: object  # the ArmPushPlanner the arm starts at home by (its IK reaches poses on the board)
    q_home: np.ndarray
    X_WB: object
    camera: RenderedCameraSpec  # the rendered camera's pose and image (rendered only with camera=True)


def station_camera(scenario: ClosedLoopScenario) -> RenderedCameraSpec:
    """The rendered camera of ``scenario`` (its ``camera`` when that is a rendered one, else
    the default pose)."""
    return scenario.camera if isinstance(scenario.camera, RenderedCamera) else RenderedCameraSpec()


def build_sim_station(scenario: ClosedLoopScenario, directives=None, camera: bool = False) -> SimStation:
    """The simulated station of ``scenario`` (an arm scenario: its pile, arm cycle and
    camera; ``directives``: another arm scene). The arm starts at the push planner's home
    posture, and the driver holds it there until ``iiwa.position`` says otherwise.

    A chain of steps: the scene (SceneGraph, the arm at home), the driver, the pile the
    tool pushes, the exported ports, and, with ``camera``, the rendered camera."""
    builder = DiagramBuilder()
    spec = station_camera(scenario)
    # the renderer must exist before any perception geometry is registered
    scene_graph = add_scene_graph(builder, spec if camera else None)
    plant, scene, planner, control_plant = add_arm_at_home(
        builder, scene_graph, scenario.push_cycle, scenario.pusher.arm, scenario.pile, directives
    )
    driver = _add_driver(builder, plant, scene.arm, control_plant)
    pile = add_board_pile(builder, scene_graph, scenario, scene.X_WB)
    _push_pile_with_tool(builder, plant, pile)
    _export_iiwa_ports(builder, driver)
    builder.ExportOutput(pile.GetOutputPort("carrot_poses"), "pile.carrot_poses")
    if camera:
        _add_camera(builder, scene_graph, spec, scene.X_WB)
    diagram = builder.Build()
    diagram.set_name("sim_station")
    return SimStation(diagram, plant, pile, driver, scenario, planner, planner.q_home, scene.X_WB, spec)


def add_board_pile(builder, scene_graph, scenario: ClosedLoopScenario, X_WB) -> PilePlant:
    """The pile of ``scenario`` on the arm's board, with the calibration markers a real
    board carries (the station's, and the camera thread's copy of it); the caller connects
    ``pusher_pose``."""
    physics, initial_state = parts.make_pile(scenario)
    return add_pile_plant(builder, scene_graph, physics, initial_state, X_WB, on_arm=True, markers=MarkerLayout())


def _add_driver(builder, plant, arm, control_plant):
    """Drake's simulated iiwa driver in position mode on the arm of ``plant``, with the
    stiffer :data:`SIM_KP` gains."""
    return SimIiwaDriver.AddToBuilder(
        builder, plant, arm, IiwaDriver(control_mode="position_only", desired_kp_gains=SIM_KP), control_plant
    )


def _push_pile_with_tool(builder, plant, pile: PilePlant) -> None:
    """The pile is pushed by the tool's actual pose (where the arm is, not where it was told to be)."""
    pusher = add_pusher_pose(builder, plant)
    builder.Connect(pusher.GetOutputPort("pose"), pile.GetInputPort("pusher_pose"))


def _export_iiwa_ports(builder, driver) -> None:
    """``iiwa.position`` in and the driver's status out, under the ``iiwa.`` names."""
    builder.ExportInput(driver.GetInputPort("position"), "iiwa.position")
    for port in IIWA_STATUS_PORTS:
        builder.ExportOutput(driver.GetOutputPort(port), f"iiwa.{port}")


def _add_camera(builder, scene_graph, spec: RenderedCameraSpec, X_WB) -> None:
    """The rendered camera's colour image as ``camera.rgb_image``."""
    sensor, _, _ = add_camera_sensor(builder, scene_graph, spec, X_WB)
    builder.ExportOutput(sensor.color_image_output_port(), "camera.rgb_image")

"""The simulated robot: what ``pile-drake robot-sim`` runs in its own process.

It plays the hardware behind LCM, and nothing else: the iiwa behind Drake's driver
messages (``IiwaCommandReceiver`` → ``SimIiwaDriver`` → ``IiwaStatusSender``, status at
200 Hz), the pile pushed by the tool's actual pose, an RGB camera whose images go out as
``lcmt_image_array`` (zlib), and, for evaluation only, the carrots' true poses as
``lcmt_scope``. The board carries the four calibration markers, so the controller
calibrates this camera from its own image as it would a real one.
"""

from __future__ import annotations

from dataclasses import dataclass

from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_image_array
from pydrake.geometry import SceneGraph
from pydrake.manipulation import (
    IiwaCommandReceiver,
    IiwaControlMode,
    IiwaDriver,
    IiwaStatusSender,
    SimIiwaDriver,
    kIiwaArmNumJoints,
    kIiwaLcmStatusPeriod,
)
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmScopeSystem, LcmSubscriberSystem
from pydrake.systems.sensors import ImageToLcmImageArrayT, PixelType

from ..arm.camera import add_camera_sensor, add_renderer
from ..arm.config import RenderedCameraSpec
from ..arm.station import add_arm_plant, add_pusher_pose, make_push_planner
from ..vision.marker_layout import MarkerLayout
from ..scenario import ClosedLoopScenario, arm_scenario
from ..systems import PilePlant
from .config import LcmChannels, RobotSimRates
from .message_gate import LcmMessageGate
from .messages import check_command

_STATUS_PORTS = ("position_commanded", "position_measured", "velocity_estimated", "torque_commanded",
                 "torque_measured", "torque_external")


SIM_KP = [4000.0, 3000.0, 3000.0, 3000.0, 3000.0, 1500.0, 1500.0]


def robot_sim_camera() -> RenderedCameraSpec:
    """The simulated robot's camera: 640 x 480, oblique from above the board's far edge
    (about 60 degrees down, looking back at the robot), the board and all four markers in
    view with the arm at home; the far edge at the top of the image."""
    return RenderedCameraSpec(eye=[0.0, 0.45, 0.85], fov_y=0.8, width=640, height=480)


def robot_sim_scenario(seed: int = 0, carrots: int = 100) -> ClosedLoopScenario:
    """The arm scenario the simulated robot plays: ``seed`` and ``carrots`` of the pile,
    its camera :func:`robot_sim_camera`."""
    base = ClosedLoopScenario(seed=seed)
    base.pile.count = carrots
    return arm_scenario(base).replace(rendered_camera=robot_sim_camera())


@dataclass
class RobotSim:
    """The simulated robot's diagram and handles to its parts."""

    diagram: Diagram
    plant: object  # the arm's MultibodyPlant
    pile: PilePlant
    driver: object
    command_gate: LcmMessageGate
    scenario: ClosedLoopScenario
    q_home: object
    X_WB: object


def build_robot_sim(scenario: ClosedLoopScenario, lcm, channels: LcmChannels = LcmChannels(),
                    rates: RobotSimRates = RobotSimRates(), directives=None) -> RobotSim:
    """The simulated robot of ``scenario`` (its pile, arm cycle and ``rendered_camera``),
    talking over ``lcm`` (a ``DrakeLcm``) on ``channels``. The arm starts at the push
    planner's home posture; until a command arrives, the driver holds it there."""
    scenario.validate()
    channels.validate()
    rates.validate()
    builder = DiagramBuilder()
    bus = builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    spec = scenario.rendered_camera
    add_renderer(scene_graph, spec.light_intensity, spec.light_color)  # before any perception geometry
    plant, scene = add_arm_plant(builder, scene_graph, scenario.arm_cycle, scenario.pile, directives)
    planner, control_plant = make_push_planner(scene.X_WB, scenario.push_cycle, scenario.arm_cycle, scenario.pile)
    plant.SetDefaultPositions(scene.arm, planner.q_home)

    # Stiffer than the driver's default gains: a real iiwa's joint position control tracks
    # fast wrist motions closely; the defaults lag a 3 rad/s wrist turn by ~0.5 rad.
    driver = SimIiwaDriver.AddToBuilder(builder, plant, scene.arm, IiwaDriver(
        control_mode="position_only", desired_kp_gains=SIM_KP), control_plant)
    command_sub = builder.AddNamedSystem("command_subscriber",
                                         LcmSubscriberSystem.Make(channels.command, lcmt_iiwa_command, bus))
    command_gate = builder.AddNamedSystem("command_gate", LcmMessageGate(
        lcmt_iiwa_command, lambda m: check_command(m, kIiwaArmNumJoints), f"a message on {channels.command}"))
    receiver = builder.AddNamedSystem("iiwa_command_receiver",
                                      IiwaCommandReceiver(kIiwaArmNumJoints, IiwaControlMode.kPositionOnly))
    builder.Connect(command_sub.get_output_port(), command_gate.GetInputPort("message"))
    builder.Connect(command_gate.GetOutputPort("message"), receiver.get_message_input_port())
    builder.Connect(driver.GetOutputPort("position_measured"), receiver.get_position_measured_input_port())
    builder.Connect(receiver.get_commanded_position_output_port(), driver.GetInputPort("position"))
    status = builder.AddNamedSystem("iiwa_status_sender", IiwaStatusSender(kIiwaArmNumJoints))
    for port in _STATUS_PORTS:
        builder.Connect(driver.GetOutputPort(port), status.GetInputPort(port))
    status_pub = builder.AddNamedSystem("status_publisher", LcmPublisherSystem.Make(
        channels.status, lcmt_iiwa_status, bus, publish_period=kIiwaLcmStatusPeriod, use_cpp_serializer=True))
    builder.Connect(status.get_output_port(), status_pub.get_input_port())

    physics, initial_state = scenario.make_pile()
    pile = builder.AddNamedSystem("pile_plant", PilePlant(
        physics, initial_state, scene_graph, X_WB=scene.X_WB, register_pusher_geometry=False,
        register_board_geometry=False, marker_layout=MarkerLayout()))
    pusher = add_pusher_pose(builder, plant)
    builder.Connect(pusher.GetOutputPort("pose"), pile.GetInputPort("pusher_pose"))
    builder.Connect(pile.GetOutputPort("geometry_pose"), scene_graph.get_source_pose_port(pile.source_id))

    sensor, _, _ = add_camera_sensor(builder, scene_graph, spec, scene.X_WB)
    to_lcm = builder.AddNamedSystem("camera_to_lcm", ImageToLcmImageArrayT(do_compress=True))
    color = to_lcm.DeclareImageInputPort[PixelType.kRgba8U]("color")
    builder.Connect(sensor.color_image_output_port(), color)
    camera_pub = builder.AddNamedSystem("camera_publisher", LcmPublisherSystem.Make(
        channels.camera, lcmt_image_array, bus, publish_period=rates.camera_period, use_cpp_serializer=True))
    builder.Connect(to_lcm.image_array_t_msg_output_port(), camera_pub.get_input_port())
    LcmScopeSystem.AddToBuilder(builder, lcm, pile.GetOutputPort("carrot_poses"), channels.truth, rates.truth_period)
    diagram = builder.Build()
    diagram.set_name("robot_sim")
    return RobotSim(diagram, plant, pile, driver, command_gate, scenario, planner.q_home, scene.X_WB)

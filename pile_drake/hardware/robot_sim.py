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
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmScopeSystem
from pydrake.systems.sensors import ImageToLcmImageArrayT, PixelType

from .. import scenario_parts as parts
from ..arm.camera import add_camera_sensor
from ..arm.config import RenderedCameraSpec
from ..arm.station import add_arm_at_home, add_pusher_pose
from ..diagram_steps import add_pile_plant, add_scene_graph
from ..pile.params import PileParams
from ..scenario import ClosedLoopScenario, RenderedCamera, arm_scenario
from ..systems import PilePlant
from ..vision.marker_layout import MarkerLayout
from .config import LcmChannels, RobotSimRates
from .message_gate import LcmMessageGate, add_gated_subscriber
from .messages import check_command

_STATUS_PORTS = (
    "position_commanded",
    "position_measured",
    "velocity_estimated",
    "torque_commanded",
    "torque_measured",
    "torque_external",
)


SIM_KP = [4000.0, 3000.0, 3000.0, 3000.0, 3000.0, 1500.0, 1500.0]


def robot_sim_camera() -> RenderedCameraSpec:
    """The simulated robot's camera: 640 x 480, oblique from above the board's far edge
    (about 60 degrees down, looking back at the robot), the board and all four markers in
    view with the arm at home; the far edge at the top of the image."""
    return RenderedCameraSpec(eye=[0.0, 0.45, 0.85], fov_y=0.8, width=640, height=480)


def robot_sim_scenario(seed: int = 0, carrots: int = 100) -> ClosedLoopScenario:
    """The arm scenario the simulated robot plays: ``seed`` and ``carrots`` of the pile,
    its camera :func:`robot_sim_camera`."""
    base = ClosedLoopScenario(seed=seed, pile=PileParams(count=carrots))
    return arm_scenario(base).replace(camera=RenderedCamera.of(robot_sim_camera()))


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


def build_robot_sim(
    scenario: ClosedLoopScenario,
    lcm,
    channels: LcmChannels = LcmChannels(),
    rates: RobotSimRates = RobotSimRates(),
    directives=None,
) -> RobotSim:
    """The simulated robot of ``scenario`` (its pile, arm cycle and rendered ``camera``),
    talking over ``lcm`` (a ``DrakeLcm``) on ``channels``. The arm starts at the push
    planner's home posture; until a command arrives, the driver holds it there.

    A chain of steps: the arm at home with its driver, the command input, the status
    output, the pile the tool pushes, the camera output and the true poses."""
    channels.validate()
    rates.validate()
    builder = DiagramBuilder()
    bus = builder.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    camera = scenario.camera if isinstance(scenario.camera, RenderedCamera) else RenderedCameraSpec()
    scene_graph = add_scene_graph(builder, camera)
    plant, scene, planner, control_plant = add_arm_at_home(
        builder, scene_graph, scenario.push_cycle, scenario.pusher.arm, scenario.pile, directives
    )
    driver = _add_driver(builder, plant, scene.arm, control_plant)
    command_gate = _add_command_input(builder, channels, bus, driver)
    _add_status_output(builder, channels, bus, driver)
    pile = _add_pile(builder, scene_graph, scenario, plant, scene.X_WB)
    _add_camera_output(builder, scene_graph, camera, scene.X_WB, channels, bus, rates)
    LcmScopeSystem.AddToBuilder(builder, lcm, pile.GetOutputPort("carrot_poses"), channels.truth, rates.truth_period)
    diagram = builder.Build()
    diagram.set_name("robot_sim")
    return RobotSim(diagram, plant, pile, driver, command_gate, scenario, planner.q_home, scene.X_WB)


def _add_driver(builder, plant, arm, control_plant):
    """Drake's simulated iiwa driver in position mode on the arm of ``plant``."""
    # Stiffer than the driver's default gains: a real iiwa's joint position control tracks
    # fast wrist motions closely; the defaults lag a 3 rad/s wrist turn by ~0.5 rad.
    return SimIiwaDriver.AddToBuilder(
        builder, plant, arm, IiwaDriver(control_mode="position_only", desired_kp_gains=SIM_KP), control_plant
    )


def _add_command_input(builder, channels: LcmChannels, bus, driver) -> LcmMessageGate:
    """``IIWA_COMMAND`` through its gate into Drake's ``IiwaCommandReceiver``, whose commanded
    position the driver tracks (the measured one until a command has passed)."""
    _, gate = add_gated_subscriber(
        builder, "command", channels.command, lcmt_iiwa_command, bus, lambda m: check_command(m, kIiwaArmNumJoints)
    )
    receiver = builder.AddNamedSystem(
        "iiwa_command_receiver", IiwaCommandReceiver(kIiwaArmNumJoints, IiwaControlMode.kPositionOnly)
    )
    builder.Connect(gate.GetOutputPort("message"), receiver.get_message_input_port())
    builder.Connect(driver.GetOutputPort("position_measured"), receiver.get_position_measured_input_port())
    builder.Connect(receiver.get_commanded_position_output_port(), driver.GetInputPort("position"))
    return gate


def _add_status_output(builder, channels: LcmChannels, bus, driver) -> None:
    """The driver's measurements as ``IIWA_STATUS``, at the real driver's 200 Hz."""
    status = builder.AddNamedSystem("iiwa_status_sender", IiwaStatusSender(kIiwaArmNumJoints))
    for port in _STATUS_PORTS:
        builder.Connect(driver.GetOutputPort(port), status.GetInputPort(port))
    publisher = builder.AddNamedSystem(
        "status_publisher",
        LcmPublisherSystem.Make(
            channels.status, lcmt_iiwa_status, bus, publish_period=kIiwaLcmStatusPeriod, use_cpp_serializer=True
        ),
    )
    builder.Connect(status.get_output_port(), publisher.get_input_port())


def _add_pile(builder, scene_graph, scenario: ClosedLoopScenario, plant, X_WB) -> PilePlant:
    """The pile on the arm's board, with the calibration markers a real board carries,
    pushed by the tool's actual pose."""
    physics, initial_state = parts.make_pile(scenario)
    pile = add_pile_plant(builder, scene_graph, physics, initial_state, X_WB, on_arm=True, markers=MarkerLayout())
    pusher = add_pusher_pose(builder, plant)
    builder.Connect(pusher.GetOutputPort("pose"), pile.GetInputPort("pusher_pose"))
    return pile


def _add_camera_output(
    builder, scene_graph, spec: RenderedCameraSpec, X_WB, channels: LcmChannels, bus, rates: RobotSimRates
) -> None:
    """The rendered camera's colour images, compressed, as ``lcmt_image_array`` every
    ``rates.camera_period`` s."""
    sensor, _, _ = add_camera_sensor(builder, scene_graph, spec, X_WB)
    to_lcm = builder.AddNamedSystem("camera_to_lcm", ImageToLcmImageArrayT(do_compress=True))
    color = to_lcm.DeclareImageInputPort[PixelType.kRgba8U]("color")
    builder.Connect(sensor.color_image_output_port(), color)
    publisher = builder.AddNamedSystem(
        "camera_publisher",
        LcmPublisherSystem.Make(
            channels.camera, lcmt_image_array, bus, publish_period=rates.camera_period, use_cpp_serializer=True
        ),
    )
    builder.Connect(to_lcm.image_array_t_msg_output_port(), publisher.get_input_port())

"""The controller's diagram against hardware: everything in and out over LCM.

::

    IIWA_STATUS ─► LcmSubscriberSystem ─► LcmMessageGate ─► IiwaStatusReceiver ──position_measured──┐
    PILE_CAMERA ─► LcmSubscriberSystem ─► LcmMessageGate ─► LcmImageArrayToImages                    │
                                                              └► RgbToPileImage (calibrated) ─image─► LyapunovGreedyController
                                                                                                     │ action (on request)
    IIWA_COMMAND ◄─ LcmPublisherSystem ◄─ IiwaCommandSender ◄─ JointCommandSafety ◄─ HardwarePushSequencer

The diagram's clock is the robot's: :mod:`pile_drake.loops.hardware_loop` advances it to
each status's time and publishes the command that answers it.
"""

from __future__ import annotations

from dataclasses import dataclass

from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_image_array
from pydrake.manipulation import (
    IiwaCommandSender,
    IiwaControlMode,
    IiwaStatusReceiver,
    kIiwaArmNumJoints,
    kIiwaLcmStatusPeriod,
)
from pydrake.systems.framework import Diagram, DiagramBuilder, TriggerType
from pydrake.systems.lcm import LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.sensors import LcmImageArrayToImages

from ..arm.push_planner import ArmPushPlanner
from ..arm.scene import board_pose
from ..arm.station import make_push_planner
from .joint_limits import JointLimits
from ..vision.calibration import BoardCalibration
from ..scenario import ClosedLoopScenario
from ..systems import LyapunovGreedyController, RgbToPileImage
from .command_safety import JointCommandSafety
from .config import HardwareSafety, LcmChannels
from .message_gate import LcmMessageGate
from .messages import check_image_array, check_status, image_fingerprint
from .push_sequencer import HardwarePushSequencer


@dataclass
class HardwareController:
    """The diagram and handles to its parts."""

    diagram: Diagram
    status_subscriber: LcmSubscriberSystem
    status_gate: LcmMessageGate
    status_receiver: IiwaStatusReceiver
    image_gate: LcmMessageGate
    pile_image: RgbToPileImage
    controller: LyapunovGreedyController
    sequencer: HardwarePushSequencer
    safety: JointCommandSafety
    command_publisher: LcmPublisherSystem
    planner: ArmPushPlanner
    scenario: ClosedLoopScenario
    calibration: BoardCalibration
    model: object
    lyapunov: object
    actions: object


def joint_limits(planner: ArmPushPlanner, safety: HardwareSafety) -> JointLimits:
    """The limits every command is checked against: the arm model's, with the margins of
    ``safety``."""
    return JointLimits(planner.q_lower, planner.q_upper, planner.v_limit, safety.joint_margin,
                       safety.velocity_fraction, safety.max_deviation)


def build_hardware_controller(scenario: ClosedLoopScenario, calibration: BoardCalibration, lcm,
                              channels: LcmChannels = LcmChannels(), safety: HardwareSafety = HardwareSafety(),
                              model=None, directives=None) -> HardwareController:
    """The controller of ``scenario`` (its model, target, action grid, push cycle and arm
    cycle) for a robot and a camera reached through ``lcm`` (a ``DrakeLcm``), the camera
    calibrated by ``calibration``. The board's pose for the arm is the scene's
    (``directives``, default the shipped arm station)."""
    scenario.validate()
    channels.validate()
    safety.validate()
    board = scenario.pile.board
    if abs(calibration.board_side - board.side) > 1e-9:
        raise ValueError(f"the calibration is for a {calibration.board_side} m board, the scenario's is {board.side} m")
    lyapunov = scenario.make_lyapunov()
    actions = scenario.make_actions()
    if model is None:
        if scenario.model == "oracle":
            raise ValueError("the oracle needs the true pile state; against hardware the model must work from images")
        model = scenario.make_model(None)
    if model.requires_pile_state:
        raise ValueError(f"model {model.name!r} needs the true pile state; against hardware only image models run")
    model, adaptation = scenario.make_adaptation(model)
    planner, _ = make_push_planner(board_pose(directives), scenario.push_cycle, scenario.arm_cycle, scenario.pile)

    builder = DiagramBuilder()
    status_sub = builder.AddNamedSystem("status_subscriber",
                                        LcmSubscriberSystem.Make(channels.status, lcmt_iiwa_status, lcm))
    status_gate = builder.AddNamedSystem("status_gate", LcmMessageGate(
        lcmt_iiwa_status, lambda m: check_status(m, kIiwaArmNumJoints), f"a message on {channels.status}"))
    status_rx = builder.AddNamedSystem("iiwa_status_receiver", IiwaStatusReceiver(kIiwaArmNumJoints))
    builder.Connect(status_sub.get_output_port(), status_gate.GetInputPort("message"))
    builder.Connect(status_gate.GetOutputPort("message"), status_rx.get_input_port())

    width, height = calibration.image_size
    image_sub = builder.AddNamedSystem("camera_subscriber",
                                       LcmSubscriberSystem.Make(channels.camera, lcmt_image_array, lcm))
    image_gate = builder.AddNamedSystem("camera_gate", LcmMessageGate(
        lcmt_image_array, lambda m: check_image_array(m, width, height), f"a message on {channels.camera}",
        fingerprint=image_fingerprint))
    to_images = builder.AddNamedSystem("camera_images", LcmImageArrayToImages())
    pile_image = builder.AddNamedSystem("rgb_to_pile_image", RgbToPileImage.from_calibration(calibration,
                                                                                              scenario.resolution))
    builder.Connect(image_sub.get_output_port(), image_gate.GetInputPort("message"))
    builder.Connect(image_gate.GetOutputPort("message"), to_images.image_array_t_input_port())
    builder.Connect(to_images.color_image_output_port(), pile_image.GetInputPort("color_image"))

    controller = builder.AddNamedSystem("controller", LyapunovGreedyController(
        model, lyapunov, actions, None, action_mask=True, horizon=scenario.horizon, beam=scenario.beam,
        adaptation=adaptation))
    sequencer = builder.AddNamedSystem("push_sequencer", HardwarePushSequencer(
        planner, actions, scenario.pushes, kIiwaLcmStatusPeriod))
    guard = builder.AddNamedSystem("command_safety", JointCommandSafety(joint_limits(planner, safety),
                                                                        kIiwaLcmStatusPeriod))
    sender = builder.AddNamedSystem("iiwa_command_sender", IiwaCommandSender(kIiwaArmNumJoints, IiwaControlMode.kPositionOnly))
    publisher = builder.AddNamedSystem("command_publisher", LcmPublisherSystem.Make(
        channels.command, lcmt_iiwa_command, lcm, use_cpp_serializer=True, publish_triggers={TriggerType.kForced}))

    builder.Connect(pile_image.GetOutputPort("image"), controller.GetInputPort("image"))
    builder.Connect(sequencer.GetOutputPort("decision_request"), controller.GetInputPort("decision_request"))
    builder.Connect(sequencer.GetOutputPort("allowed_actions"), controller.GetInputPort("allowed_actions"))
    builder.Connect(controller.GetOutputPort("action"), sequencer.GetInputPort("action"))
    builder.Connect(controller.GetOutputPort("decision_count"), sequencer.GetInputPort("decision_count"))
    builder.Connect(status_rx.get_position_measured_output_port(), sequencer.GetInputPort("position_measured"))
    builder.Connect(status_rx.get_time_measured_output_port(), sequencer.GetInputPort("status_time"))
    builder.Connect(status_gate.GetOutputPort("gate_status"), sequencer.GetInputPort("status_gate"))
    builder.Connect(image_gate.GetOutputPort("gate_status"), sequencer.GetInputPort("image_gate"))
    builder.Connect(sequencer.GetOutputPort("position_desired"), guard.GetInputPort("position_desired"))
    builder.Connect(status_rx.get_position_measured_output_port(), guard.GetInputPort("position_measured"))
    builder.Connect(status_gate.GetOutputPort("gate_status"), guard.GetInputPort("status_gate"))
    builder.Connect(guard.GetOutputPort("position_command"), sender.get_position_input_port())
    builder.Connect(sender.get_output_port(), publisher.get_input_port())
    builder.ExportOutput(pile_image.GetOutputPort("image"), "image")
    diagram = builder.Build()
    diagram.set_name("hardware_controller")
    return HardwareController(diagram, status_sub, status_gate, status_rx, image_gate, pile_image, controller,
                              sequencer, guard, publisher, planner, scenario, calibration, model, lyapunov, actions)

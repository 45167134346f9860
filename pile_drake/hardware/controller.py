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

from .. import scenario_parts as parts
from ..arm.push_planner import ArmPushPlanner
from ..arm.scene import board_pose
from ..arm.station import make_push_planner
from ..diagram_steps import ControlTask, add_controller
from ..scenario import ClosedLoopScenario
from ..systems import LyapunovGreedyController, RgbToPileImage
from ..vision.calibration import BoardCalibration
from .command_safety import JointCommandSafety
from .config import HardwareSafety, LcmChannels
from .joint_limits import JointLimits
from .message_gate import LcmMessageGate, add_gated_subscriber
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
    return JointLimits(
        planner.q_lower,
        planner.q_upper,
        planner.v_limit,
        safety.joint_margin,
        safety.velocity_fraction,
        safety.max_deviation,
    )


def build_hardware_controller(
    scenario: ClosedLoopScenario,
    calibration: BoardCalibration,
    lcm,
    channels: LcmChannels = LcmChannels(),
    safety: HardwareSafety = HardwareSafety(),
    model=None,
    directives=None,
) -> HardwareController:
    """The controller of ``scenario`` (its model, target, action grid, push cycle and arm
    cycle) for a robot and a camera reached through ``lcm`` (a ``DrakeLcm``), the camera
    calibrated by ``calibration``. The board's pose for the arm is the scene's
    (``directives``, default the shipped arm station).

    A chain of steps: the status input, the camera input, the controller (deciding on
    request), the push sequencer and the command output through the safety layer."""
    task = _prepare(scenario, calibration, channels, safety, model)
    planner, _ = make_push_planner(board_pose(directives), scenario.push_cycle, scenario.pusher.arm, scenario.pile)
    builder = DiagramBuilder()
    status = _add_status_input(builder, channels, lcm)
    image_gate, pile_image = _add_camera_input(builder, channels, lcm, calibration, scenario.resolution)
    controller = add_controller(builder, scenario, task, None, action_mask=True)
    builder.Connect(pile_image.GetOutputPort("image"), controller.GetInputPort("image"))
    sequencer = _add_sequencer(builder, scenario, planner, task.actions, controller, status, image_gate)
    guard, publisher = _add_command_output(builder, channels, lcm, joint_limits(planner, safety), sequencer, status)
    builder.ExportOutput(pile_image.GetOutputPort("image"), "image")
    diagram = builder.Build()
    diagram.set_name("hardware_controller")
    return HardwareController(
        diagram,
        status.subscriber,
        status.gate,
        status.receiver,
        image_gate,
        pile_image,
        controller,
        sequencer,
        guard,
        publisher,
        planner,
        scenario,
        calibration,
        task.model,
        task.lyapunov,
        task.actions,
    )


@dataclass
class _StatusInput:
    """The robot's status, gated and received."""

    subscriber: LcmSubscriberSystem
    gate: LcmMessageGate
    receiver: IiwaStatusReceiver


def _prepare(scenario, calibration, channels, safety, model) -> ControlTask:
    """The checked settings and what the controller decides with. Only a model that works
    from images runs against hardware: no true pile state comes over the wire."""
    channels.validate()
    safety.validate()
    board = scenario.pile.board
    if abs(calibration.board_side - board.side) > 1e-9:
        raise ValueError(f"the calibration is for a {calibration.board_side} m board, the scenario's is {board.side} m")
    lyapunov = parts.make_lyapunov(scenario)
    actions = parts.make_actions(scenario)
    if model is None:
        if scenario.model == "oracle":
            raise ValueError("the oracle needs the true pile state; against hardware the model must work from images")
        model = parts.make_model(scenario, None)
    if model.requires_pile_state:
        raise ValueError(f"model {model.name!r} needs the true pile state; against hardware only image models run")
    model, adaptation = parts.make_adaptation(scenario, model)
    return ControlTask(lyapunov, actions, model, adaptation)


def _add_status_input(builder, channels: LcmChannels, lcm) -> _StatusInput:
    """``IIWA_STATUS`` through its gate into Drake's ``IiwaStatusReceiver``."""
    subscriber, gate = add_gated_subscriber(
        builder, "status", channels.status, lcmt_iiwa_status, lcm, lambda m: check_status(m, kIiwaArmNumJoints)
    )
    receiver = builder.AddNamedSystem("iiwa_status_receiver", IiwaStatusReceiver(kIiwaArmNumJoints))
    builder.Connect(gate.GetOutputPort("message"), receiver.get_input_port())
    return _StatusInput(subscriber, gate, receiver)


def _add_camera_input(builder, channels: LcmChannels, lcm, calibration: BoardCalibration, resolution: int):
    """The camera's images through their gate (only images of the calibrated size pass; a
    new image is one whose fingerprint changed) to the calibrated ``RgbToPileImage``.
    Returns the gate and the pile image."""
    width, height = calibration.image_size
    _, gate = add_gated_subscriber(
        builder,
        "camera",
        channels.camera,
        lcmt_image_array,
        lcm,
        lambda m: check_image_array(m, width, height),
        fingerprint=image_fingerprint,
    )
    to_images = builder.AddNamedSystem("camera_images", LcmImageArrayToImages())
    pile_image = builder.AddNamedSystem("rgb_to_pile_image", RgbToPileImage.from_calibration(calibration, resolution))
    builder.Connect(gate.GetOutputPort("message"), to_images.image_array_t_input_port())
    builder.Connect(to_images.color_image_output_port(), pile_image.GetInputPort("color_image"))
    return gate, pile_image


def _add_sequencer(
    builder, scenario, planner, actions, controller, status: _StatusInput, image_gate
) -> HardwarePushSequencer:
    """The push sequencer, paced by what it measures: it asks the controller for a decision
    (only among the pushes the arm can reach) and plays the chosen push."""
    sequencer = builder.AddNamedSystem(
        "push_sequencer", HardwarePushSequencer(planner, actions, scenario.pushes, kIiwaLcmStatusPeriod)
    )
    builder.Connect(sequencer.GetOutputPort("decision_request"), controller.GetInputPort("decision_request"))
    builder.Connect(sequencer.GetOutputPort("allowed_actions"), controller.GetInputPort("allowed_actions"))
    builder.Connect(controller.GetOutputPort("action"), sequencer.GetInputPort("action"))
    builder.Connect(controller.GetOutputPort("decision_count"), sequencer.GetInputPort("decision_count"))
    builder.Connect(status.receiver.get_position_measured_output_port(), sequencer.GetInputPort("position_measured"))
    builder.Connect(status.receiver.get_time_measured_output_port(), sequencer.GetInputPort("status_time"))
    builder.Connect(status.gate.GetOutputPort("gate_status"), sequencer.GetInputPort("status_gate"))
    builder.Connect(image_gate.GetOutputPort("gate_status"), sequencer.GetInputPort("image_gate"))
    return sequencer


def _add_command_output(
    builder, channels: LcmChannels, lcm, limits: JointLimits, sequencer, status: _StatusInput
) -> tuple[JointCommandSafety, LcmPublisherSystem]:
    """The sequencer's positions through the safety layer (checked against ``limits`` and
    the measured position) to ``IIWA_COMMAND``, published only when the loop forces it (once
    per status it answers). Returns the safety layer and the publisher."""
    guard = builder.AddNamedSystem("command_safety", JointCommandSafety(limits, kIiwaLcmStatusPeriod))
    sender = builder.AddNamedSystem(
        "iiwa_command_sender", IiwaCommandSender(kIiwaArmNumJoints, IiwaControlMode.kPositionOnly)
    )
    publisher = builder.AddNamedSystem(
        "command_publisher",
        LcmPublisherSystem.Make(
            channels.command, lcmt_iiwa_command, lcm, use_cpp_serializer=True, publish_triggers={TriggerType.kForced}
        ),
    )
    builder.Connect(sequencer.GetOutputPort("position_desired"), guard.GetInputPort("position_desired"))
    builder.Connect(status.receiver.get_position_measured_output_port(), guard.GetInputPort("position_measured"))
    builder.Connect(status.gate.GetOutputPort("gate_status"), guard.GetInputPort("status_gate"))
    builder.Connect(guard.GetOutputPort("position_command"), sender.get_position_input_port())
    builder.Connect(sender.get_output_port(), publisher.get_input_port())
    return guard, publisher

"""What the controller drives a robot over LCM with: the pieces, checked and built once.

::

    IIWA_STATUS ─┐                    ┌──────────── CommandStream (its own thread, 200 Hz) ───────────┐
    PILE_CAMERA ─┼─► decode in gate ──┤ newest status ─► trajectory or hold ─► SafetyLayer ─► IIWA_COMMAND
    PILE_TRUTH  ─┘                    └──────▲───────────────────────────────────────────────────────┘
                                             │ play(trajectory starting where the arm is held)
    newest image ─► calibrated pile image ─► DecisionPolicy ─► ArmPushPlanner ─► SafetyLayer.check_trajectory

The decisions and the planning run in the main thread (:mod:`pile_drake.loops.hardware_loop`);
the command stream (:mod:`pile_drake.hardware.command_stream`) answers every status from
its own thread whatever they are doing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.manipulation import kIiwaLcmStatusPeriod

from .. import scenario_parts as parts
from ..arm.push_planner import ArmPushPlanner
from ..arm.scene import board_pose
from ..arm.station import make_push_planner
from ..control.decision import DecisionPolicy
from ..scenario import ClosedLoopScenario
from ..vision.calibration import BoardCalibration
from ..vision.pile_perception import DEFAULT_MAX_MASS_CHANGE, pile_image_converter
from .config import HardwareSafety
from .joint_limits import JointLimits
from .safety_layer import SafetyLayer, ToolWorkspace


@dataclass
class HardwareController:
    """The controller's pieces: the calibrated pile image, the decision, the push planner,
    the safety layer, and what the result reports with."""

    scenario: ClosedLoopScenario
    calibration: BoardCalibration
    pile_image: object  # (H, W, 3) uint8 RGB -> (N, N) pile image
    policy: DecisionPolicy
    planner: ArmPushPlanner
    layer: SafetyLayer
    safety: HardwareSafety
    model: object
    lyapunov: object
    actions: np.ndarray


def safety_layer(planner: ArmPushPlanner, safety: HardwareSafety, bar_width: float) -> SafetyLayer:
    """The layer every command is checked against: the arm model's joint limits with the
    margins and bounds of ``safety``, over the driver's status period, and the tool's
    workspace box on the planner's board."""
    limits = JointLimits(
        planner.q_lower,
        planner.q_upper,
        planner.v_limit,
        margin=safety.joint_margin,
        velocity_fraction=safety.velocity_fraction,
        max_deviation=safety.max_deviation,
        acceleration=safety.acceleration_limit,
        period=kIiwaLcmStatusPeriod,
    )
    workspace = ToolWorkspace(
        planner.plant, planner.P, planner.X_WB, bar_width, safety.workspace_lower, safety.workspace_upper
    )
    return SafetyLayer(limits, workspace)


def build_hardware_controller(
    scenario: ClosedLoopScenario,
    calibration: BoardCalibration,
    safety: HardwareSafety = HardwareSafety(),
    model=None,
    directives=None,
) -> HardwareController:
    """The controller of ``scenario`` (its model, target, action grid, push cycle and arm
    cycle) for a robot and a camera calibrated by ``calibration``. The board's pose for the
    arm is the scene's (``directives``, default the shipped arm station). Only a model
    that works from images runs against hardware: no true pile state comes over the wire.
    Every setting is checked here, before anything moves."""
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
    policy = DecisionPolicy(
        model, lyapunov, actions, scenario.planner.horizon, scenario.planner.beam, adaptation=adaptation
    )
    planner, _ = make_push_planner(board_pose(directives), scenario.push_cycle, scenario.pusher.arm, scenario.pile)
    layer = safety_layer(planner, safety, scenario.pile.bar_width)
    reason = layer.check_command(planner.q_home)
    if reason:
        raise ValueError(f"the arm's home posture fails the safety layer: {reason}")
    return HardwareController(
        scenario,
        calibration,
        pile_image_converter(calibration, scenario.resolution, max_mass_change=DEFAULT_MAX_MASS_CHANGE),
        policy,
        planner,
        layer,
        safety,
        model,
        lyapunov,
        actions,
    )

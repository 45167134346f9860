"""The arm station: the iiwa, its tool, the table and the board in a MultibodyPlant that
shares the closed loop's SceneGraph, an inverse-dynamics controller, the push executor,
and the pusher tool's actual pose as the output that drives the PilePlant."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder

from ..pile.params import PileParams
from ..pile.push_cycle import PushCycle
from .config import ArmPushCycle
from .push_executor import ArmPushExecutor, ArmTrackingMonitor, BodyPoseSelector
from .push_planner import ArmPushPlanner
from .scene import (
    BOARD_MODEL_SIDE,
    PUSHER_FRAME,
    ArmScene,
    load_arm_scene,
    make_arm_control_plant,
)


@dataclass
class ArmStation:
    plant: MultibodyPlant
    arm: object
    executor: ArmPushExecutor
    controller: InverseDynamicsController
    monitor: ArmTrackingMonitor
    pusher_pose: BodyPoseSelector
    planner: ArmPushPlanner
    X_WB: RigidTransform


def add_arm_plant(
    builder: DiagramBuilder,
    scene_graph,
    arm_cycle: ArmPushCycle,
    pile_params: PileParams,
    directives=None,
    before_finalize=None,
) -> tuple[MultibodyPlant, ArmScene]:
    """The arm scene's MultibodyPlant (named ``arm_plant``) on ``scene_graph``, finalised
    and wired to it: the plant the station and the simulated robot (``pile-drake
    robot-sim``) share. ``before_finalize(plant, X_WB)`` adds to it first (the multibody
    pile: :func:`pile_drake.multibody.arm.add_pile_to_arm_plant`)."""
    arm_cycle.validate()
    if abs(pile_params.board_side - BOARD_MODEL_SIDE) > 1e-9:
        raise ValueError(
            f"the arm scenario's board model is {BOARD_MODEL_SIDE} m; pile.board_side is {pile_params.board_side} m"
        )
    plant = builder.AddNamedSystem("arm_plant", MultibodyPlant(arm_cycle.time_step))
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    scene = load_arm_scene(plant, directives, before_finalize)
    builder.Connect(plant.get_geometry_pose_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
    builder.Connect(scene_graph.get_query_output_port(), plant.get_geometry_query_input_port())
    return plant, scene


def make_push_planner(X_WB: RigidTransform, cycle: PushCycle, arm_cycle: ArmPushCycle, pile_params: PileParams):
    """The IK push planner on its own arm-and-tool plant, and that plant (the model an
    inverse-dynamics controller or the iiwa driver's simulation uses)."""
    control_plant, _ = make_arm_control_plant()
    planner = ArmPushPlanner(
        control_plant, control_plant.GetFrameByName(PUSHER_FRAME), X_WB, cycle, arm_cycle, pile_params
    )
    return planner, control_plant


def add_pusher_pose(builder: DiagramBuilder, plant: MultibodyPlant) -> BodyPoseSelector:
    """The pusher tool's actual pose off ``plant`` (output ``pose``: drives ``PilePlant.pusher_pose``)."""
    selector = builder.AddNamedSystem(
        "pusher_pose_from_arm", BodyPoseSelector(plant, plant.GetBodyByName(PUSHER_FRAME))
    )
    builder.Connect(plant.get_body_poses_output_port(), selector.GetInputPort("body_poses"))
    return selector


def add_arm_at_home(
    builder: DiagramBuilder,
    scene_graph,
    cycle: PushCycle,
    arm_cycle: ArmPushCycle,
    pile_params: PileParams,
    directives=None,
    before_finalize=None,
):
    """:func:`add_arm_plant` with the arm starting at the push planner's home posture: the
    plant, its scene, the planner and the planner's own control plant. The station and
    the simulated robot both start here, so both start from the same posture."""
    plant, scene = add_arm_plant(builder, scene_graph, arm_cycle, pile_params, directives, before_finalize)
    planner, control_plant = make_push_planner(scene.X_WB, cycle, arm_cycle, pile_params)
    plant.SetDefaultPositions(scene.arm, planner.q_home)
    return plant, scene, planner, control_plant


def add_arm_station(
    builder: DiagramBuilder,
    scene_graph,
    cycle: PushCycle,
    arm_cycle: ArmPushCycle,
    pile_params: PileParams,
    actions,
    directives=None,
    before_finalize=None,
) -> ArmStation:
    """Add the station to ``builder`` on ``scene_graph``. Wire ``executor`` input ``action``
    (and its ``allowed_actions`` output to the controller: ``actions`` is its grid) and use
    ``pusher_pose`` output ``pose`` for ``PilePlant.pusher_pose``."""
    plant, scene, planner, control_plant = add_arm_at_home(
        builder, scene_graph, cycle, arm_cycle, pile_params, directives, before_finalize
    )
    n = control_plant.num_positions()
    controller = builder.AddNamedSystem(
        "arm_controller",
        InverseDynamicsController(
            control_plant, np.full(n, arm_cycle.kp), np.full(n, arm_cycle.ki), np.full(n, arm_cycle.kd), True
        ),
    )
    executor = builder.AddNamedSystem("arm_push_executor", ArmPushExecutor(planner, actions))
    builder.Connect(executor.GetOutputPort("iiwa_state_desired"), controller.get_input_port_desired_state())
    builder.Connect(
        executor.GetOutputPort("iiwa_acceleration_desired"), controller.get_input_port_desired_acceleration()
    )
    builder.Connect(plant.get_state_output_port(scene.arm), controller.get_input_port_estimated_state())
    builder.Connect(controller.get_output_port_control(), plant.get_actuation_input_port(scene.arm))

    selector = add_pusher_pose(builder, plant)
    monitor = builder.AddNamedSystem(
        "arm_tracking_monitor",
        ArmTrackingMonitor(scene.X_WB, pile_params.contact_height, planner.q_upper, planner.v_limit),
    )
    builder.Connect(executor.GetOutputPort("commanded_pusher_pose"), monitor.GetInputPort("commanded_pusher_pose"))
    builder.Connect(selector.GetOutputPort("pose"), monitor.GetInputPort("pusher_pose"))
    builder.Connect(plant.get_state_output_port(scene.arm), monitor.GetInputPort("arm_state"))
    return ArmStation(plant, scene.arm, executor, controller, monitor, selector, planner, scene.X_WB)

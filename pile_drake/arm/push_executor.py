"""ArmPushExecutor: each latched action becomes one planned iiwa push cycle; and the two
small systems around it (the pusher pose read off the plant, and a tracking monitor)."""

from __future__ import annotations

import logging

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from ..pile.actions import validate_action, without_action
from .push_planner import ArmPushPlanner, PushPlan, hold_plan

log = logging.getLogger("pile_drake.arm")

#: The executor's ``push_status`` output, named once for it and its readers.
ArmPushStatus = namedview("ArmPushStatus", ("pushes", "unreachable_pushes", "last_reachable"))
#: The tracking monitor's discrete state, which is also its ``metrics`` output.
ArmMetrics = namedview(
    "ArmMetrics",
    ("max_contact_tracking_error", "max_joint_speed_over_limit", "max_joint_position_over_limit", "contact_samples"),
)

# Discrete state: ArmPushStatus's fields (the output is its first three), then the latch time
_PUSHES, _UNREACHABLE, _LAST_OK, _T_LATCH = range(4)


class ArmPushExecutor(LeafSystem):
    """Input ``action`` (4: x, y, theta, l in B). Outputs ``iiwa_state_desired`` (14: q, v)
    and ``iiwa_acceleration_desired`` (7) for an inverse-dynamics controller,
    ``commanded_pusher_pose`` (P in W: the planned
    Cartesian path while lowering, pushing and lifting, the forward kinematics of the
    joint plan in free motion) and ``push_status`` (3: pushes latched, unreachable pushes,
    last push reachable) and ``allowed_actions`` (one 0/1 per action of ``actions``, the
    controller's grid: 0 once a push of that action was found unreachable).

    Every ``cycle.period`` s, ``latch_delay`` after the period starts, it latches the action
    and plans the cycle with :class:`~pile_drake.arm.push_planner.ArmPushPlanner` (the plan
    lives in abstract state). A push the arm cannot reach is logged with the reason,
    counted in ``push_status``, marked in ``allowed_actions`` so the controller does not
    choose it again, and not executed: the arm holds at home for that cycle.

    .. pydrake_system::

        name: ArmPushExecutor
        input_ports:
        - action
        output_ports:
        - iiwa_state_desired
        - iiwa_acceleration_desired
        - commanded_pusher_pose
        - push_status
        - allowed_actions
    """

    def __init__(self, planner: ArmPushPlanner, actions: np.ndarray):
        LeafSystem.__init__(self)
        self.planner = planner
        self.cycle = planner.cycle
        self._plant_context = planner.plant.CreateDefaultContext()
        self._action_port = self.DeclareVectorInputPort("action", 4)
        self._plan = self.DeclareAbstractState(AbstractValue.Make(hold_plan(planner.q_home, 0.0)))
        self.actions = np.asarray(actions, dtype=float).reshape(-1, 4)
        self._xd = self.DeclareDiscreteState(np.array([0.0, 0.0, 1.0, 0.0]))
        self._allowed = self.DeclareDiscreteState(np.ones(len(self.actions)))
        self.DeclarePeriodicUnrestrictedUpdateEvent(self.cycle.period, self.cycle.latch_delay, self._latch)
        n = len(planner.q_home)
        self.DeclareVectorOutputPort(
            "iiwa_state_desired",
            2 * n,
            self._calc_state_desired,
            prerequisites_of_calc={self.all_state_ticket(), self.time_ticket()},
        )
        self.DeclareVectorOutputPort(
            "iiwa_acceleration_desired",
            n,
            lambda c, o: o.SetFromVector(self.plan(c).a(self._tau(c))),
            prerequisites_of_calc={self.all_state_ticket(), self.time_ticket()},
        )
        self.DeclareAbstractOutputPort(
            "commanded_pusher_pose",
            lambda: AbstractValue.Make(RigidTransform()),
            self._calc_commanded_pose,
            prerequisites_of_calc={self.all_state_ticket(), self.time_ticket()},
        )
        self.DeclareVectorOutputPort("push_status", 3, self._calc_status, prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort(
            "allowed_actions",
            len(self.actions),
            lambda c, o: o.SetFromVector(c.get_discrete_state(self._allowed).get_value()),
            prerequisites_of_calc={self.xd_ticket()},
        )

    def plan(self, context) -> PushPlan:
        return context.get_abstract_state(self._plan).get_value()

    def _tau(self, context) -> float:
        return context.get_time() - context.get_discrete_state(self._xd).get_value()[_T_LATCH]

    def _latch(self, context, state):
        action = validate_action(self._action_port.Eval(context), self.planner.pile_params.board)
        previous = self.plan(context)
        q_now = previous.q(self._tau(context))
        plan = self.planner.plan(action, q_now, previous.heading)
        xd = context.get_discrete_state(self._xd).get_value().copy()
        xd[_PUSHES] += 1
        xd[_LAST_OK] = float(plan.reachable)
        xd[_T_LATCH] = context.get_time()
        if not plan.reachable:
            xd[_UNREACHABLE] += 1
            log.warning(
                "push %d, action %s, not executed: the arm cannot reach it (%s)",
                int(xd[_PUSHES]),
                np.round(action, 4).tolist(),
                plan.reason,
            )
            allowed = context.get_discrete_state(self._allowed).get_value()
            state.get_mutable_discrete_state(self._allowed).set_value(without_action(allowed, self.actions, action))
        state.get_mutable_abstract_state(self._plan).set_value(plan)
        state.get_mutable_discrete_state(self._xd).set_value(xd)

    def _calc_state_desired(self, context, output):
        plan, tau = self.plan(context), self._tau(context)
        output.SetFromVector(np.concatenate([plan.q(tau), plan.v(tau)]))

    def _calc_commanded_pose(self, context, output):
        plan, tau = self.plan(context), self._tau(context)
        c = self.cycle
        if plan.reachable and plan.action is not None and c.approach_time <= tau <= self.planner.lift_end(plan.action):
            pose = self.planner.pose(plan.action, plan.heading, tau)
            output.set_value(self.planner.X_WP(pose))
            return
        plant = self.planner.plant
        plant.SetPositions(self._plant_context, plan.q(tau))
        output.set_value(self.planner.P.CalcPoseInWorld(self._plant_context))

    def _calc_status(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._xd).get_value()[:_T_LATCH])  # ArmPushStatus


class BodyPoseSelector(LeafSystem):
    """Input ``body_poses`` (a MultibodyPlant's). Output ``pose``: one body's X_WB. Drives
    ``PilePlant.pusher_pose`` with the pusher tool's actual pose.

    .. pydrake_system::

        name: BodyPoseSelector
        input_ports:
        - body_poses
        output_ports:
        - pose
    """

    def __init__(self, plant, body):
        LeafSystem.__init__(self)
        self._index = int(body.index())
        self._poses = self.DeclareAbstractInputPort("body_poses", plant.get_body_poses_output_port().Allocate())
        self.DeclareAbstractOutputPort("pose", lambda: AbstractValue.Make(RigidTransform()), self._calc)

    def _calc(self, context, output):
        output.set_value(self._poses.Eval(context)[self._index])


class ArmTrackingMonitor(LeafSystem):
    """Measures, every ``period`` s, how well the arm does what it is told: the largest
    distance between the commanded and the actual pusher origin while the bar is in
    contact range (commanded height in B below ``contact_height``), the largest joint
    speed as a fraction of its limit, and the largest joint position as a fraction of its
    limit. The running maxima are discrete state (``metrics`` output: tracking error m,
    speed ratio, position ratio, samples in contact). Inputs ``commanded_pusher_pose``
    (P in W, the executor's), ``pusher_pose`` (P in W, actual) and ``arm_state`` (14: q, v).

    .. pydrake_system::

        name: ArmTrackingMonitor
        input_ports:
        - commanded_pusher_pose
        - pusher_pose
        - arm_state
        output_ports:
        - metrics
    """

    def __init__(self, X_WB: RigidTransform, contact_height: float, q_limits, v_limits, period: float = 0.01):
        LeafSystem.__init__(self)
        self.X_BW = RigidTransform(X_WB).inverse()
        self.contact_height = float(contact_height)
        self.q_limits = np.asarray(q_limits, dtype=float)
        self.v_limits = np.asarray(v_limits, dtype=float)
        n = len(self.q_limits)
        self._commanded = self.DeclareAbstractInputPort("commanded_pusher_pose", AbstractValue.Make(RigidTransform()))
        self._actual = self.DeclareAbstractInputPort("pusher_pose", AbstractValue.Make(RigidTransform()))
        self._state = self.DeclareVectorInputPort("arm_state", 2 * n)
        size = len(ArmMetrics.get_fields())
        self._xd = self.DeclareDiscreteState(size)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "metrics",
            size,
            lambda c, o: o.SetFromVector(c.get_discrete_state(self._xd).get_value()),
            prerequisites_of_calc={self.xd_ticket()},
        )

    def _update(self, context, discrete_state):
        m = ArmMetrics(context.get_discrete_state(self._xd).get_value().copy())
        X_cmd, X_act = self._commanded.Eval(context), self._actual.Eval(context)
        if (self.X_BW @ X_cmd).translation()[2] < self.contact_height:
            m.max_contact_tracking_error = max(
                m.max_contact_tracking_error, float(np.linalg.norm(X_cmd.translation() - X_act.translation()))
            )
            m.contact_samples += 1
        x = self._state.Eval(context)
        n = len(self.q_limits)
        m.max_joint_speed_over_limit = max(m.max_joint_speed_over_limit, float(np.max(np.abs(x[n:]) / self.v_limits)))
        m.max_joint_position_over_limit = max(
            m.max_joint_position_over_limit, float(np.max(np.abs(x[:n]) / self.q_limits))
        )
        discrete_state.get_mutable_vector(self._xd).set_value(m[:])

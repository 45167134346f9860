"""HardwarePushSequencer: the push cycle against a real arm, paced by what it measures."""

from __future__ import annotations

import logging

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from ..arm.push_planner import ArmPushPlanner, PushPlan, hold_plan
from ..pile.actions import validate_action, without_action

log = logging.getLogger("pile_drake.hardware")

# Phases of one push cycle.
WAIT_STATUS, SETTLING, WAIT_IMAGE, WAIT_DECISION, PLANNED, EXECUTING, DONE, STUCK = range(8)
PHASES = (
    "waiting for the robot",
    "settling",
    "waiting for an image",
    "deciding",
    "planned",
    "pushing",
    "done",
    "no reachable push",
)
#: The sequencer's discrete state, which is also its ``push_status`` output, named once for
#: it and its readers: ``PushStatus(vector).done``.
PushStatus = namedview(
    "PushStatus",
    (
        "phase",
        "t_ready",
        "requested",
        "started",
        "done",
        "unreachable",
        "t0",
        "image_used",
        "max_tracking_error",
        "tracking_samples",
        "t_first",
    ),
)
_SIZE = len(PushStatus.get_fields())


class HardwarePushSequencer(LeafSystem):
    """The arm's push cycle when the arm is a real one: each step waits for what it needs
    instead of a clock. Settle (``settle_time`` s after the arm is back home), wait for a
    camera image that arrived after that, ask the controller for a decision, plan the
    push from the *measured* joint positions (:class:`ArmPushPlanner`), execute it, and
    again. The plan starts at the latest status's time, so the time spent deciding and
    planning (the arm holding still) never shows up as a jump in the command. A push the
    arm cannot reach is logged, marked in ``allowed_actions`` and decided again on the
    same image. After ``max_pushes`` pushes it waits for one more settled image and is
    done.

    Inputs: ``position_measured`` (7), ``status_time`` (1: the latest status's time, s,
    on this diagram's clock), ``status_gate`` and ``image_gate`` (3 each:
    :class:`~pile_drake.hardware.message_gate.LcmMessageGate` ``gate_status``),
    ``action`` (4) and ``decision_count`` (1) from the controller. Outputs:
    ``position_desired`` (7), ``decision_request`` (1), ``allowed_actions`` (one 0/1 per
    grid action), ``push_status`` (11: phase, time the push may start, decisions requested,
    pushes started, pushes done, unreachable pushes, this push's start time, image-gate
    count of the image decided on, largest contact tracking error (m: the pusher's
    position by forward kinematics of the measured joints against the plan's), its
    samples, time the first push started).

    .. pydrake_system::

        name: HardwarePushSequencer
        input_ports:
        - position_measured
        - status_time
        - status_gate
        - image_gate
        - action
        - decision_count
        output_ports:
        - position_desired
        - decision_request
        - allowed_actions
        - push_status
    """

    def __init__(
        self,
        planner: ArmPushPlanner,
        actions: np.ndarray,
        max_pushes: int,
        period: float,
        settle_time: float | None = None,
    ):
        LeafSystem.__init__(self)
        self.planner = planner
        self.cycle = planner.cycle
        self.actions = np.asarray(actions, dtype=float).reshape(-1, 4)
        self.max_pushes = int(max_pushes)
        self.settle_time = self.cycle.min_settle_time if settle_time is None else float(settle_time)
        n = len(planner.q_home)
        self._fk_context = planner.plant.CreateDefaultContext()
        self._measured = self.DeclareVectorInputPort("position_measured", n)
        self._status_time = self.DeclareVectorInputPort("status_time", 1)
        self._status_gate = self.DeclareVectorInputPort("status_gate", 3)
        self._image_gate = self.DeclareVectorInputPort("image_gate", 3)
        self._action = self.DeclareVectorInputPort("action", 4)
        self._decisions = self.DeclareVectorInputPort("decision_count", 1)
        initial = np.zeros(_SIZE)
        PushStatus(initial).t_first = np.nan
        self._xd = self.DeclareDiscreteState(initial)
        self._allowed = self.DeclareDiscreteState(np.ones(len(self.actions)))
        self._plan = self.DeclareAbstractState(AbstractValue.Make(hold_plan(planner.q_home, 0.0)))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "position_desired",
            n,
            self._calc_desired,
            prerequisites_of_calc={self.all_state_ticket(), self.time_ticket()},
        )
        self.DeclareVectorOutputPort(
            "decision_request",
            1,
            lambda c, o: o.SetFromVector([PushStatus(self.status(c)).requested]),
            prerequisites_of_calc={self.xd_ticket()},
        )
        self.DeclareVectorOutputPort(
            "allowed_actions",
            len(self.actions),
            lambda c, o: o.SetFromVector(c.get_discrete_state(self._allowed).get_value()),
            prerequisites_of_calc={self.xd_ticket()},
        )
        self.DeclareVectorOutputPort(
            "push_status", _SIZE, lambda c, o: o.SetFromVector(self.status(c)), prerequisites_of_calc={self.xd_ticket()}
        )

    def status(self, context) -> np.ndarray:
        return context.get_discrete_state(self._xd).get_value()

    def plan(self, context) -> PushPlan:
        return context.get_abstract_state(self._plan).get_value()

    def phase(self, context) -> int:
        return int(PushStatus(self.status(context)).phase)

    def _calc_desired(self, context, output):
        x = PushStatus(self.status(context))
        plan = self.plan(context)
        tau = context.get_time() - x.t0 if x.phase == EXECUTING else 0.0
        output.SetFromVector(plan.q(tau))

    def _fk(self, q) -> np.ndarray:
        self.planner.plant.SetPositions(self._fk_context, q)
        return self.planner.P.CalcPoseInWorld(self._fk_context).translation()

    def _update(self, context, state):
        x = PushStatus(self.status(context).copy())
        t = context.get_time()
        phase = int(x.phase)
        new_plan = None
        if phase == WAIT_STATUS:
            if self._status_gate.Eval(context)[0] >= 1:
                new_plan = hold_plan(self._measured.Eval(context), 0.0)  # hold where the arm is
                x.phase, x.t_ready = SETTLING, t + self.settle_time
        elif phase == SETTLING:
            if t >= x.t_ready:
                x.phase = WAIT_IMAGE
        elif phase == WAIT_IMAGE:
            gate = self._image_gate.Eval(context)
            if gate[0] >= 1 and gate[2] >= x.t_ready:
                x.image_used = gate[0]
                if x.done >= self.max_pushes:
                    x.phase = DONE
                else:
                    x.requested += 1
                    x.phase = WAIT_DECISION
        elif phase == WAIT_DECISION:
            if self._decisions.Eval(context)[0] >= x.requested:
                new_plan = self._plan_push(context, state, x)
        elif phase == PLANNED:
            # after deciding and planning, start at the newest status: the arm held meanwhile
            x.t0 = max(t, float(self._status_time.Eval(context)[0]))
            x.phase = EXECUTING
            x.started += 1
            if not np.isfinite(x.t_first):
                x.t_first = x.t0
        elif phase == EXECUTING:
            plan = self.plan(context)
            tau = t - x.t0
            if plan.action is not None and self.cycle.approach_time <= tau <= self.planner.lift_end(plan.action):
                err = float(np.linalg.norm(self._fk(plan.q(tau)) - self._fk(self._measured.Eval(context))))
                x.max_tracking_error = max(x.max_tracking_error, err)
                x.tracking_samples += 1
            if tau >= plan.trajectory.end_time():
                new_plan = hold_plan(plan.q(tau), plan.heading)  # hold where the push ended
                x.done += 1
                x.phase, x.t_ready = SETTLING, t + self.settle_time
        if new_plan is not None:
            state.get_mutable_abstract_state(self._plan).set_value(new_plan)
        state.get_mutable_discrete_state(self._xd).set_value(x[:])

    def _plan_push(self, context, state, x) -> PushPlan | None:
        action = validate_action(self._action.Eval(context), self.planner.pile_params.board)
        q_now = self._measured.Eval(context)
        plan = self.planner.plan(action, q_now, self.plan(context).heading)
        if plan.reachable:
            x.phase = PLANNED
            return plan
        x.unreachable += 1
        log.warning(
            "action %s not executed: the arm cannot reach it (%s); deciding again",
            np.round(action, 4).tolist(),
            plan.reason,
        )
        allowed = without_action(context.get_discrete_state(self._allowed).get_value(), self.actions, action)
        state.get_mutable_discrete_state(self._allowed).set_value(allowed)
        if not allowed.any():
            x.phase = STUCK
        else:
            x.requested += 1
        return None

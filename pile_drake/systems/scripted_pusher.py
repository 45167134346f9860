"""ScriptedPusher: turns each latched action into one push cycle of bar poses."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from ..pile.actions import validate_action
from ..pile.params import PileParams
from ..pile.push_cycle import PushCycle
from ..pile.state import PusherPose
from .pile_plant import board_pose_of_pusher

# Discrete state layout: [latched flag, action (4), start pose (x, y, theta, z), latch time]
_LATCHED, _ACTION, _START, _T_LATCH = 0, slice(1, 5), slice(5, 9), 9


class ScriptedPusher(LeafSystem):
    """Input ``action`` (4: x, y, theta, l in B). Output ``pusher_pose`` (P in W).

    Every ``cycle.period`` seconds, ``cycle.latch_delay`` after the period starts, it
    latches the action on its input and plays one push cycle (approach raised, lower,
    push at constant speed, lift, settle; :class:`~pile_drake.pile.push_cycle.PushCycle`).
    An invalid action (NaN, non-positive length, start off the board) raises at the latch
    with the bad field named. Before the first latch the bar waits at ``home``.

    .. pydrake_system::

        name: ScriptedPusher
        input_ports:
        - action
        output_ports:
        - pusher_pose
    """

    def __init__(self, cycle: PushCycle, pile_params: PileParams, home: PusherPose, X_WB=RigidTransform()):
        LeafSystem.__init__(self)
        self.cycle = cycle
        self.pile_params = pile_params
        self.X_WB = RigidTransform(X_WB)
        initial = np.zeros(10)
        initial[_START] = home.as_array()
        self._xd = self.DeclareDiscreteState(initial)
        self._action_port = self.DeclareVectorInputPort("action", 4)
        self.DeclarePeriodicDiscreteUpdateEvent(cycle.period, cycle.latch_delay, self._latch)
        self.DeclareAbstractOutputPort(
            "pusher_pose",
            lambda: AbstractValue.Make(RigidTransform()),
            self._calc_pose,
            prerequisites_of_calc={self.xd_ticket(), self.time_ticket()},
        )

    def board_pose(self, context) -> PusherPose:
        """The bar pose in B at the context's time."""
        xd = context.get_discrete_state(self._xd).get_value()
        start = PusherPose(*xd[_START])
        if xd[_LATCHED] == 0:
            return start
        tau = self.cycle.tau_at(context.get_time() - xd[_T_LATCH], self.pile_params.time_step)
        return self.cycle.pose(xd[_ACTION], start, tau, self.pile_params)

    def _latch(self, context, discrete_state):
        action = validate_action(self._action_port.Eval(context), self.pile_params.board)
        new = np.empty(10)
        new[_LATCHED] = 1.0
        new[_ACTION] = action
        # The cycle starts from the pose the plant received last (as the Drake-free loop's does).
        new[_START] = self.board_pose(context).as_received().as_array()
        new[_T_LATCH] = context.get_time()
        discrete_state.get_mutable_vector(self._xd).set_value(new)

    def _calc_pose(self, context, output):
        output.set_value(board_pose_of_pusher(self.X_WB, self.board_pose(context)))

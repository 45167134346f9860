"""JointCommandSafety: every joint command is checked before it is sent."""

from __future__ import annotations

import logging

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from .joint_limits import JointLimits

log = logging.getLogger("pile_drake.hardware")


class JointCommandSafety(LeafSystem):
    """Input ``position_desired`` (the sequencer's command), ``position_measured`` (the
        arm's) and ``status_gate`` (the status gate's ``gate_status``: a status has passed once
    its first entry is nonzero). Output
        ``position_command``: ``position_desired`` if :meth:`JointLimits.check` passes it
        (position limits less a margin, the speed since the last command sent, the distance
        from the measured position), else the hold position; once a command has been refused
        the system stays stopped and holds (output ``stopped``: 0, or 1 after a refusal).

        The check runs where the command is computed, so what goes out is always what was
        checked; the periodic update (``period``, the driver's status period) records the
        command sent and latches a refusal. The hold position is the last command that passed,
        or the measured position before any did. The refusal's reason is :meth:`reason`.

        .. pydrake_system::

            name: JointCommandSafety
            input_ports:
            - position_desired
            - position_measured
            - status_gate
            output_ports:
            - position_command
            - stopped
    """

    def __init__(self, limits: JointLimits, period: float):
        LeafSystem.__init__(self)
        self.limits = limits
        n = limits.num_joints
        self._desired = self.DeclareVectorInputPort("position_desired", n)
        self._measured = self.DeclareVectorInputPort("position_measured", n)
        self._valid = self.DeclareVectorInputPort("status_gate", 3)
        # [last command sent (n), its time, stopped]
        initial = np.concatenate([np.full(n, np.nan), [-np.inf, 0.0]])
        self._xd = self.DeclareDiscreteState(initial)
        self._reason = self.DeclareAbstractState(AbstractValue.Make(""))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "position_command", n, self._calc_command, prerequisites_of_calc={self.all_sources_ticket()}
        )
        self.DeclareVectorOutputPort(
            "stopped",
            1,
            lambda c, o: o.SetFromVector([self._state(c)[n + 1]]),
            prerequisites_of_calc={self.xd_ticket()},
        )

    def _state(self, context) -> np.ndarray:
        return context.get_discrete_state(self._xd).get_value()

    def reason(self, context) -> str:
        """Why the command was refused ('' while none was)."""
        return context.get_abstract_state(self._reason).get_value()

    def _judge(self, context) -> tuple[np.ndarray, str | None]:
        """(the command to send, the reason a desired command is refused or None)."""
        n = self.limits.num_joints
        x = self._state(context)
        last, t_last, stopped = x[:n], x[n], x[n + 1]
        measured = self._measured.Eval(context)
        hold = last if np.all(np.isfinite(last)) else measured
        if self._valid.Eval(context)[0] < 1:
            return hold, None  # nothing measured yet: nothing to command but to stay
        if stopped:
            return hold, None
        desired = self._desired.Eval(context)
        dt = context.get_time() - t_last if np.isfinite(t_last) else None
        reason = self.limits.check(desired, last if dt else None, dt, measured)
        return (hold, reason) if reason else (desired, None)

    def _calc_command(self, context, output):
        output.SetFromVector(self._judge(context)[0])

    def _update(self, context, state):
        n = self.limits.num_joints
        command, reason = self._judge(context)
        x = self._state(context).copy()
        if self._valid.Eval(context)[0] >= 1:
            x[:n], x[n] = command, context.get_time()
        if reason:
            x[n + 1] = 1.0
            state.get_mutable_abstract_state(self._reason).set_value(reason)
            log.error("command refused, holding: %s", reason)
        state.get_mutable_discrete_state(self._xd).set_value(x)

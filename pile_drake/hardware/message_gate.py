"""LcmMessageGate: only well-formed LCM messages reach Drake's receivers."""

from __future__ import annotations

import logging

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.lcm import LcmSubscriberSystem, _Serializer_

log = logging.getLogger("pile_drake.hardware")

# Discrete state: [messages passed, messages rejected, time the last one passed]
_PASSED, _REJECTED, _T_PASSED = range(3)


def encoded(msg) -> bytes:
    """The fingerprint of a small message: its encoding."""
    return msg.encode()


class LcmMessageGate(LeafSystem):
    """Input ``message``: the Python message an ``LcmSubscriberSystem`` made with the Python
    serializer outputs. Output ``message``: the last message that passed ``check``, as
    the C++ value Drake's receivers (``IiwaStatusReceiver``, ``IiwaCommandReceiver``,
    ``LcmImageArrayToImages``) take; the default message until one has passed. Output
    ``gate_status`` (3): messages passed, messages rejected, and the time (s, of this
    diagram's clock) the last one passed.

    ``check(msg)`` returns None for a good message or the reason it is not; a rejected
    message is logged with the reason (:meth:`last_rejection` holds the latest) (the first and then every 100th of a run, so a
    flood cannot drown the log) and otherwise ignored. A message counts as new when its
    ``fingerprint`` differs from the last one seen (default: its encoding).

    .. pydrake_system::

        name: LcmMessageGate
        input_ports:
        - message
        output_ports:
        - message
        - gate_status
    """

    def __init__(self, lcm_type, check, what: str, fingerprint=encoded):
        LeafSystem.__init__(self)
        self._lcm_type = lcm_type
        self._check = check
        self._what = what
        self._fingerprint = fingerprint
        self._serializer = _Serializer_[lcm_type]()
        self._input = self.DeclareAbstractInputPort("message", AbstractValue.Make(lcm_type()))
        # the last passed message's encoding, and the fingerprint of the last one seen
        self._passed = self.DeclareAbstractState(AbstractValue.Make(b""))
        self._seen = self.DeclareAbstractState(AbstractValue.Make(fingerprint(lcm_type())))
        self._reason = self.DeclareAbstractState(AbstractValue.Make(""))
        self._xd = self.DeclareDiscreteState(np.array([0.0, 0.0, -np.inf]))
        self.DeclarePerStepUnrestrictedUpdateEvent(self._update)
        self.DeclareAbstractOutputPort(
            "message",
            self._serializer.CreateDefaultValue,
            self._calc_message,
            prerequisites_of_calc={self.abstract_state_ticket(self._passed)},
        )
        self.DeclareVectorOutputPort(
            "gate_status",
            3,
            lambda c, o: o.SetFromVector(c.get_discrete_state(self._xd).get_value()),
            prerequisites_of_calc={self.xd_ticket()},
        )

    def passed(self, context) -> int:
        return int(context.get_discrete_state(self._xd).get_value()[_PASSED])

    def rejected(self, context) -> int:
        return int(context.get_discrete_state(self._xd).get_value()[_REJECTED])

    def last_rejection(self, context) -> str:
        """Why the latest rejected message was rejected ('' while none was)."""
        return context.get_abstract_state(self._reason).get_value()

    def _update(self, context, state):
        msg = self._input.Eval(context)
        key = self._fingerprint(msg)
        if key == context.get_abstract_state(self._seen).get_value():
            return
        state.get_mutable_abstract_state(self._seen).set_value(key)
        xd = context.get_discrete_state(self._xd).get_value().copy()
        reason = self._check(msg)
        if reason is None:
            state.get_mutable_abstract_state(self._passed).set_value(msg.encode())
            xd[_PASSED] += 1
            xd[_T_PASSED] = context.get_time()
        else:
            xd[_REJECTED] += 1
            state.get_mutable_abstract_state(self._reason).set_value(reason)
            if xd[_REJECTED] % 100 == 1:
                log.warning("rejected %s (%d so far): %s", self._what, int(xd[_REJECTED]), reason)
        state.get_mutable_discrete_state(self._xd).set_value(xd)

    def _calc_message(self, context, output):
        data = context.get_abstract_state(self._passed).get_value()
        if data:
            self._serializer.Deserialize(data, output)


def add_gated_subscriber(builder, name: str, channel: str, lcm_type, lcm, check, fingerprint=encoded):
    """``{name}_subscriber`` (an ``LcmSubscriberSystem`` of ``lcm_type`` on ``channel``) and the
    ``{name}_gate`` (:class:`LcmMessageGate`, ``check`` and ``fingerprint`` as there) it feeds:
    every message the controller or the simulated robot takes in passes such a gate first.
    Returns both; the gate's ``message`` output goes to a receiver."""
    subscriber = builder.AddNamedSystem(f"{name}_subscriber", LcmSubscriberSystem.Make(channel, lcm_type, lcm))
    gate = builder.AddNamedSystem(
        f"{name}_gate", LcmMessageGate(lcm_type, check, f"a message on {channel}", fingerprint=fingerprint)
    )
    builder.Connect(subscriber.get_output_port(), gate.GetInputPort("message"))
    return subscriber, gate

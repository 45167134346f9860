"""LcmMessageGate: only well-formed LCM messages reach Drake's receivers.

The gate takes the raw bytes of its channel and decodes them itself (with the decoders of
:mod:`pile_drake.hardware.message_decoding`), so that no bytes anyone sends can raise in
the diagram: an ``LcmSubscriberSystem`` with the Python serializer decodes in its update
and raises on garbage or truncated bytes, mid-simulation."""

from __future__ import annotations

import threading

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem
from pydrake.systems.lcm import LcmInterfaceSystem, LcmSubscriberSystem, SerializerInterface, _Serializer_

from .message_decoding import MessageRejected, RejectionLog, _as_bytes, _decode

# Discrete state: [messages passed, messages rejected, time the last one passed]
_PASSED, _REJECTED, _T_PASSED = range(3)


def decoder_of(lcm_type):
    """``decode(data)`` for any LCM type: ``lcm_type.decode`` of the bytes, with whatever it
    raises on them (and bytes left over) a :class:`MessageRejected` ("truncated", "garbage"
    or "declared size"). It bounds nothing but what the bytes hold; the decoders of
    :mod:`~pile_drake.hardware.message_decoding` (``decode_command``, ``decode_status``)
    check a message's length before reading it and its values after."""
    what = f"a {lcm_type.__name__} message"

    def decode(data):
        return _decode(_as_bytes(data, what), lcm_type, what)

    return decode


class _Inbox:
    """The newest raw message of a subscription and the number that have arrived. The LCM
    handler puts (from whichever thread handles the subscription) and the gate's update
    reads, under one lock; a message not yet read when the next arrives is dropped."""

    def __init__(self):
        self._lock = threading.Lock()
        self._data = None
        self._arrivals = 0

    def put(self, data) -> None:
        with self._lock:
            self._data = data
            self._arrivals += 1

    def newest(self) -> tuple[int, object]:
        """(arrivals so far, the newest message's bytes or None)."""
        with self._lock:
            return self._arrivals, self._data


class _InboxFeeder(SerializerInterface):
    """The "serializer" of an ``LcmSubscriberSystem`` that hands each message it processes,
    as raw bytes, to ``receive`` instead of decoding it: how a gate subscribes through an
    ``LcmInterfaceSystem``, which pydrake gives no ``Subscribe``. The subscriber processes
    the newest message after each arrival (in its update, on the simulator's thread)."""

    def __init__(self, receive):
        SerializerInterface.__init__(self)
        self._receive = receive

    def CreateDefaultValue(self):
        return AbstractValue.Make(None)

    def Deserialize(self, message_bytes, abstract_value):
        self._receive(message_bytes)

    def Serialize(self, abstract_value):
        raise NotImplementedError("an inbox feeder only receives")


class LcmMessageGate(LeafSystem):
    """The messages on ``channel`` as raw bytes, the newest kept in an inbox (the LCM
    handler :meth:`receive` may run in any thread); in each simulator step in which one has
    arrived, the gate decodes it with ``decode(data)`` (default :func:`decoder_of`
    ``lcm_type``; for commands ``decode_command``) and checks it with ``check(msg)`` if
    given. Output ``message``: the last message that passed, as the C++ value Drake's
    receivers (``IiwaStatusReceiver``, ``IiwaCommandReceiver``, ``LcmImageArrayToImages``)
    take; the default message until one has passed. Output ``gate_status`` (3): messages
    passed, messages rejected, and the time (s, of this diagram's clock) the last one passed.

    ``decode`` raises :class:`MessageRejected` for bytes that are no good message (any
    other exception it raises is taken as "garbage"); ``check`` returns None for a good
    message or the reason it is not ("format"), or raises :class:`MessageRejected`. A
    rejected message is counted by kind in :attr:`rejections` (a :class:`RejectionLog`,
    which logs the first and then every 100th of a kind, so a flood cannot drown the log;
    under ``label``, default the channel), its reason kept (:meth:`last_rejection`), and
    otherwise ignored: the output holds the last good message. Each arrival is a message,
    a repeated one too; several between two steps are one, the newest.

    With ``lcm`` (a ``DrakeLcmInterface``, e.g. ``DrakeLcm``) the gate subscribes to
    ``channel`` on it; without, something else calls :meth:`receive` (through an
    ``LcmInterfaceSystem``: :func:`add_gated_subscriber`).

    .. pydrake_system::

        name: LcmMessageGate
        output_ports:
        - message
        - gate_status
    """

    def __init__(self, channel: str, lcm_type, decode=None, check=None, *, lcm=None, label=None, rejections=None):
        LeafSystem.__init__(self)
        if isinstance(lcm, LcmInterfaceSystem):
            raise TypeError(
                "an LcmInterfaceSystem cannot be subscribed to from Python: use add_gated_subscriber, "
                "or give the gate its DrakeLcm"
            )
        self.channel = channel
        self.label = channel if label is None else label
        self.rejections = RejectionLog() if rejections is None else rejections
        self._decode = decoder_of(lcm_type) if decode is None else decode
        self._check = check
        self._serializer = _Serializer_[lcm_type]()
        self._inbox = _Inbox()
        # the last passed message's encoding, the arrival count last read, why the last was rejected
        self._passed = self.DeclareAbstractState(AbstractValue.Make(b""))
        self._seen = self.DeclareAbstractState(AbstractValue.Make(0))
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
        if lcm is not None:
            lcm.Subscribe(channel, self.receive)

    def receive(self, data) -> None:
        """The LCM handler: keeps ``data`` (raw bytes) as the newest message. Never raises."""
        self._inbox.put(data)

    def arrivals(self) -> int:
        """The messages received so far (those dropped for a newer one before a step too)."""
        return self._inbox.newest()[0]

    def passed(self, context) -> int:
        return int(context.get_discrete_state(self._xd).get_value()[_PASSED])

    def rejected(self, context) -> int:
        return int(context.get_discrete_state(self._xd).get_value()[_REJECTED])

    def last_rejection(self, context) -> str:
        """Why the latest rejected message was rejected ('' while none was)."""
        return context.get_abstract_state(self._reason).get_value()

    def _accept(self, data):
        """The message ``data`` encodes if it is a good one, else :class:`MessageRejected`."""
        try:
            msg = self._decode(data)
        except MessageRejected:
            raise
        except Exception as err:  # a decoder that let something through: still no crash
            raise MessageRejected("garbage", f"a message of {len(data)} bytes that does not decode ({err!r})") from None
        if self._check is not None:
            reason = self._check(msg)
            if isinstance(reason, str):
                raise MessageRejected("format", reason)
            if reason is not None:
                raise TypeError(f"a gate's check returns None or a reason, not {type(reason).__name__}")
        return msg

    def _update(self, context, state):
        arrivals, data = self._inbox.newest()
        if arrivals == context.get_abstract_state(self._seen).get_value():
            return EventStatus.DidNothing()  # the common step: nothing new, nothing decoded
        state.get_mutable_abstract_state(self._seen).set_value(arrivals)
        xd = context.get_discrete_state(self._xd).get_value().copy()
        try:
            msg = self._accept(data)
        except MessageRejected as err:
            xd[_REJECTED] += 1
            state.get_mutable_abstract_state(self._reason).set_value(str(err))
            self.rejections.reject(self.label, err)
        else:
            state.get_mutable_abstract_state(self._passed).set_value(msg.encode())
            xd[_PASSED] += 1
            xd[_T_PASSED] = context.get_time()
        state.get_mutable_discrete_state(self._xd).set_value(xd)
        return EventStatus.Succeeded()

    def _calc_message(self, context, output):
        data = context.get_abstract_state(self._passed).get_value()
        if data:
            self._serializer.Deserialize(data, output)


def add_gated_subscriber(
    builder, name: str, channel: str, lcm_type, lcm, check=None, *, decode=None, label=None, rejections=None
):
    """The ``{name}_gate`` (:class:`LcmMessageGate` of ``lcm_type`` on ``channel``,
    ``decode``, ``check``, ``label`` and ``rejections`` as there) that every message the
    controller or the simulated robot takes in passes first. ``lcm`` is a
    ``DrakeLcmInterface`` (the gate subscribes to it) or an ``LcmInterfaceSystem`` in
    ``builder`` (then a ``{name}_subscriber``, an ``LcmSubscriberSystem`` that hands the
    gate each message's raw bytes undecoded, subscribes through it). Returns (that
    subscriber or None, the gate); the gate's ``message`` output goes to a receiver."""
    subscriber = None
    gate = LcmMessageGate(
        channel,
        lcm_type,
        decode,
        check,
        lcm=None if isinstance(lcm, LcmInterfaceSystem) else lcm,
        label=label,
        rejections=rejections,
    )
    if isinstance(lcm, LcmInterfaceSystem):
        subscriber = builder.AddNamedSystem(
            f"{name}_subscriber", LcmSubscriberSystem(channel, _InboxFeeder(gate.receive), lcm)
        )
    builder.AddNamedSystem(f"{name}_gate", gate)
    return subscriber, gate

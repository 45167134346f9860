"""LcmMessageGate over memq://: raw bytes in, only good messages out to Drake's receivers,
bad ones counted by kind while the last good one holds."""

import logging
import threading

import numpy as np
import pytest
from drake import lcmt_iiwa_command, lcmt_iiwa_status
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import IiwaCommandReceiver, IiwaControlMode, IiwaStatusReceiver
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem
from test_hardware_messages import command, status

from pile_drake.hardware.message_decoding import decode_command, decode_status
from pile_drake.hardware.message_gate import LcmMessageGate, add_gated_subscriber
from pile_drake.hardware.messages import check_command

CHANNEL = "IIWA_COMMAND"
MEASURED = np.full(7, -0.5)  # what the receiver commands until a command has passed


class Loop:
    """A command gate on a memq DrakeLcm in front of Drake's IiwaCommandReceiver."""

    def __init__(self):
        self.lcm = DrakeLcm("memq://")
        builder = DiagramBuilder()
        self.gate = builder.AddSystem(
            LcmMessageGate(CHANNEL, lcmt_iiwa_command, lambda data: decode_command(data, 7), lcm=self.lcm)
        )
        self.receiver = builder.AddSystem(IiwaCommandReceiver(7, IiwaControlMode.kPositionOnly))
        builder.Connect(self.gate.GetOutputPort("message"), self.receiver.get_message_input_port())
        builder.ExportInput(self.receiver.get_position_measured_input_port(), "position_measured")
        self.diagram = builder.Build()
        self.sim = Simulator(self.diagram)
        self.context = self.sim.get_mutable_context()
        self.diagram.get_input_port(0).FixValue(self.context, MEASURED)
        self.sim.Initialize()
        self.gate_context = self.gate.GetMyContextFromRoot(self.context)

    def send(self, data: bytes):
        """Publish ``data``, handle it and take a step of 1 ms."""
        self.lcm.Publish(CHANNEL, data)
        self.lcm.HandleSubscriptions(0)
        self.sim.AdvanceTo(self.context.get_time() + 1e-3)

    def commanded(self):
        context = self.receiver.GetMyContextFromRoot(self.context)
        return self.receiver.get_commanded_position_output_port().Eval(context)

    def counts(self):
        return self.gate.passed(self.gate_context), self.gate.rejected(self.gate_context)


def nan_command():
    msg = command(q=0.2)
    msg.joint_position = [0.2] * 6 + [float("nan")]
    return msg.encode()


BAD = {
    "truncated": command(q=0.9).encode()[:40],
    "garbage": bytes(range(256))[:96],
    "joint count": command(6, q=0.9).encode(),
    "non-finite": nan_command(),
    "oversized": command(q=0.9).encode() + bytes(1000),
}


def test_good_command_bytes_pass_to_drakes_command_receiver():
    loop = Loop()
    loop.sim.AdvanceTo(0.01)
    np.testing.assert_allclose(loop.commanded(), MEASURED)  # nothing has passed: the measured position
    loop.send(command(q=0.3, utime=1000).encode())
    np.testing.assert_allclose(loop.commanded(), 0.3)
    assert loop.counts() == (1, 0)
    status = loop.gate.GetOutputPort("gate_status").Eval(loop.gate_context)
    assert status[:2].tolist() == [1, 0] and 0.01 <= status[2] <= loop.context.get_time()
    loop.send(command(q=0.3, utime=1000).encode())  # a repeat is a message too
    assert loop.counts() == (2, 0)


@pytest.mark.parametrize("kind", list(BAD))
def test_bad_bytes_are_rejected_by_kind_and_the_last_good_command_holds(kind):
    loop = Loop()
    loop.send(command(q=0.3).encode())
    loop.send(BAD[kind])  # raises in no handler, no update, no receiver
    np.testing.assert_allclose(loop.commanded(), 0.3)
    assert loop.counts() == (1, 1)
    assert loop.gate.rejections.as_dict() == {CHANNEL: {kind: 1}}
    assert loop.gate.last_rejection(loop.gate_context) == loop.gate.rejections.last(CHANNEL) != ""
    loop.send(command(q=0.4).encode())
    np.testing.assert_allclose(loop.commanded(), 0.4)
    assert loop.counts() == (2, 1)


def test_the_newest_of_the_messages_between_two_steps_is_the_one_decoded():
    loop = Loop()
    for q in (0.1, 0.2, 0.3):
        loop.lcm.Publish(CHANNEL, command(q=q).encode())
    loop.lcm.HandleSubscriptions(0)
    loop.sim.AdvanceTo(0.01)
    np.testing.assert_allclose(loop.commanded(), 0.3)
    assert loop.counts() == (1, 0) and loop.gate.arrivals() == 3


def test_a_flood_of_garbage_is_counted_and_logged_first_and_every_100th(caplog):
    loop = Loop()
    loop.send(command(q=0.3).encode())
    with caplog.at_level(logging.WARNING, logger="pile_drake.hardware"):
        for i in range(10_000):
            loop.send(b"\xff" * (8 + i % 50))  # another fingerprint, of 8 to 57 bytes
    assert loop.counts() == (1, 10_000)
    assert loop.gate.rejections.as_dict() == {CHANNEL: {"garbage": 10_000}}
    logged = [record.args[2] for record in caplog.records]  # (channel, kind, count so far, reason)
    assert logged == list(range(1, 10_000, 100))
    np.testing.assert_allclose(loop.commanded(), 0.3)


def test_a_step_without_a_new_message_decodes_nothing():
    decoded = []
    lcm = DrakeLcm("memq://")
    builder = DiagramBuilder()
    gate = builder.AddSystem(
        LcmMessageGate(CHANNEL, lcmt_iiwa_command, lambda d: decoded.append(d) or decode_command(d), lcm=lcm)
    )
    sim = Simulator(builder.Build())
    lcm.Publish(CHANNEL, command().encode())
    lcm.HandleSubscriptions(0)
    for i in range(1, 101):
        sim.AdvanceTo(i * 1e-3)
    assert len(decoded) == 1 and gate.passed(gate.GetMyContextFromRoot(sim.get_context())) == 1


def test_messages_handed_in_from_other_threads_all_arrive():
    gate = LcmMessageGate(CHANNEL, lcmt_iiwa_command, lambda d: decode_command(d))
    sim = Simulator(gate)
    data = command().encode()

    def hand_in():
        for _ in range(1000):
            gate.receive(data)

    threads = [threading.Thread(target=hand_in) for _ in range(4)]
    for t in threads:
        t.start()
    while any(t.is_alive() for t in threads):
        sim.AdvanceTo(sim.get_context().get_time() + 1e-3)
    for t in threads:
        t.join()
    sim.AdvanceTo(sim.get_context().get_time() + 1e-3)
    assert gate.arrivals() == 4000 and gate.rejected(sim.get_context()) == 0
    assert 1 <= gate.passed(sim.get_context()) <= 4000


def test_the_gate_passes_good_statuses_to_drakes_receiver_and_holds_the_last_over_bad_ones():
    lcm = DrakeLcm("memq://")
    builder = DiagramBuilder()
    gate = builder.AddSystem(LcmMessageGate("IIWA_STATUS", lcmt_iiwa_status, lambda d: decode_status(d, 7), lcm=lcm))
    receiver = builder.AddSystem(IiwaStatusReceiver(7))
    builder.Connect(gate.GetOutputPort("message"), receiver.get_input_port())
    diagram = builder.Build()
    sim = Simulator(diagram)
    context = sim.get_mutable_context()

    def measured():
        return receiver.get_position_measured_output_port().Eval(receiver.GetMyContextFromRoot(context))

    lcm.Publish("IIWA_STATUS", status(7, 0.3, utime=300_000).encode())
    lcm.HandleSubscriptions(0)
    sim.AdvanceTo(0.01)
    np.testing.assert_allclose(measured(), 0.3)
    lcm.Publish("IIWA_STATUS", status(3, 0.9, utime=900_000).encode())  # would abort IiwaStatusReceiver
    lcm.HandleSubscriptions(0)
    sim.AdvanceTo(0.02)
    np.testing.assert_allclose(measured(), 0.3)
    gate_context = gate.GetMyContextFromRoot(context)
    assert (gate.passed(gate_context), gate.rejected(gate_context)) == (1, 1)
    assert gate.rejections.as_dict() == {"IIWA_STATUS": {"joint count": 1}}


def test_through_an_lcm_interface_system_with_the_old_check_nothing_raises():
    """The simulated robot's call: a check of decoded messages and the default decoder,
    subscribed through the diagram's LcmInterfaceSystem."""
    lcm = DrakeLcm("memq://")
    builder = DiagramBuilder()
    bus = builder.AddSystem(LcmInterfaceSystem(lcm))
    subscriber, gate = add_gated_subscriber(
        builder, "command", CHANNEL, lcmt_iiwa_command, bus, lambda m: check_command(m, 7)
    )
    assert subscriber.get_name() == "command_subscriber" and gate.get_name() == "command_gate"
    receiver = builder.AddSystem(IiwaCommandReceiver(7, IiwaControlMode.kPositionOnly))
    builder.Connect(gate.GetOutputPort("message"), receiver.get_message_input_port())
    builder.ExportInput(receiver.get_position_measured_input_port(), "position_measured")
    diagram = builder.Build()
    sim = Simulator(diagram)
    context = sim.get_mutable_context()
    diagram.get_input_port(0).FixValue(context, MEASURED)
    sim.Initialize()
    for data, t in [
        (command(q=0.3).encode(), 0.01),
        (BAD["garbage"], 0.02),
        (BAD["truncated"], 0.03),
        (command(3, q=0.9).encode(), 0.04),  # decodes, and the check says no
        (nan_command(), 0.05),
    ]:
        lcm.Publish(CHANNEL, data)  # the LcmInterfaceSystem handles it in the step
        sim.AdvanceTo(t)
    commanded = receiver.get_commanded_position_output_port().Eval(receiver.GetMyContextFromRoot(context))
    np.testing.assert_allclose(commanded, 0.3)
    gate_context = gate.GetMyContextFromRoot(context)
    assert (gate.passed(gate_context), gate.rejected(gate_context)) == (1, 4)
    assert gate.rejections.as_dict() == {CHANNEL: {"garbage": 1, "truncated": 1, "format": 2}}


def test_a_gate_cannot_subscribe_to_an_lcm_interface_system_itself():
    with pytest.raises(TypeError, match="add_gated_subscriber"):
        LcmMessageGate(CHANNEL, lcmt_iiwa_command, lcm=LcmInterfaceSystem(DrakeLcm("memq://")))

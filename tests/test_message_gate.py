"""LcmMessageGate over memq://: raw bytes in, only good messages out to Drake's receivers,
bad ones counted by kind while the last good one holds."""

import numpy as np
from drake import lcmt_iiwa_status
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import IiwaStatusReceiver
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from test_hardware_messages import status

from pile_drake.hardware.message_decoding import decode_status
from pile_drake.hardware.message_gate import LcmMessageGate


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

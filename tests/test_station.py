"""The simulated station (``build_sim_station``): its named ports, that a commanded
position moves the arm there, and that the pile moves only when the tool touches it."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from pile_drake.hardware.robot_sim import robot_sim_scenario
from pile_drake.hardware.station import build_sim_station
from pile_drake.pile.state import PusherPose

IIWA_OUTPUTS = [
    "iiwa.position_commanded",
    "iiwa.position_measured",
    "iiwa.velocity_estimated",
    "iiwa.torque_commanded",
    "iiwa.torque_measured",
    "iiwa.torque_external",
]


@pytest.fixture(scope="module")
def station():
    return build_sim_station(robot_sim_scenario(seed=2, carrots=30))


def ports(system, count, get):
    return {get(system, i).get_name(): get(system, i) for i in range(count)}


def simulate(station, q, duration):
    """Command ``q`` for ``duration`` s from home: the simulator and the station's context."""
    simulator = Simulator(station.diagram)
    context = simulator.get_mutable_context()
    station.diagram.GetInputPort("iiwa.position").FixValue(context, q)
    simulator.AdvanceTo(duration)
    return simulator, context


def carrot_poses(station, context):
    return station.diagram.GetOutputPort("pile.carrot_poses").Eval(context).reshape(-1, 3)


def test_the_ports_have_the_hardware_stations_names_and_sizes(station):
    inputs = ports(station.diagram, station.diagram.num_input_ports(), type(station.diagram).get_input_port)
    outputs = ports(station.diagram, station.diagram.num_output_ports(), type(station.diagram).get_output_port)
    assert list(inputs) == ["iiwa.position"] and inputs["iiwa.position"].size() == 7
    assert sorted(outputs) == sorted([*IIWA_OUTPUTS, "pile.carrot_poses"])
    assert all(outputs[name].size() == 7 for name in IIWA_OUTPUTS)
    assert outputs["pile.carrot_poses"].size() == 3 * 30
    with_camera = build_sim_station(robot_sim_scenario(seed=2, carrots=30), camera=True).diagram
    assert with_camera.HasOutputPort("camera.rgb_image") and not station.diagram.HasOutputPort("camera.rgb_image")


def test_a_commanded_position_moves_the_arm_there_and_at_home_the_pile_stays_still(station):
    target = np.array(station.q_home)
    target[0] += 0.1
    simulator, context = simulate(station, target, 1.0)
    measured = station.diagram.GetOutputPort("iiwa.position_measured").Eval(context)
    np.testing.assert_allclose(measured, target, atol=2e-3)
    np.testing.assert_allclose(station.diagram.GetOutputPort("iiwa.position_commanded").Eval(context), target)
    # the tool stayed high above the board: no carrot moved
    start = carrot_poses(station, Simulator(station.diagram).get_context())
    np.testing.assert_allclose(carrot_poses(station, context), start, atol=1e-9)


def test_the_pile_moves_when_the_tool_comes_down_on_it(station):
    start = carrot_poses(station, Simulator(station.diagram).get_context())
    x, y, _ = start[0]
    q_down = station.planner.solve_ik(PusherPose(x, y, 0.0, 0.005), station.planner.q_nominal)
    assert q_down is not None
    simulator, context = simulate(station, q_down, 1.5)
    moved = np.linalg.norm(carrot_poses(station, context)[:, :2] - start[:, :2], axis=1)
    assert moved[0] > 0.01  # the tool landed on carrot 0 and pushed it aside
    assert np.sum(moved > 1e-3) < len(moved) // 2  # and not the carrots it never touched

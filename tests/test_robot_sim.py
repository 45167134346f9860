"""The simulated robot over memq:// (one process, one DrakeLcm): what it publishes, that a
command moves the arm and a malformed one does not, and its camera, rendered off the
status path: every camera period, in its own thread, showing exactly the snapshot."""

import threading

import numpy as np
import pytest
from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_image_array, lcmt_scope
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.sensors import RgbdSensor

from pile_drake.hardware import camera_renderer
from pile_drake.hardware.camera_renderer import CameraSnapshot, build_camera_diagram
from pile_drake.hardware.messages import check_image_array, decode_color_image
from pile_drake.hardware.robot_sim import build_robot_sim, robot_sim_scenario, run_robot_sim
from pile_drake.hardware.station import build_sim_station


@pytest.fixture(scope="module")
def robot():
    lcm = DrakeLcm("memq://")
    sim = build_robot_sim(robot_sim_scenario(seed=3, carrots=40), lcm)
    got = {"status": [], "camera": [], "truth": []}
    lcm.Subscribe("IIWA_STATUS", lambda d: got["status"].append(lcmt_iiwa_status.decode(d)))
    lcm.Subscribe("PILE_CAMERA", lambda d: got["camera"].append(lcmt_image_array.decode(d)))
    lcm.Subscribe("PILE_TRUTH", lambda d: got["truth"].append(lcmt_scope.decode(d)))
    simulator = Simulator(sim.diagram)
    simulator.Initialize()
    sim.advance_to(simulator, 1.0)  # no camera thread started: the frames render here, synchronously
    lcm.HandleSubscriptions(0)
    return lcm, sim, simulator, got


def command(q):
    msg = lcmt_iiwa_command()
    msg.num_joints, msg.joint_position, msg.num_torques, msg.joint_torque = len(q), list(q), 0, []
    return msg


def test_status_at_the_drivers_200_hz_camera_images_and_true_poses_go_out(robot):
    lcm, sim, simulator, got = robot
    assert 199 <= len(got["status"]) <= 202  # 1 s of simulated time
    assert np.allclose(got["status"][-1].joint_position_measured, sim.q_home, atol=2e-3)  # holds home
    assert [m.header.utime for m in got["camera"]] == [0, 500_000, 1_000_000]  # every 0.5 s from t = 0
    assert check_image_array(got["camera"][-1], 640, 480) is None
    rgb = decode_color_image(got["camera"][-1])
    orange = (rgb[..., 0] > 150) & (rgb[..., 1] < 150) & (rgb[..., 2] < 90)
    assert orange.sum() > 500  # the carrots are in view
    truth = np.asarray(got["truth"][-1].value).reshape(-1, 3)
    poses = sim.pile.GetOutputPort("carrot_poses").Eval(sim.pile.GetMyContextFromRoot(simulator.get_context()))
    np.testing.assert_allclose(truth, poses.reshape(-1, 3))
    # the status diagram renders nothing: its camera is a diagram of its own
    assert not any(isinstance(s, RgbdSensor) for s in sim.station.diagram.GetSystems())


def test_a_command_moves_the_arm_and_a_malformed_one_is_rejected(robot):
    lcm, sim, simulator, got = robot
    context = simulator.get_mutable_context()
    gate_context = sim.command_gate.GetMyContextFromRoot(context)
    t = context.get_time()
    lcm.Publish("IIWA_COMMAND", command([0.0, 1.0, 2.0]).encode())  # 3 joints: rejected, no crash
    sim.advance_to(simulator, t + 0.05)
    assert sim.command_gate.rejected(gate_context) == 1 and sim.command_gate.passed(gate_context) == 0
    target = np.array(sim.q_home)
    target[0] += 0.05
    lcm.Publish("IIWA_COMMAND", command(target).encode())
    sim.advance_to(simulator, t + 1.0)
    got["status"].clear()
    lcm.HandleSubscriptions(0)
    assert sim.command_gate.passed(gate_context) == 1
    q = np.asarray(got["status"][-1].joint_position_measured)
    assert abs(q[0] - target[0]) < 5e-3 and np.allclose(q[1:], target[1:], atol=5e-3)


def test_the_camera_thread_publishes_every_camera_period_what_the_status_simulator_saw(robot, monkeypatch):
    lcm, sim, simulator, got = robot
    rendered = []  # (thread, snapshot) of each frame the camera diagrams render
    real_render = camera_renderer.CameraDiagram.render

    def render(self, snapshot):
        rendered.append((threading.current_thread().name, snapshot))
        real_render(self, snapshot)

    monkeypatch.setattr(camera_renderer.CameraDiagram, "render", render)
    camera = sim.camera
    camera.start()
    try:
        sim.advance_to(simulator, camera.next_frame_time - 0.1)
        target = np.array(sim.q_home)
        target[0] -= 0.4  # the arm turns while the frames are taken
        lcm.Publish("IIWA_COMMAND", command(target).encode())
        got["camera"].clear()
        frames = []
        for _ in range(2):
            sim.advance_to(simulator, camera.next_frame_time)
            frames.append(camera.snapshot(simulator.get_context()))
            camera.flush()
        lcm.HandleSubscriptions(0)
    finally:
        camera.stop()
    assert not camera.running and not any(t.name == "robot-sim camera" for t in threading.enumerate())
    assert [name for name, _ in rendered] == ["robot-sim camera"] * 2
    assert [m.header.utime for m in got["camera"]] == [round(1e6 * f.time) for f in frames]
    assert frames[1].time - frames[0].time == 0.5
    for (_, taken), seen in zip(rendered, frames):  # the snapshots are the status simulator's state then
        np.testing.assert_array_equal(taken.positions, seen.positions)
        np.testing.assert_array_equal(taken.pile_state, seen.pile_state)
    assert not np.allclose(frames[0].positions, frames[1].positions, atol=1e-2)  # the arm moved between them
    # the thread's frame is the one a synchronous render of the same snapshot publishes
    threaded = decode_color_image(got["camera"][-1])
    got["camera"].clear()
    camera.render(rendered[-1][1])
    lcm.HandleSubscriptions(0)
    assert got["camera"][0].header.utime == round(1e6 * frames[-1].time)
    np.testing.assert_array_equal(decode_color_image(got["camera"][0]), threaded)


def test_a_frame_shows_exactly_the_snapshot_state():
    """A carrot sliding at 0.5 m/s and the arm turned: the camera publishes them as they
    were copied (no update of the copied state runs before the publish), and its image is
    the one the station's own camera renders of the same state."""
    lcm = DrakeLcm("memq://")
    scenario = robot_sim_scenario(seed=4, carrots=30)
    station = build_sim_station(scenario, camera=True)
    frames = []
    lcm.Subscribe("CAM", lambda d: frames.append(lcmt_image_array.decode(d)))
    camera = build_camera_diagram(station, None, lcm, "CAM", 0.5)
    pile_state = station.pile.get_pile_state(station.pile.CreateDefaultContext())
    pieces = station.pile.layout.pieces(pile_state)
    camera.render(CameraSnapshot(1.0, station.plant.GetDefaultPositions(), pile_state.copy()))
    pieces[0, 3] = 0.5  # carrot 0 slides: one pile step would move it 25 mm
    q = station.plant.GetDefaultPositions()
    q[0] += 0.3
    camera.render(CameraSnapshot(1.5, q, pile_state))  # after a frame: the updates then due must not run
    lcm.HandleSubscriptions(0)
    assert [m.header.utime for m in frames] == [1_000_000, 1_500_000]
    context = camera.simulator.get_context()
    np.testing.assert_array_equal(camera.plant.GetPositions(camera.plant.GetMyContextFromRoot(context)), q)
    np.testing.assert_array_equal(camera.pile.get_pile_state(camera.pile.GetMyContextFromRoot(context)), pile_state)
    # the station's camera, evaluated on the same state (no simulator: nothing can update it)
    station_context = station.diagram.CreateDefaultContext()
    station.plant.SetPositions(station.plant.GetMyMutableContextFromRoot(station_context), q)
    station.pile.set_pile_state(station.pile.GetMyMutableContextFromRoot(station_context), pile_state)
    expected = station.diagram.GetOutputPort("camera.rgb_image").Eval(station_context).data[..., :3]
    image = decode_color_image(frames[-1])[..., :3]
    assert np.mean(np.abs(image.astype(int) - expected.astype(int))) < 0.5


def test_run_robot_sim_stops_the_camera_thread_at_the_end_and_on_ctrl_c(monkeypatch):
    lcm = DrakeLcm("memq://")
    robot = build_robot_sim(robot_sim_scenario(seed=3, carrots=20), lcm)
    frames = []
    lcm.Subscribe("PILE_CAMERA", lambda d: frames.append(lcmt_image_array.decode(d).header.utime))
    run_robot_sim(robot, Simulator(robot.diagram), lcm, end=0.6, lock_step=False)
    lcm.HandleSubscriptions(0)
    assert not robot.camera.running and robot.camera.rendered == 2 and frames == [0, 500_000]

    def interrupted(simulator, t):
        raise KeyboardInterrupt

    monkeypatch.setattr(robot, "advance_to", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_robot_sim(robot, Simulator(robot.diagram), lcm, end=0.6, lock_step=False)
    assert not robot.camera.running and not any(t.name == "robot-sim camera" for t in threading.enumerate())

"""The controller against the simulated robot in one process, over memq:// with one shared
DrakeLcm: the closed loop through messages alone, a malformed status mid-run, the camera
watchdog, a calibration for another camera, Ctrl-C and a robot that goes quiet.

The simulated robot runs in a thread of its own, in lock-step with the command stream
(as ``robot-sim --realtime 0`` does): after each status it waits for the answer. The
controller's loop runs in the main thread, as under ``pile-drake run``. Only the stream
handles the LCM; the watchdogs are set wide, so that a loaded test machine cannot trip
them (test_command_stream.py tests them at their limits)."""

import _thread
import dataclasses
import threading
import time

import numpy as np
import pytest
from drake import lcmt_image_array
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from test_hardware_messages import bomb_image_array, edited, image_bytes, status

from pile_drake.hardware.config import HardwareSafety, RobotSimRates
from pile_drake.hardware.controller import build_hardware_controller
from pile_drake.hardware.messages import decode_color_image
from pile_drake.hardware.robot_sim import build_robot_sim, robot_sim_scenario
from pile_drake.loops.hardware_loop import HardwareLoop
from pile_drake.util.faults import HardwareFault
from pile_drake.vision.calibration import calibrate

WIDE = HardwareSafety(status_timeout=10.0, command_timeout=10.0, image_timeout=20.0, hold_time=0.05)
SCENARIO = robot_sim_scenario(seed=1, carrots=60)


class Robot:
    """The simulated robot of ``SCENARIO`` on a fresh memq:// DrakeLcm, in lock-step with
    whatever answers its statuses; ``on_step(robot)`` runs after each status."""

    def __init__(self, camera_period=0.5, on_step=None):
        self.lcm = DrakeLcm("memq://")
        self.sim_robot = build_robot_sim(
            SCENARIO, self.lcm, rates=RobotSimRates(camera_period=camera_period), pump_lcm=False
        )
        self.simulator = Simulator(self.sim_robot.diagram)
        self.simulator.Initialize()
        self.sim_robot.camera.start()  # renders in its own thread, as under robot-sim (its GL context stays there)
        self.on_step = on_step
        self.stream = None
        self.stopped = threading.Event()
        self.quiet = threading.Event()  # set: the robot stops publishing (killed)
        self._thread = None

    @property
    def time(self) -> float:
        return self.simulator.get_context().get_time()

    def first_frame(self):
        frames = []
        self.lcm.Subscribe("PILE_CAMERA", frames.append)
        self.sim_robot.advance_to(self.simulator, 0.6)
        self.sim_robot.camera.flush()
        while self.lcm.HandleSubscriptions(0):
            pass
        return decode_color_image(lcmt_image_array.decode(frames[-1]))

    def start(self, stream):
        self.stream = stream
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self.stopped.is_set() and not self.quiet.is_set():
            # a quarter period past each status: every step publishes one status, and the
            # driver's next look at the commands (half a period after it) comes in the next step
            k = round((self.time - 0.00125) / 0.005) + 1
            self.sim_robot.advance_to(self.simulator, k * 0.005 + 0.00125)
            due = k * 5000 - 500
            end = time.monotonic() + 2.0
            gate = self.sim_robot.command_gate
            # lock-step: the newest status answered, and every command sent arrived at the gate
            while (
                ((self.stream.answered_utime or 0) < due or gate.arrivals() < self.stream.log.commands)
                and time.monotonic() < end
                and not self.stream.ended.is_set()
            ):
                time.sleep(0.0002)
            if self.on_step is not None:
                self.on_step(self)

    def stop(self):
        self.stopped.set()
        if self._thread is not None:
            self._thread.join(10.0)
        self.sim_robot.camera.stop()


@pytest.fixture(scope="module")
def calibration():
    robot = Robot()
    try:
        return calibrate(robot.first_frame())
    finally:
        robot.stop()


@pytest.fixture(scope="module")
def controller(calibration):
    return build_hardware_controller(SCENARIO.replace(pushes=2), calibration, safety=WIDE)


def run(controller, robot, pushes=2, safety=WIDE):
    c = dataclasses.replace(controller, scenario=controller.scenario.replace(pushes=pushes))
    loop = HardwareLoop(c, robot.lcm, safety=safety)
    robot.first_frame()
    robot.start(loop.stream)
    try:
        return loop, loop.run(progress=False)
    finally:
        robot.stop()


def poses(robot):
    pile = robot.sim_robot.pile
    return pile.GetOutputPort("carrot_poses").Eval(pile.GetMyContextFromRoot(robot.simulator.get_context())).copy()


@pytest.fixture(scope="module")
def closed_loop(controller):
    injected = []

    bomb = bomb_image_array(inflated=64 << 20)
    wrong_stride = edited(image_bytes(640, 480)[0], row_stride=640 * 4 + 100)

    def inject(robot):  # hostile messages mid-push: rejected by their reasons, never a crash
        if not injected and robot.stream.playing:
            robot.lcm.Publish("IIWA_STATUS", status(3, 0.0).encode())
            robot.lcm.Publish("PILE_CAMERA", bomb)
            injected.append(robot.time)
        elif len(injected) == 1 and robot.time > injected[0] + 0.6:  # after the bomb was looked at
            robot.lcm.Publish("PILE_CAMERA", wrong_stride)
            injected.append(robot.time)

    robot = Robot(on_step=inject)
    before = poses(robot)
    loop, result = run(controller, robot)
    return loop, result, before, poses(robot), injected


def test_two_pushes_run_through_messages_alone(closed_loop):
    loop, result, before, after, _ = closed_loop
    assert len(result["steps"]) == 2 and "partial" not in result
    moved = np.linalg.norm((after - before).reshape(-1, 3)[:, :2], axis=1)
    assert 0 < np.sum(moved > 1e-3) < len(moved)  # the tool pushed some carrots, not all
    # the evaluation channel was read: V_true follows the true pile, V the calibrated image
    assert result["initial"]["V_true"] > 0 and result["final"]["V_true"] != result["initial"]["V_true"]
    assert abs(result["final"]["V"] - result["final"]["V_true"]) < 0.02
    assert result["arm_tracking"]["contact_samples"] > 100
    assert result["arm_tracking"]["max_contact_tracking_error_m"] < 0.02
    assert result["latency_image_to_push_s"]["count"] == 2


def test_the_command_stream_stayed_inside_its_bounds_and_answered_every_status(closed_loop):
    loop, result, *_ = closed_loop
    s = result["command_stream"]
    assert s["largest_step_fraction_of_bound"] <= 1.0 + 1e-9 and s["largest_step_rad"] > 0
    assert s["largest_acceleration_rad_s2"] <= WIDE.acceleration_limit * (1 + 1e-6)
    assert s["fraction_answered"] > 0.99  # lock-step: the robot waits for each answer
    assert s["commands"] > 2 * 4.0 / 0.005  # two push cycles of commands


def test_hostile_messages_are_rejected_by_their_reasons_and_the_run_goes_on(closed_loop):
    loop, result, *_, injected = closed_loop
    assert len(injected) == 2 and result["rejected_messages"]["status"] == {"joint count": 1}
    assert loop.rejections.last("status").startswith("an iiwa status of 188 bytes")
    # the camera's newest message is the one looked at: each of these was, before a good frame replaced it
    assert result["rejected_messages"]["camera"] == {"inflation": 1, "declared size": 1}


def test_no_image_for_longer_than_the_timeout_stops(controller):
    robot = Robot(camera_period=60.0)  # a camera that dies after the frame the loop starts on
    safety = dataclasses.replace(WIDE, image_timeout=1.0)
    with pytest.raises(
        HardwareFault, match=r"no valid camera image on PILE_CAMERA for \d+\.\d+ s \(limit 1\.0 s\)"
    ) as caught:
        run(controller, robot, safety=safety)
    assert caught.value.result["partial"] is True and caught.value.result["steps"] == []
    assert caught.value.result["wall_seconds_per_push"] is None


def test_a_camera_that_never_gives_a_usable_image_stops_through_its_watchdog_with_the_last_reason(controller):
    """Frames keep coming, none usable (an empty image array, then 0 x 0 images): the
    camera watchdog stops the run (exit 3 under pile-drake), naming the last rejection,
    not a size error of the first frame looked at."""
    empty = lcmt_image_array()
    empty.num_images, empty.images = 0, []
    zero = edited(image_bytes(640, 480, compress=False)[0], width=0, height=0, row_stride=0, size=0, data=b"")
    sent = []

    def broken_camera(robot):
        if not sent or robot.time > sent[-1] + 0.1:
            robot.lcm.Publish("PILE_CAMERA", empty.encode() if len(sent) < 3 else zero)
            sent.append(robot.time)

    safety = dataclasses.replace(WIDE, image_timeout=1.0)
    with pytest.raises(
        HardwareFault, match=r"no valid camera image on PILE_CAMERA .* rejected, the last being"
    ) as caught:
        run(controller, Robot(camera_period=60.0, on_step=broken_camera), safety=safety)
    assert len(sent) > 3 and "0x0" in str(caught.value)
    assert caught.value.result["partial"] is True and caught.value.result["steps"] == []
    assert sum(caught.value.result["rejected_messages"]["camera"].values()) >= 3


def test_a_calibration_for_another_image_size_stops_the_run_naming_both_sizes(controller):
    c = dataclasses.replace(controller, calibration=dataclasses.replace(controller.calibration, image_size=(1280, 960)))
    with pytest.raises(
        HardwareFault, match="rejected, the last being a 640x480 camera image; the calibration is for 1280x960"
    ) as caught:
        run(c, Robot(), safety=dataclasses.replace(WIDE, image_timeout=1.0))
    assert caught.value.result["rejected_messages"]["camera"]["image size"] >= 1


def test_ctrl_c_brakes_holds_and_returns_the_pushes_finished(controller):
    def interrupt(robot):
        if robot.stream.finished >= 1 and robot.stream.playing and not robot.quiet.is_set():
            robot.quiet.set()  # one interrupt, then the robot keeps running in the main loop below
            _thread.interrupt_main()

    robot = Robot(on_step=interrupt)
    loop, result = run(controller, robot, pushes=3)
    assert result["partial"] is True and len(result["steps"]) == 1
    assert loop.stream.fault is None  # Ctrl-C is not a fault
    s = result["command_stream"]
    assert s["largest_step_fraction_of_bound"] <= 1.0 + 1e-9


def test_a_robot_that_goes_quiet_mid_push_stops_the_run_with_its_reason(controller):
    def die(robot):
        if robot.stream.finished >= 1 and robot.stream.playing:
            robot.quiet.set()

    safety = dataclasses.replace(WIDE, status_timeout=0.5)
    with pytest.raises(HardwareFault, match="no iiwa status on IIWA_STATUS for 0.5") as caught:
        run(controller, Robot(on_step=die), pushes=3, safety=safety)
    result = caught.value.result
    assert len(result["steps"]) == 1 and result["stopped"].startswith("no iiwa status")
    assert result["max_status_gap_s"] >= 0.5  # the gap that caused the stop is in the record

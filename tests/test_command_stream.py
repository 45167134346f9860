"""CommandStream against the steady fake driver over memq:// (one process, one DrakeLcm):
every status answered from the stream's own thread, trajectories played without a jump,
the hold and the stop's braking inside the limits, hostile statuses rejected or stopping
the run, the watchdogs on what the arm sees, and a 2 s planner that stalls nothing."""

import threading
import time

import numpy as np
import pytest
from pydrake.lcm import DrakeLcm
from pydrake.trajectories import PiecewisePolynomial

from pile_drake.hardware.command_stream import CommandStream, SampledTrajectory
from pile_drake.hardware.config import HardwareSafety
from pile_drake.hardware.fake_driver import FakeIiwaDriver, status_message
from pile_drake.hardware.joint_limits import JointLimits
from pile_drake.hardware.safety_layer import SafetyLayer

LOWER = -np.array([2.96706, 2.0944, 2.96706, 2.0944, 2.96706, 2.0944, 3.05433])
VELOCITY = np.array([1.48353, 1.48353, 1.74533, 1.309, 2.26893, 2.35619, 2.35619])
LIMITS = JointLimits(LOWER, -LOWER, VELOCITY, margin=0.02, velocity_fraction=0.95, acceleration=100.0, period=0.005)
Q0 = np.array([1.5708, 0.5, 0.0, -1.5, 0.0, 1.1, 0.0])
# the watchdogs judge a clock the tests move; they are tested by moving it on purpose
PATIENT = HardwareSafety(status_timeout=60.0, command_timeout=60.0, hold_time=0.0)


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def Plan(q0, delta, duration):
    """A rest-to-rest move of every joint by ``delta`` over ``duration`` s, as the stream plays it."""
    q0 = np.asarray(q0, dtype=float)
    zero = np.zeros((len(q0), 1))
    cubic = PiecewisePolynomial.CubicHermite(
        [0.0, duration], np.column_stack([q0, q0 + delta]), np.hstack([zero, zero])
    )
    return SampledTrajectory.of(lambda t: cubic.value(t).ravel(), duration, 0.005)


def wait_for(condition, timeout=5.0):
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.0005)


class Rig:
    """The stream and a fake driver on one memq:// DrakeLcm; the test publishes statuses one
    at a time and waits for each answer (nothing here depends on how busy the machine is)."""

    def __init__(self, safety=PATIENT, clock=None):
        self.lcm = DrakeLcm("memq://")
        self.clock = clock or FakeClock()
        self.driver = FakeIiwaDriver(self.lcm, Q0, step_bound=LIMITS.step_bound, clock=self.clock)
        self.stream = CommandStream(self.lcm, SafetyLayer(LIMITS), safety, clock=self.clock)
        self.stream.start()

    def tick(self, n=1, dt=0.005):
        for _ in range(n):
            answered = self.driver.log.commands
            self.clock.t += dt
            self.driver.t += dt - self.driver.period
            self.driver.step()
            wait_for(lambda answered=answered: self.driver.log.commands > answered or self.stream.ended.is_set())

    def publish(self, msg):
        """A status from somewhere else than the driver; waits until it was handled."""
        handled = self.stream.log.statuses + self.stream.rejections.count()
        self.lcm.Publish("IIWA_STATUS", msg if isinstance(msg, bytes) else msg.encode())
        wait_for(lambda: self.stream.log.statuses + self.stream.rejections.count() > handled or self.stream.fault)

    def close(self):
        self.stream.stop()
        self.stream.join(5.0)

    def commands(self):
        return self.driver.log.positions()


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def assert_safe(rig):
    """Every command the driver got: inside the limits less the margin, no step above the
    per-cycle bound, no change of step above the acceleration bound."""
    q = rig.commands()
    assert len(q) > 0
    assert np.all(q >= LIMITS.lower + LIMITS.margin - 1e-12) and np.all(q <= LIMITS.upper - LIMITS.margin + 1e-12)
    steps = np.diff(q, axis=0)
    assert np.all(np.abs(steps) <= LIMITS.step_bound + 1e-12), np.abs(steps).max(axis=0)
    assert np.all(np.abs(np.diff(steps, axis=0)) <= LIMITS.step_change_bound + 1e-9)


def test_every_status_is_answered_with_its_time_holding_where_the_arm_is(rig):
    rig.tick(20)
    log = rig.driver.log
    assert log.commands == 20 and log.answered == 20
    assert [u for _, u, _ in log.recent] == [round(5000 * (k + 1)) for k in range(20)]
    np.testing.assert_allclose(rig.commands(), np.tile(Q0, (20, 1)))
    np.testing.assert_allclose(rig.stream.hold_position(), Q0)


def test_a_trajectory_plays_one_period_per_command_from_the_hold_and_ends_at_rest(rig):
    rig.tick(2)
    plan = Plan(Q0, 0.05, 0.5)
    rig.stream.play(plan)
    rig.tick(110)
    assert rig.stream.finished == 1 and not rig.stream.playing
    q = rig.commands()
    np.testing.assert_allclose(q[2], Q0)  # the first command of the plan is where the arm was held
    np.testing.assert_allclose(q[2 + 100], Q0 + 0.05)  # 0.5 s of plan in 100 commands
    np.testing.assert_allclose(q[-1], Q0 + 0.05)  # then it holds the end
    assert_safe(rig)


def test_a_late_status_never_makes_the_plan_leap_ahead(rig):
    rig.tick(2)
    rig.stream.play(Plan(Q0, 0.05, 0.5))
    rig.tick(10)
    rig.tick(1, dt=0.1)  # a status 100 ms after the last (e.g. the controller's host stalled)
    rig.tick(5)
    q = rig.commands()
    np.testing.assert_allclose(q[-6], Plan(Q0, 0.05, 0.5).q(10 * 0.005))  # one period on, not 20
    assert_safe(rig)


def test_a_trajectory_that_does_not_start_where_the_arm_is_held_is_refused(rig):
    rig.tick(2)
    with pytest.raises(ValueError, match="starts .* from where the arm is held"):
        rig.stream.play(Plan(Q0 + 0.01, 0.05, 0.5))
    rig.stream.play(Plan(Q0, 0.05, 0.5))
    with pytest.raises(RuntimeError, match="already playing"):
        rig.stream.play(Plan(Q0, 0.05, 0.5))


def test_a_command_that_fails_the_layer_is_not_sent_the_arm_brakes_and_the_run_stops(rig):
    rig.tick(2)
    # fast enough to pass the step bound mid-way: 0.5 rad in 0.3 s
    rig.stream.play(Plan(Q0, 0.5, 0.3))
    rig.tick(80)
    assert rig.stream.fault and "refused" in rig.stream.fault and "steps" in rig.stream.fault, rig.stream.fault
    q = rig.commands()
    assert np.all(np.abs(q[-1] - q[-2]) < 1e-12)  # braked to rest and holding
    assert np.all(np.abs(q[-1] - Q0) < 0.5)  # well short of where the plan was going
    assert_safe(rig)


@pytest.mark.parametrize(
    "data, kind",
    [
        (status_message(5000, Q0).encode()[:-9], "truncated"),
        (np.random.default_rng(0).bytes(len(status_message(5000, Q0).encode())), "garbage"),
        (status_message(5000, Q0[:6]).encode(), "joint count"),
        (status_message(5000, np.r_[Q0[:6], np.nan]).encode(), "non-finite"),
        (b"\0" * 10_000_000, "oversized"),
    ],
    ids=["truncated", "garbage", "6 joints", "NaN", "huge"],
)
def test_a_malformed_status_is_rejected_by_its_reason_and_the_stream_goes_on(rig, data, kind):
    rig.tick(3)
    rig.publish(data)
    rig.tick(3)
    assert rig.stream.fault is None
    assert rig.stream.rejections.as_dict()["status"] == {kind: 1}
    assert rig.driver.log.commands == 6
    assert_safe(rig)


def moved(q, joint=0, by=0.0):
    q = np.array(q, dtype=float)
    q[joint] += by
    return q


@pytest.mark.parametrize(
    "make, words",
    [
        (
            lambda d: status_message(round(d.t * 1e6) + 5000, moved(d.q, 0, 5.637 - d.q[0])),
            "joint 1 is measured at +5.6370",
        ),
        (lambda d: status_message(round(d.t * 1e6) + 5000, moved(d.q, 3, 0.3)), "joint 4 measured 0.3000 rad"),
        (lambda d: status_message(round(d.t * 1e6) - 100_000, d.q), "went back in time"),
        (lambda d: status_message(round(d.t * 1e6), moved(d.q, 2, 1e-3)), "a second source"),
    ],
    ids=["out of limits", "jumping", "back in time", "second source"],
)
def test_a_hostile_status_stops_the_run_and_the_hold_stays_inside_the_limits(rig, make, words):
    rig.tick(2)
    rig.stream.play(Plan(Q0, 0.2, 1.0))
    rig.tick(40)  # moving
    rig.publish(make(rig.driver))
    rig.tick(40)
    assert rig.stream.fault and words in rig.stream.fault, rig.stream.fault
    q = rig.commands()
    np.testing.assert_allclose(q[-1], q[-2])  # braked, then held at the last safe command
    assert np.all(np.abs(q - Q0) <= 0.2 + 1e-9)  # never where the hostile status said
    assert_safe(rig)


def test_an_earlier_status_sent_again_is_passed_over_not_taken_for_a_second_robot(rig):
    """A lock-step robot whose own newest status had not come back resends an earlier one:
    the same bytes as a status the stream has seen. It is neither a stop nor answered
    again; an earlier time with other positions still stops the run."""
    rig.tick(2)
    rig.stream.play(Plan(Q0, 0.2, 1.0))
    rig.tick(10)
    commands = rig.driver.log.commands
    rig.clock.t += 0.005
    sent = rig.driver.step()  # a status as it went out, kept
    wait_for(lambda: rig.driver.log.commands > commands)
    rig.tick(2)
    commands = rig.driver.log.commands
    rig.lcm.Publish("IIWA_STATUS", sent.encode())  # (the log counts a status once: wait on the stream's count)
    wait_for(lambda: rig.stream.replayed_statuses == 1 or rig.stream.fault)
    rig.tick(5)
    assert rig.stream.fault is None and rig.stream.replayed_statuses == 1
    assert rig.stream.summary()["replayed_statuses"] == 1  # the run's figures say so
    assert rig.driver.log.commands == commands + 5  # the replay was not answered
    rig.publish(status_message(sent.utime, moved(sent.joint_position_measured, 1, 1e-4)))
    rig.tick(2)
    assert rig.stream.fault and "went back in time" in rig.stream.fault


def test_a_flood_of_statuses_stops_the_run(rig):
    rig.tick(2)
    t = round(rig.driver.t * 1e6)
    for k in range(1, 400):  # 400 statuses within 0.4 s of robot time
        rig.publish(status_message(t + 1000 * k, rig.driver.q))
        if rig.stream.fault:
            break
    assert "statuses within 1 s of robot time" in rig.stream.fault
    assert_safe(rig)


def test_no_status_for_longer_than_the_timeout_stops_and_nothing_is_sent_after_the_hold():
    rig = Rig(HardwareSafety(status_timeout=0.1, command_timeout=60.0, hold_time=0.0))
    try:
        rig.tick(5)
        rig.clock.t += 0.2  # the robot goes quiet for 0.2 s
        wait_for(lambda: rig.stream.fault is not None)
        assert rig.stream.fault.startswith("no iiwa status on IIWA_STATUS for 0.2")
        assert rig.stream.quiet_at_stop == pytest.approx(0.2, abs=1e-9)
    finally:
        rig.close()


def test_a_stall_of_the_stream_itself_is_a_stop():
    rig = Rig(HardwareSafety(status_timeout=60.0, command_timeout=0.05, hold_time=0.0))
    try:
        rig.tick(5)
        rig.tick(1, dt=0.08)  # 80 ms between two commands, though statuses arrived
        assert "the command stream stalled: 0.080 s between commands" in rig.stream.fault
        assert_safe(rig)
    finally:
        rig.close()


def test_camera_and_truth_keep_only_the_newest_and_an_oversized_image_is_dropped():
    lcm = DrakeLcm("memq://")
    stream = CommandStream(lcm, SafetyLayer(LIMITS), PATIENT, image_limit=1000, clock=FakeClock())
    stream.start()
    try:
        for data in (b"a" * 10, b"b" * 20, b"c" * 5000):
            lcm.Publish("PILE_CAMERA", data)
        lcm.Publish("PILE_TRUTH", b"t")
        wait_for(lambda: stream.truth is not None and stream.rejections.count("camera") == 1)
        assert stream.camera.data == b"b" * 20 and stream.camera.count == 2
        assert stream.rejections.as_dict()["camera"] == {"oversized": 1}
    finally:
        stream.stop()
        stream.join(5.0)


def test_a_planner_that_takes_2_s_stalls_no_command_at_a_steady_200_hz():
    """The driver publishes at 200 Hz of wall time from its own thread while the main thread
    computes for 2 s in Python (it holds the interpreter as a planner does) and then hands
    a trajectory over. The figures are loose (a loaded test machine); the benchmark measures."""
    import sys

    lcm = DrakeLcm("memq://")
    driver = FakeIiwaDriver(lcm, Q0, step_bound=LIMITS.step_bound)
    stream = CommandStream(lcm, SafetyLayer(LIMITS), HardwareSafety(status_timeout=1.0, command_timeout=1.0))
    switch = sys.getswitchinterval()
    sys.setswitchinterval(0.0005)
    stream.start()
    driver.start()
    try:
        assert stream.wait_started(2.0)
        end = time.monotonic() + 2.0
        x = 0
        while time.monotonic() < end:  # the slow planner
            x += 1
        stream.play(Plan(stream.hold_position(), 0.1, 0.5))
        wait_for(lambda: stream.finished == 1)
        time.sleep(0.05)
    finally:
        driver.stop()
        stream.stop()
        stream.join(5.0)
        sys.setswitchinterval(switch)
    s = driver.log.summary()
    print(s)
    assert stream.fault is None, stream.fault
    assert s["commands"] > 400 and s["fraction_answered"] > 0.9, s
    assert s["largest_step_fraction_of_bound"] <= 1.0 + 1e-9, s
    assert s["longest_command_gap_s"] < 0.2, s
    thread_names = {t.name for t in threading.enumerate()}
    assert "iiwa-command-stream" not in thread_names  # the stream ended after its hold

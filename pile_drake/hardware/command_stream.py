"""CommandStream: the loop that answers every iiwa status, whatever the controller is doing.

The iiwa driver publishes a status every 5 ms and expects a position command back for
each one. Deciding on an image and planning a push take from a few hundred milliseconds to
seconds, so they must never sit between a status and its answer. The stream is a thread
of its own that does nothing else:

- it handles every LCM message that has arrived, decoding each inside the gate
  (:mod:`~pile_drake.hardware.message_decoding`: a malformed one is counted by its reason
  and dropped), and answers only the **newest** status, never a stale one;
- it checks every status against the one before: time that goes back, a position that
  moves further than the arm can in the interval, two statuses of one time that differ
  (a second source), more statuses per second of robot time than the driver sends (a
  flood), a measured position outside the joint limits: each stops the run;
- it plays the current trajectory, one nominal period of plan time per command (a late
  status never makes the plan leap ahead), or holds the last *safe* command when it has
  none; the controller hands over a new trajectory that must start where the stream is
  holding (:meth:`CommandStream.play`);
- every command, the hold and a stop's braking included, passes the one
  :class:`~pile_drake.hardware.safety_layer.SafetyLayer` before it is sent; a refused
  command is not sent and stops the run;
- its watchdogs measure what the arm sees: time since the last status *received* and the
  gap since the last command *sent*;
- on a stop it brakes to rest within the acceleration limits and holds there for
  ``hold_time``, answering every status, then ends.

The controller (the main thread) reads the newest status, images and truth from it, and
waits on it; it never handles LCM itself. Only this thread calls ``HandleSubscriptions``:
it polls with a zero timeout and sleeps between polls, because ``DrakeLcm`` keeps the
Python interpreter's lock while it waits.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np
from drake import lcmt_iiwa_command

from .command_log import CommandLog
from .config import HardwareSafety, LcmChannels
from .message_decoding import MessageRejected, RejectionLog, decode_status
from .safety_layer import SafetyLayer, sample_times

log = logging.getLogger("pile_drake.hardware")

#: How long the stream sleeps between looks at the socket (s): a tenth of a status period.
POLL = 0.0005
#: The most messages handled before the newest status is answered.
DRAIN = 1000


def raise_thread_priority() -> str:
    """Give the calling thread the scheduler's preference a driver's stream needs: a nice of
    -10 where the process may (root), else nothing. Returns what it got, for the result.
    Not a real-time policy: a thread that may run flat out (a lock-step simulation, a
    flood of messages) must never be able to starve the machine."""
    import os

    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), -10)
        return "nice -10"
    except (AttributeError, OSError):
        return "normal (no permission to raise it)"


@dataclass
class Received:
    """The newest message of a channel as it arrived: its bytes, its count on the
    channel and the wall time (s) it arrived."""

    data: bytes
    count: int
    wall: float


class SampledTrajectory:
    """The commands a trajectory ``q_of(tau)`` gives over ``[0, end]``, one per ``period``
    (and the last at ``end`` itself): exactly what the stream sends, what the safety layer
    checked, and small enough to hand to another process."""

    def __init__(self, samples, period: float):
        self.samples = np.asarray(samples, dtype=float)
        self.period = float(period)
        self.taus = np.arange(len(self.samples)) * self.period  # plan times; of() keeps the real last one
        if self.samples.ndim != 2 or len(self.samples) < 1 or not np.all(np.isfinite(self.samples)):
            raise ValueError(f"a trajectory needs finite (K, joints) samples, got shape {self.samples.shape}")

    @classmethod
    def of(cls, q_of, end: float, period: float) -> SampledTrajectory:
        taus = sample_times(end, period)
        sampled = cls(np.array([np.asarray(q_of(float(t)), dtype=float).ravel() for t in taus]), period)
        sampled.taus = taus
        return sampled

    def end_time(self) -> float:
        return (len(self.samples) - 1) * self.period

    def q(self, tau: float) -> np.ndarray:
        return self.samples[min(max(round(tau / self.period), 0), len(self.samples) - 1)]


class NewestMessages:
    """The newest camera image and truth message on ``lcm``, kept as bytes as they arrive
    (the controller decodes what it uses); a camera message larger than ``image_limit``
    bytes, larger than any valid one, is rejected here, unread."""

    def __init__(self, lcm, channels: LcmChannels, image_limit: int | None, rejections: RejectionLog, clock):
        self.image_limit = image_limit
        self.rejections = rejections
        self.clock = clock
        self.camera: Received | None = None
        self.truth: Received | None = None
        self._counts = {"camera": 0, "truth": 0}
        lcm.Subscribe(channels.camera, lambda data: self._on("camera", data))
        lcm.Subscribe(channels.truth, lambda data: self._on("truth", data))

    def _on(self, channel: str, data: bytes) -> None:
        self._counts[channel] += 1
        if channel == "camera" and self.image_limit is not None and len(data) > self.image_limit:
            self.rejections.reject(
                "camera",
                MessageRejected(
                    "oversized",
                    f"a camera message of {len(data)} bytes (at most {self.image_limit} for the calibration)",
                ),
            )
            return
        setattr(self, channel, Received(data, self._counts[channel], self.clock()))


@dataclass
class _Playing:
    plan: SampledTrajectory
    end: float
    contact: tuple[float, float] | None
    tau: float = -1.0  # plan time of the last command; -1 until its first


class CommandStream:
    """Answers every status on ``lcm`` (a ``DrakeLcm``) through ``layer``. ``safety`` holds
    the watchdogs and the hold time; ``image_limit`` (bytes) is the largest camera
    message kept (larger ones are rejected as they arrive); ``tool_point(q)`` (m, in the
    board frame), when given, measures tracking during a trajectory's contact window. With
    ``inbox``, it also keeps the newest camera and truth messages (:attr:`camera`,
    :attr:`truth`). ``wait_ms`` > 0 waits on the socket that long per look instead of
    sleeping between looks (it answers a status as it arrives), but keeps the
    interpreter's lock while it waits: only for a process of its own."""

    def __init__(
        self,
        lcm,
        layer: SafetyLayer,
        safety: HardwareSafety = HardwareSafety(),
        channels: LcmChannels = LcmChannels(),
        image_limit: int | None = None,
        rejections: RejectionLog | None = None,
        tool_point=None,
        clock=time.monotonic,
        inbox: bool = True,
        wait_ms: int = 0,
    ):
        safety.validate()
        self.wait_ms = int(wait_ms)
        self.lcm = lcm
        self.layer = layer
        self.limits = layer.limits
        self.safety = safety
        self.channels = channels
        self.image_limit = image_limit
        self.rejections = rejections if rejections is not None else RejectionLog()
        self.tool_point = tool_point
        self.clock = clock
        self.period = layer.period
        self.log = CommandLog(self.limits.step_bound)
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._quit = threading.Event()
        self._answered_first = threading.Event()
        self.ended = threading.Event()
        # the newest accepted status and the one being answered
        self._status = None  # (utime, measured)
        self._status_wall = float("nan")
        self._pending = None
        self._recent_utimes: deque = deque()
        # The statuses seen in the last second of robot time, exactly: a status that goes
        # back in time but repeats one of them byte for byte is the robot sending an earlier
        # status again (a lock-step robot whose own newest one had not come back), not a
        # second source; it is passed over, neither a stop nor answered again.
        self._recent_statuses: deque = deque()
        self.replayed_statuses = 0
        self._answered_utime = None
        # the commands
        self._q1 = self._q2 = None
        self._playing: _Playing | None = None
        self.finished = 0
        self._command_wall = float("nan")
        # a stop: its reason and when the hold began
        self.fault: str | None = None
        self._stop_wall = float("nan")
        self.quiet_at_stop = 0.0  # s without a status when the stop came
        self.max_tracking_error = 0.0
        self.tracking_samples = 0
        self.priority = "not started"
        lcm.Subscribe(channels.status, self._on_status)
        self.inbox = NewestMessages(lcm, channels, image_limit, self.rejections, clock) if inbox else None

    @property
    def camera(self) -> Received | None:
        return self.inbox.camera

    @property
    def truth(self) -> Received | None:
        return self.inbox.truth

    # -- what the controller calls -------------------------------------------------------
    def start(self) -> None:
        """Start answering statuses, from a thread of its own."""
        self._thread = threading.Thread(target=self._run, name="iiwa-command-stream", daemon=True)
        self._thread.start()

    @property
    def started(self) -> bool:
        """True once the first status has been answered."""
        return self._answered_first.is_set()

    def wait_started(self, timeout: float) -> bool:
        return self._answered_first.wait(timeout)

    @property
    def robot_time(self) -> float:
        """The newest status's time (s), NaN before the first."""
        status = self._status
        return status[0] * 1e-6 if status is not None else float("nan")

    @property
    def answered_utime(self) -> int | None:
        """The ``utime`` of the newest status answered (None before the first)."""
        return self._answered_utime

    @property
    def measured(self) -> np.ndarray | None:
        status = self._status
        return None if status is None else status[1].copy()

    @property
    def playing(self) -> bool:
        return self._playing is not None

    def hold_position(self) -> np.ndarray | None:
        """The position the stream holds (the last command sent) while it plays nothing."""
        with self._lock:
            if self._playing is not None:
                raise RuntimeError("the stream is playing a trajectory; it holds nowhere yet")
            return None if self._q1 is None else self._q1.copy()

    def play(self, plan: SampledTrajectory, contact: tuple[float, float] | None = None) -> None:
        """Play ``plan`` from the next status on, one sample (one nominal period of plan
        time) per command. It must start at rest where the stream holds: ValueError
        otherwise (it would jump). ``contact`` (plan times) is the window whose tracking is
        measured."""
        if abs(plan.period - self.period) > 1e-12:
            raise ValueError(f"the trajectory is sampled every {plan.period} s, the stream's period is {self.period} s")
        end = plan.end_time()
        with self._lock:
            if self._playing is not None:
                raise RuntimeError("the stream is already playing a trajectory")
            if self._q1 is None:
                raise RuntimeError("the stream holds no position yet (no status answered)")
            gap = float(np.max(np.abs(np.asarray(plan.q(0.0)) - self._q1)))
            if gap > 1e-9:
                raise ValueError(f"the trajectory starts {gap:.2e} rad from where the arm is held")
            self._playing = _Playing(plan, end, contact)

    def stop(self, reason: str | None = None) -> None:
        """Brake to rest, hold for ``hold_time`` (answering every status) and end. A
        ``reason`` is recorded as the fault (the first one stands)."""
        with self._lock:
            self._begin_stop(reason)
        self._quit.set()

    def join(self, timeout: float | None = None) -> None:
        """Wait for the stream to end (after a :meth:`stop`)."""
        if self._thread is not None:
            self._thread.join(timeout)

    def summary(self) -> dict:
        """The command stream's figures (:meth:`CommandLog.summary`) and the thread's priority."""
        return {**self.log.summary(self.period), "priority": self.priority, "replayed_statuses": self.replayed_statuses}

    # -- the thread ------------------------------------------------------------------------
    def _run(self) -> None:
        self.priority = raise_thread_priority()
        try:
            while True:
                handled = self.lcm.HandleSubscriptions(self.wait_ms)
                while handled and handled < DRAIN and self.lcm.HandleSubscriptions(0) > 0:
                    handled += 1
                now = self.clock()
                pending, self._pending = self._pending, None
                if pending is not None:
                    self._answer(pending, now)
                self._watch(now)
                if self._quit.is_set() and self._held_long_enough(now):
                    break
                if not self.wait_ms:
                    time.sleep(POLL)
        except Exception as err:  # never die silently: a dead stream is a stop with its reason
            with self._lock:
                self._begin_stop(f"the command stream failed: {type(err).__name__}: {err}")
            log.exception("the command stream failed")
        finally:
            self.ended.set()

    def _held_long_enough(self, now: float) -> bool:
        return np.isfinite(self._stop_wall) and now - self._stop_wall >= self.safety.hold_time

    def _begin_stop(self, reason: str | None) -> None:
        """(with the lock) Record the stop; the next commands brake and hold."""
        if reason and self.fault is None:
            self.fault = reason
            log.error("stopping: %s", reason)
        if not np.isfinite(self._stop_wall):
            self._stop_wall = self.clock()
            if np.isfinite(self._status_wall):
                self.quiet_at_stop = self._stop_wall - self._status_wall
        self._playing = None

    def _on_status(self, data: bytes) -> None:
        now = self.clock()
        try:
            msg = decode_status(data, self.limits.num_joints)
        except MessageRejected as err:
            self.rejections.reject("status", err)
            return
        utime = int(msg.utime)
        q = np.asarray(msg.joint_position_measured, dtype=float)
        if self._answered_first.is_set():  # what queued before the stream began is not a status missed
            self.log.status(now, utime)
        with self._lock:
            if self._is_replay(utime, q):
                self.replayed_statuses += 1
                return
            if self.fault is None:
                reason = self._judge_status(utime, q)
                if reason:
                    self._begin_stop(reason)
            if self.fault is None or self._status is None:
                self._status = (utime, q)
            self._status_wall = now
            self._pending = self._status

    def _is_replay(self, utime: int, q: np.ndarray) -> bool:
        """(with the lock) Whether the status of ``utime`` measuring ``q`` is older than the
        newest and equal to one seen in the last second (:attr:`_recent_statuses`); else it
        is remembered as seen."""
        if self._status is not None and utime < self._status[0]:
            return any(u == utime and np.array_equal(v, q) for u, v in self._recent_statuses)
        recent = self._recent_statuses
        recent.append((utime, q.copy()))
        while recent and recent[0][0] <= utime - 1_000_000:
            recent.popleft()
        return False

    def _judge_status(self, utime: int, q: np.ndarray) -> str | None:
        """(with the lock) Why the status of ``utime`` measuring ``q`` stops the run, or None."""
        channel = self.channels.status
        reason = self.limits.check_measured(q)
        if reason:
            return f"{reason} (status of utime {utime} on {channel})"
        if self._status is None:
            return None
        last_utime, last_q = self._status
        if utime < last_utime:
            return (
                f"a status on {channel} went back in time, utime {utime} after {last_utime}: a second robot "
                f"on the channel, or a restarted driver"
            )
        moved = np.abs(q - last_q)
        if utime == last_utime:
            if np.any(moved > 0):
                return f"two statuses of utime {utime} on {channel} measure different positions: a second source"
            return None  # the same status again (a lock-step robot resends when no answer came)
        dt = (utime - last_utime) * 1e-6
        allowed = 2.0 * self.limits.velocity * dt + 2e-3  # the simulated arm overshoots its limits by half
        j = int(np.argmax(moved / allowed))
        if moved[j] > allowed[j]:
            return (
                f"joint {j + 1} measured {moved[j]:.4f} rad from the status {1000 * dt:.1f} ms before, farther than "
                f"the arm can move ({allowed[j]:.4f} rad): a jumping or second source on {channel}"
            )
        window = self._recent_utimes
        window.append(utime)
        while window and window[0] <= utime - 1_000_000:
            window.popleft()
        most = 1.5 / self.period
        if len(window) > most:
            return (
                f"{len(window)} statuses within 1 s of robot time on {channel} (the driver sends "
                f"{1 / self.period:.0f}): a flood or a second source"
            )
        return None

    def _answer(self, status, now: float) -> None:
        utime, measured = status
        with self._lock:
            dt = 0.0 if self._answered_utime is None else max(0.0, (utime - self._answered_utime) * 1e-6)
            q = self._next_command(dt, measured)
            if self.fault is None and np.isfinite(self._command_wall):
                gap = now - self._command_wall
                if gap > self.safety.command_timeout:
                    self._begin_stop(
                        f"the command stream stalled: {gap:.3f} s between commands (limit "
                        f"{self.safety.command_timeout} s)"
                    )
                    q = self._next_command(dt, measured)
            if not np.isfinite(self._stop_wall):
                reason = self.layer.check_command(q, self._q1, self._q2, measured)
                if reason:
                    self._begin_stop(f"a joint command was refused: {reason}")
                    q = self._next_command(dt, measured)
            if q is None:
                return  # stopped before any command: nothing safe to send but silence
            self._send(q, utime)
            self._track(q, measured)
            self._q2, self._q1 = (self._q1 if self._q1 is not None else q), q
            self._answered_utime = utime
            self._command_wall = now
        if not self._answered_first.is_set():
            self.log.status(now, utime)
        self.log.command(now, utime, q)
        self._answered_first.set()

    def _next_command(self, dt: float, measured) -> np.ndarray | None:
        """(with the lock) The command for a status ``dt`` s of robot time after the last one
        answered: the trajectory's next, the hold, or the next step of a stop."""
        if self._q1 is None:
            # the first command: stay where the arm is measured (unless stopped already)
            return None if np.isfinite(self._stop_wall) else measured.copy()
        if np.isfinite(self._stop_wall):
            # braking is bounded in step and acceleration by construction; it must also keep
            # the tool in its workspace, or it stops dead where it is
            q = self.layer.brake(self._q1, self._q2)
            return q if self.layer.check_command(q, self._q1) is None else self._q1.copy()
        playing = self._playing
        if playing is None:
            return self._q1.copy()  # the hold: the last safe command
        playing.tau = 0.0 if playing.tau < 0 else min(playing.tau + min(dt, self.period), playing.end)
        q = np.asarray(playing.plan.q(playing.tau), dtype=float)
        if playing.tau >= playing.end:
            self._playing = None
            self.finished += 1
        return q

    def _send(self, q: np.ndarray, utime: int) -> None:
        msg = lcmt_iiwa_command()
        msg.utime = utime
        msg.num_joints, msg.joint_position = len(q), [float(v) for v in q]
        msg.num_torques, msg.joint_torque = 0, []
        self.lcm.Publish(self.channels.command, msg.encode())

    def _track(self, q: np.ndarray, measured) -> None:
        """(with the lock) The tool's distance from where the command one status before put
        it (the arm answers a command one period late), during the contact window."""
        playing = self._playing
        if self.tool_point is None or playing is None or playing.contact is None or self._q1 is None:
            return
        if playing.contact[0] <= playing.tau <= playing.contact[1]:
            err = float(np.linalg.norm(self.tool_point(self._q1) - self.tool_point(measured)))
            self.max_tracking_error = max(self.max_tracking_error, err)
            self.tracking_samples += 1

    def _watch(self, now: float) -> None:
        """The status watchdog: time since the last status received."""
        if not self.started or np.isfinite(self._stop_wall):
            return
        quiet = now - self._status_wall
        if quiet > self.safety.status_timeout:
            with self._lock:
                self._begin_stop(
                    f"no iiwa status on {self.channels.status} for {quiet:.3f} s (limit {self.safety.status_timeout} s)"
                )

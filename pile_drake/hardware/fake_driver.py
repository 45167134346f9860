"""FakeIiwaDriver: a steady 200 Hz iiwa driver for tests, recording every command it gets.

A real iiwa driver publishes ``lcmt_iiwa_status`` every 5 ms whatever its controller is
doing, and the arm follows each position command a little late. The fake does the same
with no physics: the measured position follows the last command received through a
first-order lag (``lag`` s), and every command goes into a
:class:`~pile_drake.hardware.command_log.CommandLog`, so a test asserts on the command
stream itself: the steps, the gaps, the statuses answered.

:meth:`FakeIiwaDriver.step` publishes one status (a test drives time itself);
:meth:`FakeIiwaDriver.start` publishes at a steady 200 Hz of wall time from a thread of
its own, on an absolute schedule (a late tick does not shift the ones after it).
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status

from .command_log import CommandLog
from .config import LcmChannels

PERIOD = 0.005


def status_message(utime: int, measured, commanded=None, velocity=None) -> lcmt_iiwa_status:
    """A full iiwa status of ``len(measured)`` joints."""
    n = len(measured)
    msg = lcmt_iiwa_status()
    msg.utime, msg.num_joints = int(utime), n
    msg.joint_position_measured = [float(v) for v in measured]
    msg.joint_position_commanded = [float(v) for v in (measured if commanded is None else commanded)]
    msg.joint_position_ipo = list(msg.joint_position_commanded)
    msg.joint_velocity_estimated = [float(v) for v in (np.zeros(n) if velocity is None else velocity)]
    msg.joint_torque_measured = [0.0] * n
    msg.joint_torque_commanded = [0.0] * n
    msg.joint_torque_external = [0.0] * n
    return msg


class FakeIiwaDriver:
    """Statuses on ``channels.status`` of ``lcm`` every ``period`` s, the arm starting at
    ``q0`` and following the commands on ``channels.command`` with time constant ``lag``;
    ``step_bound`` (rad per joint) is what the recorded steps are measured against."""

    def __init__(
        self,
        lcm,
        q0,
        channels: LcmChannels = LcmChannels(),
        period: float = PERIOD,
        lag: float = 0.01,
        step_bound=None,
        clock=time.monotonic,
    ):
        self.lcm = lcm
        self.channels = channels
        self.period = period
        self.clock = clock
        self.q = np.asarray(q0, dtype=float).copy()
        self.q_commanded = self.q.copy()
        self._alpha = 1.0 - math.exp(-period / lag) if lag > 0 else 1.0
        self.t = 0.0
        self.log = CommandLog(step_bound)
        self.bad_commands = 0
        self.published = 0
        # statuses out when the first and the last command came: the window a controller ran in
        self.published_at_first_command = self.published_at_last_command = 0
        self._lock = threading.Lock()
        self._thread = None
        self._quit = threading.Event()
        self.paused = threading.Event()  # set: no statuses go out (a dead robot), the clock still runs
        lcm.Subscribe(channels.command, self._on_command)

    def _on_command(self, data: bytes) -> None:
        try:
            msg = lcmt_iiwa_command.decode(data)
            q = np.asarray(msg.joint_position, dtype=float)
        except (ValueError, IndexError, RuntimeError):
            self.bad_commands += 1
            return
        if q.shape != self.q.shape or not np.all(np.isfinite(q)):
            self.bad_commands += 1
            return
        if self.log.commands == 0:
            self.published_at_first_command = self.published
        self.published_at_last_command = self.published
        self.log.command(self.clock(), int(msg.utime), q)
        with self._lock:
            self.q_commanded = q

    def step(self) -> lcmt_iiwa_status:
        """Advance one period and publish the status (unless paused); returns it."""
        with self._lock:
            previous = self.q.copy()
            self.q = self.q + self._alpha * (self.q_commanded - self.q)
            self.t += self.period
            msg = status_message(round(self.t * 1e6), self.q, self.q_commanded, (self.q - previous) / self.period)
        if not self.paused.is_set():
            self.log.status(self.clock(), int(msg.utime))
            self.lcm.Publish(self.channels.status, msg.encode())
            self.published += 1
        return msg

    def start(self) -> None:
        """Publish at a steady ``period`` of wall time from a thread until :meth:`stop`."""
        self._quit.clear()
        self._thread = threading.Thread(target=self._run, name="fake-iiwa-driver", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        start, k = time.monotonic(), 0
        while not self._quit.is_set():
            k += 1
            delay = start + k * self.period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            self.step()

    def stop(self) -> None:
        self._quit.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None

"""CommandLog: what a command stream looked like from the arm's side.

The figures a lab checks before it lets software drive its iiwa, over every command in
the order it was sent (or received): the largest step between consecutive commands (rad,
and as a fraction of the per-cycle bound), the largest change of step (the acceleration
the commands ask for), the longest wall-clock gap between commands, and the fraction of
statuses that got an answer (a command carrying the status's ``utime``). The controller's
command stream keeps one, the steady fake driver keeps one of what it received, and the
benchmark's third process keeps one of what went over the wire; all three report
:meth:`CommandLog.summary`. Statistics are kept as running figures, so a long run costs
no memory; the last few commands are kept for tests to look at.
"""

from __future__ import annotations

import threading
from collections import deque

import numpy as np


class CommandLog:
    """Running figures of a command stream. ``step_bound`` (rad, per joint) is the per-cycle
    bound the steps are measured against; ``keep`` the number of recent commands kept."""

    def __init__(self, step_bound=None, keep: int = 4000, period_us: int | None = None):
        self.step_bound = None if step_bound is None else np.asarray(step_bound, dtype=float)
        # With period_us, steps and gaps count only between commands answering statuses one
        # period apart: a listener that lost a message on the wire (the recorder) must not
        # see the two steps around it as one.
        self.period_us = period_us
        self.unpaired = 0
        self.recent: deque = deque(maxlen=keep)  # (wall s, utime, q)
        self._lock = threading.Lock()
        self.commands = 0
        self.statuses = 0
        self.answered = 0
        self.largest_step = 0.0
        self.largest_step_fraction = 0.0
        self.largest_step_change = 0.0
        self.longest_gap = 0.0
        self.longest_status_gap = 0.0
        self._last = None  # (wall, utime, q, step)
        self._last_status_wall = None
        self._status_utimes: deque = deque(maxlen=64)
        self._answered_utimes: deque = deque(maxlen=64)

    def status(self, wall: float, utime: int) -> None:
        """A status was received at ``wall`` s (a status sent again, as a lock-step robot
        does when no answer came, counts once)."""
        with self._lock:
            if utime not in self._status_utimes:
                self._status_utimes.append(utime)
                self.statuses += 1
            if self._last_status_wall is not None:
                self.longest_status_gap = max(self.longest_status_gap, wall - self._last_status_wall)
            self._last_status_wall = wall

    def command(self, wall: float, utime: int, q) -> None:
        """A command answering the status of ``utime`` was sent (or received) at ``wall`` s."""
        q = np.asarray(q, dtype=float).copy()
        with self._lock:
            self.commands += 1
            if utime not in self._answered_utimes:
                self._answered_utimes.append(utime)
                self.answered += 1
            step = None
            last = self._last
            if last is not None and self.period_us is not None and abs(utime - last[1] - self.period_us) > 2:
                self.unpaired += 1
                last = None
            if last is not None:
                last_wall, _, last_q, last_step = last
                step = q - last_q
                self.longest_gap = max(self.longest_gap, wall - last_wall)
                size = float(np.max(np.abs(step)))
                self.largest_step = max(self.largest_step, size)
                if self.step_bound is not None:
                    self.largest_step_fraction = max(
                        self.largest_step_fraction, float(np.max(np.abs(step) / self.step_bound))
                    )
                if last_step is not None:
                    self.largest_step_change = max(self.largest_step_change, float(np.max(np.abs(step - last_step))))
            self._last = (wall, utime, q, step)
            self.recent.append((wall, utime, q))

    def positions(self) -> np.ndarray:
        """The recent commands' joint positions, (n, joints)."""
        with self._lock:
            return np.array([q for _, _, q in self.recent])

    def summary(self, period: float = 0.005) -> dict:
        """JSON-ready figures: commands, statuses, fraction answered, the largest step (rad
        and fraction of the bound), the largest step change (rad, and as an acceleration in
        rad/s² over ``period``), the longest gaps between commands and between statuses (s)."""
        with self._lock:
            return {
                "commands": self.commands,
                "statuses": self.statuses,
                "fraction_answered": self.answered / self.statuses if self.statuses else None,
                "largest_step_rad": self.largest_step,
                "largest_step_fraction_of_bound": self.largest_step_fraction if self.step_bound is not None else None,
                "step_bound_rad": None if self.step_bound is None else self.step_bound.tolist(),
                "largest_acceleration_rad_s2": self.largest_step_change / period**2,
                "longest_command_gap_s": self.longest_gap,
                "longest_status_gap_s": self.longest_status_gap,
                **({"unpaired_commands": self.unpaired} if self.period_us is not None else {}),
            }

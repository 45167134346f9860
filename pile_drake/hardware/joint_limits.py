"""The joint limits every command to a real arm is checked against before it is sent.

The iiwa driver expects one position command per status, every ``period`` (5 ms). A
command is refused if it is not finite, lies outside the position limits less a margin,
moves a joint further from the command before it than a fraction of its velocity limit
allows in one *nominal* period (not in the time since the last command: a controller that
stalled must not catch up in one jump), changes a joint's step by more than its
acceleration limit allows in one period (the second difference of three consecutive
commands), or lies further than ``max_deviation`` from where the arm measurably is. The
reason names the joint and the numbers, so the message a stopped robot prints says what
was wrong.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: The largest step between consecutive commands anything may ask for (rad), whatever
#: the velocity limits say.
MAX_STEP = 0.05


@dataclass(frozen=True)
class JointLimits:
    """Position limits ``lower``, ``upper`` (rad), velocity limits ``velocity`` (rad/s),
    acceleration limits ``acceleration`` (rad/s², one per joint or one for all), the
    ``margin`` (rad) a command keeps from each position limit, the ``velocity_fraction``
    of the velocity limit it may use, the largest allowed distance ``max_deviation`` (rad)
    between a command and the measured position, and the driver's nominal ``period`` (s)."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    margin: float = 0.02
    velocity_fraction: float = 1.0
    max_deviation: float = 0.5
    acceleration: np.ndarray | float = np.inf
    period: float = 0.005

    def __post_init__(self):
        lo, hi, v = (np.asarray(a, dtype=float).ravel() for a in (self.lower, self.upper, self.velocity))
        if not (len(lo) == len(hi) == len(v)) or len(lo) == 0:
            raise ValueError(
                f"joint limits need one lower, upper and velocity limit per joint, got {len(lo)}, "
                f"{len(hi)} and {len(v)}"
            )
        if np.any(hi - lo <= 2 * self.margin) or np.any(v <= 0) or not np.all(np.isfinite(np.r_[lo, hi, v])):
            raise ValueError("joint limits must be finite, upper - lower above twice the margin, velocities positive")
        if not 0 < self.velocity_fraction <= 1:
            raise ValueError(f"velocity_fraction must be in (0, 1], got {self.velocity_fraction}")
        if not self.max_deviation > 0:
            raise ValueError(f"max_deviation must be positive, got {self.max_deviation}")
        a = np.broadcast_to(np.asarray(self.acceleration, dtype=float), lo.shape).copy()
        if np.any(np.isnan(a)) or np.any(a <= 0):
            raise ValueError(f"acceleration limits must be positive, got {a.tolist()}")
        if not 0 < self.period < 1:
            raise ValueError(f"the command period must be in (0, 1) s, got {self.period}")
        for name, value in (("lower", lo), ("upper", hi), ("velocity", v), ("acceleration", a)):
            object.__setattr__(self, name, value)

    @property
    def num_joints(self) -> int:
        return len(self.lower)

    @property
    def step_bound(self) -> np.ndarray:
        """The largest change (rad) of each joint between consecutive commands: its allowed
        speed over one nominal period, and never above :data:`MAX_STEP`."""
        return np.minimum(self.velocity_fraction * self.velocity * self.period, MAX_STEP)

    @property
    def step_change_bound(self) -> np.ndarray:
        """The largest change (rad) of each joint's step from one command to the next: its
        acceleration limit over one nominal period squared."""
        return self.acceleration * self.period**2

    def inside(self, q) -> np.ndarray:
        """``q`` clipped into the position limits less the margin."""
        return np.clip(q, self.lower + self.margin, self.upper - self.margin)

    def check(self, q, q_previous=None, q_before=None, q_measured=None) -> str | None:
        """None if the command ``q`` is safe to send, else why not (one line).

        ``q_previous`` (the command sent one period before) enables the step check,
        ``q_before`` (the one before that) the acceleration check, ``q_measured`` the
        deviation check."""
        q = np.asarray(q, dtype=float).ravel()
        if q.shape != self.lower.shape:
            return f"the command has {q.size} joint positions, the arm has {self.num_joints}"
        if not np.all(np.isfinite(q)):
            return f"the command is not finite: {np.round(q, 4).tolist()}"
        lo, hi = self.lower + self.margin, self.upper - self.margin
        bad = np.flatnonzero((q < lo) | (q > hi))
        if len(bad):
            j = int(bad[0])
            return (
                f"joint {j + 1} command {q[j]:+.4f} rad is outside its limits less the {self.margin} rad margin "
                f"[{lo[j]:+.4f}, {hi[j]:+.4f}]"
            )
        if q_previous is not None:
            step = q - np.asarray(q_previous, dtype=float).ravel()
            j = int(np.argmax(np.abs(step) / self.step_bound))
            if abs(step[j]) > self.step_bound[j] * (1 + 1e-9):
                return (
                    f"joint {j + 1} command steps {abs(step[j]):.4f} rad from the last one, above its "
                    f"{self.step_bound[j]:.4f} rad per {1000 * self.period:g} ms ({self.velocity_fraction:g} of "
                    f"its velocity limit)"
                )
            if q_before is not None:
                change = step - (np.asarray(q_previous, dtype=float).ravel() - np.asarray(q_before, dtype=float))
                j = int(np.argmax(np.abs(change) / self.step_change_bound))
                if abs(change[j]) > self.step_change_bound[j] * (1 + 1e-9):
                    return (
                        f"joint {j + 1} command accelerates at {abs(change[j]) / self.period**2:.1f} rad/s², above "
                        f"its {self.acceleration[j]:g} rad/s² limit"
                    )
        if q_measured is not None:
            gap = np.abs(q - np.asarray(q_measured, dtype=float).ravel())
            j = int(np.argmax(gap))
            if gap[j] > self.max_deviation:
                return (
                    f"joint {j + 1} command is {gap[j]:.3f} rad from the measured position "
                    f"(at most {self.max_deviation} rad allowed)"
                )
        return None

    def check_measured(self, q) -> str | None:
        """None if the measured position ``q`` is finite and inside the position limits
        themselves (no margin), else why not: an arm measured outside them is a stop."""
        q = np.asarray(q, dtype=float).ravel()
        if q.shape != self.lower.shape or not np.all(np.isfinite(q)):
            return f"the measured position is not {self.num_joints} finite joint angles: {q.tolist()}"
        bad = np.flatnonzero((q < self.lower) | (q > self.upper))
        if len(bad):
            j = int(bad[0])
            return (
                f"joint {j + 1} is measured at {q[j]:+.4f} rad, outside its limits "
                f"[{self.lower[j]:+.4f}, {self.upper[j]:+.4f}]"
            )
        return None

    def brake(self, q_previous, q_before) -> np.ndarray:
        """The next command of a stop from the last two commands sent: each joint's step
        shrinks by at most its acceleration limit allows, so the arm comes to rest without
        a jump, and stays inside the position limits less the margin. Repeated, it
        converges on rest (the step reaches zero)."""
        q1 = np.asarray(q_previous, dtype=float).ravel()
        step = q1 - np.asarray(q_before, dtype=float).ravel()
        step = np.clip(step, -self.step_bound, self.step_bound)
        slower = np.sign(step) * np.maximum(np.abs(step) - self.step_change_bound, 0.0)
        return self.inside(q1 + slower)

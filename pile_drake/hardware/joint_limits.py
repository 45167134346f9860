"""The joint limits every command to a real arm is checked against before it is sent.

A command is refused if it is not finite, lies outside the position limits less a margin,
asks a joint to move faster than a fraction of its velocity limit since the command
before it, or lies further than ``max_deviation`` from where the arm measurably is (a
plan computed from a stale or wrong joint state). The reason names the joint and the
numbers, so the message a stopped robot prints says what was wrong.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class JointLimits:
    """Position limits ``lower``, ``upper`` (rad), velocity limits ``velocity`` (rad/s),
    the ``margin`` (rad) a command keeps from each position limit, the
    ``velocity_fraction`` of the velocity limit it may use, and the largest allowed
    distance ``max_deviation`` (rad) between a command and the measured position."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    margin: float = 0.02
    velocity_fraction: float = 1.0
    max_deviation: float = 0.5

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
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "velocity", v)

    @property
    def num_joints(self) -> int:
        return len(self.lower)

    def check(self, q, q_previous=None, dt: float | None = None, q_measured=None) -> str | None:
        """None if the command ``q`` is safe to send, else why not (one line).

        ``q_previous`` (the command sent ``dt`` s before) enables the velocity check,
        ``q_measured`` the deviation check."""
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
        if q_previous is not None and dt is not None and dt > 0:
            speed = np.abs(q - np.asarray(q_previous, dtype=float).ravel()) / dt
            allowed = self.velocity_fraction * self.velocity
            bad = np.flatnonzero(speed > allowed)
            if len(bad):
                j = int(bad[0])
                return (
                    f"joint {j + 1} command moves at {speed[j]:.3f} rad/s, above {allowed[j]:.3f} rad/s "
                    f"({self.velocity_fraction:g} of its velocity limit)"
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

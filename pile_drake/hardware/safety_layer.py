"""The one safety layer every joint command passes, the hold and a stop's braking included.

:class:`SafetyLayer` joins the joint limits (:class:`~pile_drake.hardware.joint_limits.JointLimits`:
positions with a margin, a step bound per nominal period from the velocity limits, an
acceleration bound on consecutive steps, the distance from the measured position) with a
Cartesian check of the tool (:class:`ToolWorkspace`: both ends of the pusher bar's bottom
edge inside a box fixed to the board, whose floor lies just under the board's surface, so
no command drives the tool into the board or the table).

The command stream checks each command with :meth:`SafetyLayer.check_command` before it
sends it; the planner's whole trajectories (approach, contact, retreat) are checked with
:meth:`SafetyLayer.check_trajectory`, sampled at the driver's period exactly as the stream
will play them, before they are used.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform

from .joint_limits import JointLimits


def sample_times(duration: float, period: float) -> np.ndarray:
    """The plan times a trajectory of ``duration`` s is played at: every ``period``, and its
    end itself."""
    return np.append(np.arange(0.0, duration, period), duration)


class ToolWorkspace:
    """The box (``lower``, ``upper``: x, y, z in the board frame B, m) that the pusher
    bar's bottom edge must stay in. ``plant`` is the arm-and-tool model, ``pusher_frame``
    its bar frame (origin at the middle of the bottom edge, the bar along its y axis),
    ``X_WB`` the board's pose and ``bar_width`` the bar's length (m)."""

    def __init__(self, plant, pusher_frame, X_WB: RigidTransform, bar_width: float, lower, upper):
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        if self.lower.shape != (3,) or self.upper.shape != (3,) or np.any(self.upper <= self.lower):
            raise ValueError(f"the tool workspace needs lower < upper in x, y, z, got {lower} and {upper}")
        self.X_WB = RigidTransform(X_WB)
        self.bar_width = float(bar_width)
        self._plant = plant
        self._frame = pusher_frame
        self._context = plant.CreateDefaultContext()
        self._X_BW = RigidTransform(X_WB).inverse()
        self._ends = np.array([[0.0, -bar_width / 2, 0.0], [0.0, bar_width / 2, 0.0]]).T

    def tool_points(self, q) -> np.ndarray:
        """The bar's bottom-edge ends (3, 2) in B for joint positions ``q``."""
        self._plant.SetPositions(self._context, q)
        X_BP = self._X_BW @ self._frame.CalcPoseInWorld(self._context)
        return X_BP.multiply(self._ends)

    def tool_point(self, q) -> np.ndarray:
        """The middle of the bar's bottom edge in B (the point tracking is measured at)."""
        return self.tool_points(q).mean(axis=1)

    def check(self, q) -> str | None:
        """None if the tool lies inside the box at ``q``, else why not."""
        points = self.tool_points(q)
        low = points < self.lower[:, None] - 1e-9
        high = points > self.upper[:, None] + 1e-9
        if not (low.any() or high.any()):
            return None
        axis, end = np.argwhere(low | high)[0]
        p = points[:, end]
        side = "below" if low[axis, end] else "above"
        bound = self.lower[axis] if low[axis, end] else self.upper[axis]
        return (
            f"the tool at ({p[0]:+.3f}, {p[1]:+.3f}, {p[2]:+.3f}) m in the board frame is {side} the workspace's "
            f"{'xyz'[axis]} = {bound:+.3f} m"
        )


class SafetyLayer:
    """The checks of :class:`JointLimits` ``limits`` and, when given, of the
    :class:`ToolWorkspace` ``workspace``, for single commands and whole trajectories."""

    def __init__(self, limits: JointLimits, workspace: ToolWorkspace | None = None):
        self.limits = limits
        self.workspace = workspace

    @property
    def period(self) -> float:
        return self.limits.period

    def check_command(self, q, q_previous=None, q_before=None, q_measured=None) -> str | None:
        """None if ``q`` may be sent after ``q_previous`` and ``q_before`` (the last two
        commands sent) with the arm measured at ``q_measured``, else why not."""
        reason = self.limits.check(q, q_previous, q_before, q_measured)
        if reason is None and self.workspace is not None:
            reason = self.workspace.check(q)
        return reason

    def check_trajectory(self, q_of, duration: float, q_start=None) -> str | None:
        """None if the commands ``q_of(tau)``, ``tau`` = 0, period, 2 period, ... up to
        ``duration`` (and once at ``duration`` itself) all pass, each after the two before
        it, starting at rest at ``q_start`` (the position the stream holds when it takes the
        trajectory over), else why not and when. The joint checks run on all samples at
        once; the first sample any check refuses is named, with that check's reason."""
        taus = sample_times(duration, self.period)
        return self.check_samples(
            np.array([np.asarray(q_of(float(t)), dtype=float).ravel() for t in taus]), taus, q_start
        )

    def check_samples(self, q: np.ndarray, taus, q_start=None) -> str | None:
        """:meth:`check_trajectory` of the commands ``q`` (K, joints) already sampled at
        ``taus`` (:func:`sample_times`): the very commands the stream will send."""
        q = np.asarray(q, dtype=float)
        lim = self.limits
        if q.shape[1:] != lim.lower.shape or not np.all(np.isfinite(q)):
            first = 0 if q.shape[1:] != lim.lower.shape else int(np.flatnonzero(~np.isfinite(q).all(axis=1))[0])
            return self._refusal(taus, q, first, q_start)
        bad = np.any((q < lim.lower + lim.margin) | (q > lim.upper - lim.margin), axis=1)
        if q_start is not None:
            start = np.asarray(q_start, dtype=float)
            full = np.vstack([start, start, q])  # at rest at q_start before the first sample
            steps = np.diff(full, axis=0)
            bad |= np.any(np.abs(steps[1:]) > lim.step_bound * (1 + 1e-9), axis=1)
            bad |= np.any(np.abs(np.diff(steps, axis=0)) > lim.step_change_bound * (1 + 1e-9), axis=1)
        first = int(np.argmax(bad)) if bad.any() else len(q)
        if self.workspace is not None:
            for k in range(first):
                if self.workspace.check(q[k]) is not None:
                    first = k
                    break
        return None if first == len(q) else self._refusal(taus, q, first, q_start)

    def _refusal(self, taus, q, k: int, q_start) -> str:
        """Why the ``k``-th sample of a trajectory fails, said as for a single command."""
        previous = q[k - 1] if k >= 1 else q_start
        before = q[k - 2] if k >= 2 else q_start
        reason = self.check_command(q[k], previous, before) or "refused"
        return f"at {taus[k]:.3f} s into the trajectory: {reason}"

    def brake(self, q_previous, q_before) -> np.ndarray:
        """The next command of a stop (see :meth:`JointLimits.brake`)."""
        return self.limits.brake(q_previous, q_before)

"""One push cycle of the scripted bar, as a pose trajectory, and its simulation.

A cycle lasts ``period`` seconds and starts ``latch_delay`` after the controller chose
the action (so the pusher latches the new action, not the previous one): approach raised
from the end of the previous push to above the start, lower, push at constant speed,
lift, park the raised bar beyond the near rim (out of the camera's view), then wait for
the pile to settle before the next image is taken.

:func:`simulate_cycle` runs the same pile updates, at the same times, as the Drake
diagram does, so the oracle and data collection see exactly the dynamics of the loop.
"""

from dataclasses import dataclass

import numpy as np

from ..util.config import NON_NEGATIVE, POSITIVE, Range, Validated
from .actions import effective_length, validate_action
from .pymunk_engine import PilePhysics
from .state import PusherPose, wrap_angle


@dataclass
class PushCycle(Validated):
    """Timing (s), speed (m/s) and heights (m) of the scripted push cycle."""

    period: float = 4.0
    latch_delay: float = 0.05
    approach_time: float = 0.5
    lower_time: float = 0.25
    lift_time: float = 0.25
    speed: float = 0.1
    raised_height: float = 0.1
    rim_margin: float = 0.015
    min_settle_time: float = 0.5
    park_time: float = 0.5
    park_distance: float = 0.2

    RANGES = {
        "period": Range(0.0, 3600.0, lo_open=True),
        "latch_delay": NON_NEGATIVE,
        "approach_time": POSITIVE,
        "lower_time": POSITIVE,
        "lift_time": POSITIVE,
        "speed": Range(0.0, 10.0, lo_open=True),
        "raised_height": POSITIVE,
        "rim_margin": NON_NEGATIVE,
        "min_settle_time": NON_NEGATIVE,
        "park_time": NON_NEGATIVE,
        "park_distance": NON_NEGATIVE,
    }

    def validate(self) -> None:
        """Raise ValueError naming the first bad field (also run after YAML loading)."""
        super().validate()
        if self.latch_delay >= self.period:
            raise ValueError(
                f"PushCycle.latch_delay ({self.latch_delay} s) must be shorter than the period ({self.period} s)"
            )
        if self.park_time > self.min_settle_time:
            raise ValueError(
                f"PushCycle.park_time ({self.park_time} s) must not exceed min_settle_time "
                f"({self.min_settle_time} s): the bar parks while the pile settles"
            )

    def check_fits(self, max_length: float) -> None:
        """Raise if the longest push does not leave ``min_settle_time`` in the period."""
        busy = self.latch_delay + self.push_start + max_length / self.speed + self.lift_time
        if busy + self.min_settle_time > self.period + 1e-9:
            raise ValueError(
                f"a {max_length} m push at {self.speed} m/s needs a push period of at least "
                f"{busy + self.min_settle_time:.2f} s, but PushCycle.period is {self.period} s"
            )

    @property
    def push_start(self) -> float:
        """Time after the latch at which the bar, lowered, starts to push."""
        return self.approach_time + self.lower_time

    def pose(self, action, start_from: PusherPose, tau: float, physics_params) -> PusherPose:
        """The bar pose ``tau`` seconds after the latch of ``action``.

        ``start_from`` is where the bar was when it latched (raised, at the end of the last
        push). Before the latch (tau < 0) it stays there."""
        x, y, theta, _ = (float(v) for v in action)
        length = effective_length(action, physics_params.board, physics_params.bar_width, self.rim_margin)
        up = self.raised_height
        if tau < 0:
            return start_from
        if tau < self.approach_time:
            a = tau / self.approach_time
            dth = float(wrap_angle(theta - start_from.theta))
            return PusherPose(
                start_from.x + a * (x - start_from.x),
                start_from.y + a * (y - start_from.y),
                start_from.theta + a * dth,
                up,
            )
        d = np.array([np.cos(theta), np.sin(theta)])
        t = tau - self.approach_time
        if t < self.lower_time:
            return PusherPose(x, y, theta, up * (1.0 - t / self.lower_time))
        t -= self.lower_time
        push_time = length / self.speed
        if t < push_time:
            s = self.speed * t
            return PusherPose(x + s * d[0], y + s * d[1], theta, 0.0)
        t -= push_time
        ex, ey = x + length * d[0], y + length * d[1]
        if t < self.lift_time or self.park_time == 0:
            return PusherPose(ex, ey, theta, up * min(t / self.lift_time, 1.0))
        # Parked beyond the near rim, the raised bar is out of a camera over the board
        # when the image is taken (over the pile it would hide the pieces it just pushed).
        a = min((t - self.lift_time) / self.park_time, 1.0)
        px, py = self.park_xy(physics_params)
        return PusherPose(ex + a * (px - ex), ey + a * (py - ey), theta, up)

    def park_xy(self, physics_params) -> tuple[float, float]:
        """Where the bar waits (raised) from the end of a push to the next approach."""
        return 0.0, -(physics_params.board.half + self.park_distance)

    def end_pose(self, action, physics_params) -> PusherPose:
        x, y, theta, _ = (float(v) for v in action)
        length = effective_length(action, physics_params.board, physics_params.bar_width, self.rim_margin)
        return PusherPose(x + length * np.cos(theta), y + length * np.sin(theta), theta, self.raised_height)

    def update_taus(self, time_step: float) -> np.ndarray:
        """Cycle times (after the latch) at which the pile plant updates during one
        period, when the period starts on an update (as the controller's does)."""
        steps = int(round(self.period / time_step))
        if abs(steps * time_step - self.period) > 1e-9:
            raise ValueError(
                f"PushCycle.period {self.period} s must be a whole number of pile time steps ({time_step} s)"
            )
        return np.array([self.update_tau(i, time_step) for i in range(steps)])

    def update_tau(self, index: int, time_step: float) -> float:
        """The cycle time of the pile's ``index``-th update of a period (0 at the period's
        start, before the latch)."""
        return index * time_step - self.latch_delay

    def tau_at(self, since_latch: float, time_step: float) -> float:
        """The cycle time ``since_latch`` s after the latch. On the pile's update grid it
        is :meth:`update_tau`'s value, bit for bit: a diagram's clock subtraction
        (``t - t_latch``) rounds differently, and the pile would drift from the Drake-free
        loop's by the last bit of every push position."""
        index = round((since_latch + self.latch_delay) / time_step)
        if abs(since_latch + self.latch_delay - index * time_step) <= 1e-9:
            return self.update_tau(index, time_step)
        return since_latch


def simulate_cycle(physics: PilePhysics, state: np.ndarray, action, cycle: PushCycle, record: bool = False):
    """Run one whole push cycle of ``action`` from ``state`` (taken at the controller's
    decision time) and return the state one period later; with ``record``, also the
    list of intermediate states.

    The pile is updated with the poses as the plant receives them in the diagram
    (:meth:`~pile_drake.pile.state.PusherPose.as_received`), so this loop and the diagram
    compute the same numbers, bit for bit."""
    validate_action(action, physics.params.board)
    start_from = physics.layout.pusher(state)
    states = []
    for tau in cycle.update_taus(physics.params.time_step):
        # Until the latch has taken effect (tau <= 0) the plant still receives the last
        # pose of the previous cycle, which is ``start_from``, already as received.
        pose = start_from if tau <= 0 else cycle.pose(action, start_from, float(tau), physics.params).as_received()
        state = physics.step(state, pose)
        if record:
            states.append(state)
    return (state, states) if record else state

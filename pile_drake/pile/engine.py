"""What every pile physics shares: the interface the pile plant, the push cycle, collection
and the oracle use (pymunk's pile and Drake's multibody pile implement it)."""

import numpy as np

from .state import PusherPose


class PileEngine:
    """What every pile physics shares, given its ``params``, ``layout`` and ``step``: the
    interface :class:`~pile_drake.systems.PilePlant`, ``simulate_cycle``, collection and
    the oracle use (pymunk's :class:`PilePhysics` and the multibody pile implement it)."""

    def settle(self, state: np.ndarray, max_time: float | None = None) -> np.ndarray:
        """Step with the bar held where it is until every piece is at rest."""
        max_time = self.params.max_settle_time if max_time is None else max_time
        pusher = self.layout.pusher(state)
        for _ in range(int(np.ceil(max_time / self.params.time_step))):
            if self.at_rest(state):
                break
            state = self.step(state, pusher)
        return state

    def contact_active(self, pusher: PusherPose) -> bool:
        return pusher.z < self.params.contact_height

    def carrot_poses(self, state: np.ndarray) -> np.ndarray:
        return self.layout.carrot_poses(state).copy()

    def off_board_count(self, state: np.ndarray) -> int:
        """Pieces whose centroid is off the board (always 0 with rim walls, by design)."""
        return int(np.sum(~self.params.board.contains(self.layout.carrot_poses(state)[:, :2])))

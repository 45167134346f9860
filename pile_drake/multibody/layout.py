"""The multibody pile's state vector: the commanded pusher, the bar's joints and every
piece's free body, in board frame B (Drake-free: the reader and the tests use it too)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..pile.state import PUSHER_DOF, PusherPose

BAR_DOF = 4  # x, y, z, yaw joints of the bar
PIECE_Q, PIECE_V = 7, 6  # a free body: quaternion (w, x, y, z), position; angular, linear velocity
PIECE_SIZE = PIECE_Q + PIECE_V


@dataclass(frozen=True)
class MultibodyPileLayout:
    """Where things live in the multibody pile's state vector:
    ``[commanded pusher (4), bar q (4), bar v (4), pieces (13 n)]``, a piece being its
    free body's ``[qw, qx, qy, qz, x, y, z, wx, wy, wz, vx, vy, vz]`` in B (z at the
    piece's centre)."""

    count: int

    @property
    def size(self) -> int:
        return PUSHER_DOF + 2 * BAR_DOF + PIECE_SIZE * self.count

    def pieces(self, state: np.ndarray) -> np.ndarray:
        """(n, 13) view of every piece's free-body positions and velocities."""
        state = np.asarray(state)
        if state.shape != (self.size,):
            raise ValueError(
                f"multibody pile state must have {self.size} entries for {self.count} carrots, got shape {state.shape}"
            )
        return state[PUSHER_DOF + 2 * BAR_DOF :].reshape(self.count, PIECE_SIZE)

    def bar(self, state: np.ndarray) -> np.ndarray:
        """The bar's joint positions and velocities, (8,) view."""
        return np.asarray(state)[PUSHER_DOF : PUSHER_DOF + 2 * BAR_DOF]

    def pusher(self, state: np.ndarray) -> PusherPose:
        """The last commanded bar pose."""
        return PusherPose(*np.asarray(state)[:PUSHER_DOF].tolist())

    def bar_pose(self, state: np.ndarray) -> PusherPose:
        """Where the bar actually is (it follows the command through its PD actuators)."""
        return PusherPose(*self.bar(state)[:BAR_DOF].tolist())

    def carrot_poses(self, state: np.ndarray) -> np.ndarray:
        """(n, 3): x, y and heading (yaw) of every piece, the planar pose the cameras use."""
        p = self.pieces(state)
        w, x, y, z = (p[:, i] for i in range(4))
        r00 = 1.0 - 2.0 * (y * y + z * z)
        r10 = 2.0 * (x * y + w * z)
        return np.stack([p[:, 4], p[:, 5], np.arctan2(r10, r00)], axis=1)

    def heights(self, state: np.ndarray) -> np.ndarray:
        """(n,) height of every piece's centre above the board."""
        return self.pieces(state)[:, 6].copy()

    def speeds(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n,) linear (m/s) and angular (rad/s) speed of every piece."""
        p = self.pieces(state)
        return np.linalg.norm(p[:, 10:13], axis=1), np.linalg.norm(p[:, 7:10], axis=1)

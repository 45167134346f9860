"""The pile state vector ``[pusher(4), pieces(6 n)]`` in SI units in board frame B, and the pusher's pose."""

import math
from dataclasses import dataclass

import numpy as np

PUSHER_DOF = 4  # pusher pose in the state vector: x, y, theta (B) and height z
PIECE_DOF = 6  # per piece: x, y, theta, vx, vy, omega (B)


@dataclass(frozen=True)
class PusherPose:
    """The bar pusher's pose in B: bar-centre position, push heading and bar height (m)."""

    x: float
    y: float
    theta: float
    z: float

    def as_array(self) -> np.ndarray:
        return np.array([self.x, self.y, self.theta, self.z], dtype=float)

    def as_received(self) -> "PusherPose":
        """This pose as the pile plant receives it in the Drake diagram, where it travels as
        a ``RigidTransform`` (a rotation matrix from the heading's cosine and sine, read
        back with :func:`heading_of`): the heading comes back in (-pi, pi], and its last
        bit can change. The Drake-free loop updates the pile with received poses too, so
        that both loops compute the very same numbers (the round trip is not idempotent:
        it is applied exactly once to every pose the pusher produces)."""
        return PusherPose(self.x, self.y, heading_of(math.cos(self.theta), math.sin(self.theta)), self.z)


def heading_of(cos_theta, sin_theta) -> float:
    """The heading (rad, in (-pi, pi]) of a rotation about z with this cosine and sine:
    the one way the package reads a heading off a rotation matrix. (``math.cos`` and
    ``math.sin`` give the very bits of Drake's ``RotationMatrix.MakeZRotation``;
    ``numpy.arctan2`` and ``math.atan2`` differ in the last bit, so only this is used.)"""
    return float(np.arctan2(sin_theta, cos_theta))


@dataclass(frozen=True)
class PileLayout:
    """Where things live in the pile state vector ``[pusher(4), pieces(6 n)]``."""

    count: int

    @property
    def size(self) -> int:
        return PUSHER_DOF + PIECE_DOF * self.count

    def pieces(self, state: np.ndarray) -> np.ndarray:
        """(n, 6) view of x, y, theta, vx, vy, omega per piece."""
        state = np.asarray(state)
        if state.shape != (self.size,):
            raise ValueError(
                f"pile state must have {self.size} entries for {self.count} carrots, got shape {state.shape}"
            )
        return state[PUSHER_DOF:].reshape(self.count, PIECE_DOF)

    def carrot_poses(self, state: np.ndarray) -> np.ndarray:
        """(n, 3) array of x, y, theta of every piece."""
        return self.pieces(state)[:, :3]

    def pusher(self, state: np.ndarray) -> PusherPose:
        return PusherPose(*np.asarray(state)[:PUSHER_DOF].tolist())


def wrap_angle(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi

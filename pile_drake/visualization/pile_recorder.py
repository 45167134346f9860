"""PileRecorder: records the carrots' motion into Meshcat's animation, sparsely.

``MeshcatVisualizer`` records a keyframe of every geometry at every publish: 100 carrots
at 10 frames a second make a 30-push replay page of tens of megabytes, although most
carrots rest most of the time. This system records a carrot (or the bar) only in frames
where it moved, plus one keyframe holding its old pose just before it starts to move, so
the replay's interpolation is exact and the page stays small. It draws nothing itself:
the live view gets the same transforms as the recording.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from ..pile.state import PUSHER_DOF, PileLayout


class PileRecorder(LeafSystem):
    """Input ``pile_state`` (the plant's). Publishes every ``frame_period`` seconds.

    .. pydrake_system::

        name: PileRecorder
        input_ports:
        - pile_state
    """

    def __init__(
        self,
        meshcat,
        layout: PileLayout,
        X_WB: RigidTransform,
        frame_period: float = 0.1,
        prefix: str = "/drake/visualizer",
        tolerance: float = 1e-6,
    ):
        LeafSystem.__init__(self)
        self.meshcat = meshcat
        self.layout = layout
        self.X_WB = RigidTransform(X_WB)
        self.frame_period = frame_period
        self.tolerance = tolerance
        self.paths = [f"{prefix}/carrot_{i}" for i in range(layout.count)] + [f"{prefix}/pusher"]
        self._state = self.DeclareVectorInputPort("pile_state", layout.size)
        self.DeclarePeriodicPublishEvent(frame_period, 0.0, self._publish)
        # What the recording holds: the last keyframed pose of each object and its time.
        # It describes the Meshcat animation (an output sink), not the system.
        self._last = None
        self._last_time = None
        self.keyframes = 0

    def _poses(self, state) -> np.ndarray:
        """(n + 1, 4): x, y, theta, z of every carrot and then of the bar."""
        pieces = self.layout.carrot_poses(state)
        out = np.zeros((self.layout.count + 1, 4))
        out[:-1, :3] = pieces
        out[-1] = np.asarray(state)[:PUSHER_DOF]
        return out

    def _set(self, i, pose, t):
        x, y, th, z = pose
        X = self.X_WB @ RigidTransform(RotationMatrix.MakeZRotation(th), [x, y, z])
        self.meshcat.SetTransform(self.paths[i], X, t)
        self.keyframes += 1

    def _publish(self, context):
        t = context.get_time()
        poses = self._poses(self._state.Eval(context))
        if self._last is None:
            for i, p in enumerate(poses):
                self._set(i, p, t)
            self._last, self._last_time = poses.copy(), np.full(len(poses), t)
            return
        moved = np.flatnonzero(np.any(np.abs(poses - self._last) > self.tolerance, axis=1))
        for i in moved:
            before = t - self.frame_period
            if self._last_time[i] < before - 1e-9:
                self._set(i, self._last[i], before)  # hold the old pose until it moves
            self._set(i, poses[i], t)
        self._last[moved] = poses[moved]
        self._last_time[moved] = t

"""MultibodyPileReader: the multibody pile read off a MultibodyPlant that holds more than
the pile (the arm scene's, where the tool's own geometry pushes the pieces)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.framework import LeafSystem

from ..pile.state import PUSHER_DOF
from ..systems.pile_plant import pusher_pose_in_board
from .layout import BAR_DOF, PIECE_Q


class MultibodyPileReader(LeafSystem):
    """The carrot poses and the pile state (in board frame B) of pile bodies simulated in
    someone else's ``plant``.

    Inputs ``body_poses`` and ``body_spatial_velocities`` (the plant's output ports of the
    same names). Outputs ``carrot_poses`` (3n: x, y, heading in B, what the cameras read)
    and ``pile_state`` (a :class:`~pile_drake.multibody.physics.MultibodyPileLayout`
    vector: the pieces' poses and velocities in B and, as the bar, the ``pusher_body``'s
    pose). The pile's state lives in the plant's Context; this system has none.

    .. pydrake_system::

        name: MultibodyPileReader
        input_ports:
        - body_poses
        - body_spatial_velocities
        output_ports:
        - carrot_poses
        - pile_state
    """

    def __init__(self, physics, bodies, X_WB: RigidTransform, pusher_body=None, carrot_height: float | None = None):
        LeafSystem.__init__(self)
        self.physics = physics
        self.layout = physics.layout
        self.X_WB = RigidTransform(X_WB)
        self.carrot_height = float(carrot_height if carrot_height is not None else physics.carrot_height)
        self._indices = [int(b.index()) for b in bodies]
        self._pusher = None if pusher_body is None else int(pusher_body.index())
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()])
        )
        self.DeclareVectorOutputPort("carrot_poses", 3 * len(bodies), self._calc_carrot_poses)
        self.DeclareVectorOutputPort("pile_state", self.layout.size, self._calc_pile_state)

    def get_pile_state(self, context) -> np.ndarray:
        return self.GetOutputPort("pile_state").Eval(context).copy()

    def _calc_pile_state(self, context, output):
        poses, velocities = self._poses.Eval(context), self._velocities.Eval(context)
        X_BW = self.X_WB.inverse()
        R_BW = X_BW.rotation().matrix()
        state = np.zeros(self.layout.size)
        pieces = self.layout.pieces(state)
        for row, i in zip(pieces, self._indices):
            X_BC = X_BW @ poses[i]
            q = X_BC.rotation().ToQuaternion()
            row[:PIECE_Q] = [q.w(), q.x(), q.y(), q.z(), *X_BC.translation()]
            row[PIECE_Q : PIECE_Q + 3] = R_BW @ velocities[i].rotational()
            row[PIECE_Q + 3 :] = R_BW @ velocities[i].translational()
        if self._pusher is not None:
            pusher = pusher_pose_in_board(self.X_WB, poses[self._pusher]).as_array()
            state[:PUSHER_DOF] = pusher
            state[PUSHER_DOF : PUSHER_DOF + BAR_DOF] = pusher
        output.SetFromVector(state)

    def _calc_carrot_poses(self, context, output):
        output.SetFromVector(self.layout.carrot_poses(self.GetOutputPort("pile_state").Eval(context)).ravel())

"""The multibody pile in the arm scene: the pieces as free bodies of the arm's own
MultibodyPlant, pushed by the tool's collision geometry (no hand-over of the tool's pose)."""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.math import RigidTransform
from pydrake.multibody.plant import DiscreteContactApproximation
from pydrake.multibody.tree import BodyIndex

from ..multibody.bodies import PileBodies, add_pile_bodies, add_pusher_geometry, filter_pile_collisions
from ..multibody.reader import MultibodyPileReader
from .scene import PUSHER_FRAME

APPROXIMATIONS = {
    "sap": DiscreteContactApproximation.kSap,
    "similar": DiscreteContactApproximation.kSimilar,
    "lagged": DiscreteContactApproximation.kLagged,
}


@dataclass
class ArmPile:
    """Filled in by :meth:`add` while the arm plant is built."""

    physics: object  # MultibodyPilePhysics: the shapes, the config and the settled initial pile
    initial_state: object
    bodies: PileBodies | None = None
    tool_geometry: object = None
    scene_geometry: tuple = ()
    X_WB: RigidTransform | None = None

    def add(self, plant, X_WB: RigidTransform) -> None:
        """``before_finalize`` of :func:`~pile_drake.arm.station.add_arm_station`: SAP
        contact, the pile's board, rim, ceiling and pieces at B, and the tool's bar."""
        c = self.physics.config
        plant.set_discrete_contact_approximation(APPROXIMATIONS[c.contact_approximation])
        plant.set_sap_near_rigid_threshold(c.near_rigid_threshold)
        self.scene_geometry = tuple(
            g
            for b in range(plant.num_bodies())
            for g in plant.GetCollisionGeometriesForBody(plant.get_body(BodyIndex(b)))
        )
        self.X_WB = X_WB
        self.bodies = add_pile_bodies(plant, self.physics.shapes, self.physics.params, c, X_WB, visual=True)
        self.tool_geometry = add_pusher_geometry(
            plant, plant.GetBodyByName(PUSHER_FRAME), RigidTransform(), self.physics.params, c
        )

    def finish(self, builder, plant, scene_graph):
        """After the plant is finalised: the collision filters, the settled pile as the
        plant's default state, and the :class:`MultibodyPileReader` (named ``pile_reader``)
        that reads it off the plant, which it returns."""
        filter_pile_collisions(scene_graph, self.bodies, [self.tool_geometry], self.physics.config, self.scene_geometry)
        for body, X_BC in zip(self.bodies.bodies, self.physics.body_transforms(self.initial_state)):
            plant.SetDefaultFloatingBaseBodyPose(body, self.X_WB @ X_BC)
        reader = builder.AddNamedSystem(
            "pile_reader",
            MultibodyPileReader(self.physics, self.bodies.bodies, self.X_WB, plant.GetBodyByName(PUSHER_FRAME)),
        )
        builder.Connect(plant.get_body_poses_output_port(), reader.GetInputPort("body_poses"))
        builder.Connect(plant.get_body_spatial_velocities_output_port(), reader.GetInputPort("body_spatial_velocities"))
        return reader

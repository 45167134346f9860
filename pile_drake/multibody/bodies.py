"""The multibody pile's bodies and geometry, added to any unfinalised MultibodyPlant: the
multibody physics' own plant, or the arm scene's (where the tool pushes the pieces)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import (
    AddContactMaterial,
    Box,
    CollisionFilterDeclaration,
    Convex,
    GeometrySet,
    HalfSpace,
    ProximityProperties,
    Rgba,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction
from pydrake.multibody.tree import CalcSpatialInertia

from ..pile.params import PileParams
from ..pile.shapes import CarrotShapes
from .config import MultibodyPileConfig

RIM_THICKNESS = 0.1  # m: far thicker than a piece, so that none is ever pushed through it
BAR_HEIGHT = 0.05
CARROT_RGBA = Rgba(0.95, 0.45, 0.05, 1.0)


@dataclass
class PileBodies:
    """What :func:`add_pile_bodies` added: the pieces' bodies and geometry ids by kind."""

    bodies: list
    prisms: list
    feet: list
    board: list
    walls: list  # the rim and the ceiling


def extruded_prism(vertices: np.ndarray, height: float) -> np.ndarray:
    """(3, 2k) corners of a polygon's prism, centred on its middle plane."""
    k = len(vertices)
    pts = np.zeros((3, 2 * k))
    pts[:2, :k] = vertices.T
    pts[:2, k:] = vertices.T
    pts[2, :k] = -0.5 * height
    pts[2, k:] = 0.5 * height
    return pts


def foot_points(vertices: np.ndarray, count: int, radius: float) -> np.ndarray:
    """(count, 2) foot centres: ``count`` hull corners spread around the polygon, pulled in
    by the foot's radius so that the sphere stays under the prism."""
    idx = np.linspace(0, len(vertices), count, endpoint=False).astype(int)
    corners = vertices[idx]
    r = np.linalg.norm(corners, axis=1, keepdims=True)
    return corners * np.maximum(r - radius, 0.0) / np.maximum(r, 1e-12)


def _inset(vertices: np.ndarray, inset: float) -> np.ndarray:
    """The polygon shrunk towards its centroid by ``inset`` (m) at its farthest corner."""
    r = np.linalg.norm(vertices, axis=1).max()
    return vertices * max(r - inset, 0.5 * r) / r


def _proximity(
    friction: float, config: MultibodyPileConfig, relaxation_time: float | None = None
) -> ProximityProperties:
    props = ProximityProperties()
    AddContactMaterial(
        dissipation=config.dissipation,
        point_stiffness=config.point_stiffness,
        friction=CoulombFriction(friction, friction),
        properties=props,
    )
    # SAP's damping (it ignores the Hunt-Crossley dissipation); unset, Drake takes 0.1 s
    props.AddProperty(
        "material", "relaxation_time", config.relaxation_time if relaxation_time is None else relaxation_time
    )
    return props


def add_pile_bodies(
    plant,
    shapes: CarrotShapes,
    params: PileParams,
    config: MultibodyPileConfig,
    X_WB: RigidTransform = RigidTransform(),
    visual: bool = False,
) -> PileBodies:
    """Add the board (a half space at B's plane), the rim, the ceiling and one free body per
    piece (named ``carrot_<i>``) to ``plant``; with ``visual``, the pieces also get carrot-
    coloured visual geometry (for a scene whose pile is drawn by the plant itself). The
    bodies are the model instance ``carrots``."""
    p, c = params, config
    world = plant.world_body()
    board = [
        plant.RegisterCollisionGeometry(
            world, X_WB, HalfSpace(), "pile_board", _proximity(c.board_friction, c, c.board_relaxation_time)
        )
    ]
    foot_props = _proximity(c.board_friction, c)  # the feet stand on the board: its friction
    walls = []
    if p.rim_walls:
        half, t, h = p.board.half, RIM_THICKNESS, c.rim_height
        for name, size, xyz in (
            ("rim_+y", (p.board_side + 2 * t, t, h), (0, half + t / 2, h / 2)),
            ("rim_-y", (p.board_side + 2 * t, t, h), (0, -half - t / 2, h / 2)),
            ("rim_+x", (t, p.board_side, h), (half + t / 2, 0, h / 2)),
            ("rim_-x", (t, p.board_side, h), (-half - t / 2, 0, h / 2)),
        ):
            walls.append(
                plant.RegisterCollisionGeometry(
                    world, X_WB @ RigidTransform(xyz), Box(*size), f"pile_{name}", _proximity(p.friction, c)
                )
            )
    if c.ceiling_height > 0:  # over the board and the rim, below the rim's top
        lid = 2 * (p.board.half + RIM_THICKNESS)
        walls.append(
            plant.RegisterCollisionGeometry(
                world,
                X_WB @ RigidTransform([0, 0, c.ceiling_height + 0.5 * RIM_THICKNESS]),
                Box(lid, lid, RIM_THICKNESS),
                "pile_ceiling",
                _proximity(p.friction, c),
            )
        )
    bodies, prisms, feet = [], [], []
    instance = plant.AddModelInstance("carrots")
    for i, verts in enumerate(shapes.vertices):
        shape = Convex(extruded_prism(_inset(verts, c.inset), c.height), f"carrot_{i}")
        body = plant.AddRigidBody(f"carrot_{i}", instance, CalcSpatialInertia(shape, c.density))
        prisms.append(
            plant.RegisterCollisionGeometry(body, RigidTransform(), shape, f"carrot_{i}", _proximity(p.friction, c))
        )
        if visual:
            plant.RegisterVisualGeometry(
                body,
                RigidTransform(),
                Convex(extruded_prism(verts, c.height), f"carrot_{i}_visual"),
                f"carrot_{i}_visual",
                CARROT_RGBA.rgba,
            )
        z = 0.5 * c.height - c.foot_radius + c.foot_drop
        for j, (x, y) in enumerate(foot_points(verts, c.foot_count, c.foot_radius)):
            for side, sign in (("bottom", -1), ("top", 1)):
                feet.append(
                    plant.RegisterCollisionGeometry(
                        body,
                        RigidTransform([x, y, sign * z]),
                        Sphere(c.foot_radius),
                        f"carrot_{i}_{side}_foot_{j}",
                        foot_props,
                    )
                )
        bodies.append(body)
    return PileBodies(bodies, prisms, feet, board, walls)


def add_pusher_geometry(plant, body, X_BodyP: RigidTransform, params: PileParams, config: MultibodyPileConfig):
    """The bar's collision box on ``body``, its bottom edge's centre at ``X_BodyP`` (the
    pusher frame P: x the push direction, y along the bar, z up)."""
    return plant.RegisterCollisionGeometry(
        body,
        X_BodyP @ RigidTransform([0, 0, BAR_HEIGHT / 2]),
        Box(params.bar_thickness, params.bar_width, BAR_HEIGHT),
        "pusher_bar",
        _proximity(params.friction, config, config.bar_relaxation_time),
    )


def filter_pile_collisions(
    scene_graph, pile: PileBodies, pushers: list, config: MultibodyPileConfig, others=()
) -> None:
    """Feet touch the board and (``config.feet_on_pieces``) other pieces, not each other
    nor the walls and the bar; prisms touch the board if ``config.prism_on_board``; the bar
    passes over the board and the walls (pymunk's does too); the pieces touch nothing of
    ``others`` (the rest of a scene: the arm, the table, another board model)."""
    feet, bar = GeometrySet(pile.feet), GeometrySet(list(pushers))
    declaration = (
        CollisionFilterDeclaration()
        .ExcludeWithin(feet)
        .ExcludeBetween(feet, GeometrySet(pile.walls + list(pushers)))
        .ExcludeBetween(bar, GeometrySet(pile.board + pile.walls))
    )
    if not config.feet_on_pieces:
        declaration.ExcludeBetween(feet, GeometrySet(pile.prisms))
    if not config.prism_on_board:
        declaration.ExcludeBetween(GeometrySet(pile.prisms), GeometrySet(pile.board))
    if others:
        declaration.ExcludeBetween(
            GeometrySet(pile.prisms + pile.feet + pile.board + pile.walls), GeometrySet(list(others))
        )
    scene_graph.collision_filter_manager().Apply(declaration)

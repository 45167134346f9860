"""MultibodyPilePhysics: the carrot pile in Drake's contact physics, as a pure step function.

It has the interface of :class:`~pile_drake.pile.pymunk_engine.PilePhysics` (``params``, ``shapes``,
``layout``, ``step(state, pusher)``, ``home_pusher``, ``settle``, ``off_board_count``), so
:class:`~pile_drake.systems.PilePlant`, :func:`~pile_drake.pile.push_cycle.simulate_cycle`,
data collection, the oracle and both loops run on it unchanged.

Each piece is a free body in a ``MultibodyPlant`` (board frame B is the plant's world):
its polygon extruded :attr:`MultibodyPileConfig.height` high, on feet (see the config).
The bar is a body on x, y, z and yaw joints whose actuators are PD-controlled by the plant
(SAP treats the PD terms implicitly, so stiff gains are stable at large steps); each update
drives it linearly from the last commanded pose to the new one, as pymunk's kinematic bar
moves. The bar does not touch the board or the rim (pymunk's passes over them too).

As with pymunk, the pile's whole state is one vector (:class:`MultibodyPileLayout`) and
the plant's Context is scratch, written from that vector at the start of every update:
SAP keeps nothing between steps but positions and velocities, so two cloned Drake Contexts
stepped in turn give the very same numbers.
"""

from __future__ import annotations

import logging

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import PdControllerGains, PrismaticJoint, RevoluteJoint, SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from ..pile.engine import PileEngine
from ..pile.params import PileParams
from ..pile.pymunk_engine import PilePhysics
from ..pile.shapes import CarrotShapes
from ..pile.state import PUSHER_DOF, PusherPose, wrap_angle
from ..util.faults import PileFault
from .bodies import add_pile_bodies, add_pusher_geometry, filter_pile_collisions
from .config import MultibodyPileConfig
from .layout import BAR_DOF, PIECE_Q, PIECE_SIZE, PIECE_V, MultibodyPileLayout

SKY, SKY_SPACING = 1.0, 0.05  # where sleeping pieces are parked (m above the board), one above the other
UNSETTLED_SPEED = 1e-3  # m/s: what a piece stood on the board starts with (zero would read as at rest)
MOVED = 1e-4  # m: a piece that moved more than this in an update may have touched a sleeping one


class MultibodyPilePhysics(PileEngine):
    """Pushing a carrot pile with a PD-driven bar in Drake's SAP contact physics, as a
    pure step function of the state vector (:class:`MultibodyPileLayout`)."""

    def __init__(self, params: PileParams, shapes: CarrotShapes, config: MultibodyPileConfig | None = None):
        if len(shapes) != params.count:
            raise ValueError(f"{len(shapes)} carrot shapes for a pile of {params.count}")
        self.params = params
        self.shapes = shapes
        self.config = config or MultibodyPileConfig()
        self.config.validate()
        self.layout = MultibodyPileLayout(params.count)
        #: what the pile's plant draws: pieces of this height, posed by :meth:`carrot_transforms`
        self.carrot_height = self.config.height
        self._pymunk = PilePhysics(params, shapes)  # spawns and pre-settles the initial pile
        self._radius = max(float(np.linalg.norm(v, axis=1).max()) for v in shapes.vertices)
        self._build()
        self.steps_simulated = 0  # pile updates that ran the plant (the others were at rest)

    @staticmethod
    def random(params: PileParams, seed, config: MultibodyPileConfig | None = None):
        """The pile of ``seed``: the very shapes and spawn of :meth:`PilePhysics.random`
        (so both engines start from the same pile), settled again in this physics."""
        pymunk_physics, state = PilePhysics.random(params, seed)
        physics = MultibodyPilePhysics(params, pymunk_physics.shapes, config)
        return physics, physics.settle(physics.from_planar_state(state))

    # -- the plant ---------------------------------------------------------------------
    def _build(self):
        p, c = self.params, self.config
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(
            MultibodyPlantConfig(
                time_step=p.time_step / c.substeps,
                discrete_contact_approximation=c.contact_approximation,
                sap_near_rigid_threshold=c.near_rigid_threshold,
                contact_model="point",
            ),
            builder,
        )
        pile = add_pile_bodies(plant, self.shapes, p, c)
        self._bodies = pile.bodies
        self._piece_of_geometry = {
            gid: i for i, body in enumerate(pile.bodies) for gid in plant.GetCollisionGeometriesForBody(body)
        }
        world = plant.world_body()
        bar_instance = plant.AddModelInstance("bar")
        link = SpatialInertia.SolidBoxWithMass(0.1 * c.bar_mass, 0.01, 0.01, 0.01)
        links = [plant.AddRigidBody(f"bar_{a}", bar_instance, link) for a in "xyz"]
        bar_height = 0.05
        bar = plant.AddRigidBody(
            "bar", bar_instance, SpatialInertia.SolidBoxWithMass(c.bar_mass, p.bar_thickness, p.bar_width, bar_height)
        )
        frames = [world.body_frame()] + [b.body_frame() for b in links] + [bar.body_frame()]
        self._joints = []
        for k, axis in enumerate(([1, 0, 0], [0, 1, 0], [0, 0, 1])):
            self._joints.append(plant.AddJoint(PrismaticJoint(f"bar_{'xyz'[k]}", frames[k], frames[k + 1], axis)))
        self._joints.append(plant.AddJoint(RevoluteJoint("bar_yaw", frames[3], frames[4], [0, 0, 1])))
        # Effort limits: a jammed bar pushes with at most bar_force_limit, as a compliant
        # robot does, not with whatever force its gains make of a centimetre of tracking
        # error. The robot holds the bar's weight, and presses down with at most
        # bar_press_limit: a piece under the landing bar is pinched between it and the
        # board, and pressed harder it shoots out sideways.
        plant.set_gravity_enabled(bar_instance, False)
        limits = {
            "bar_x": c.bar_force_limit,
            "bar_y": c.bar_force_limit,
            "bar_z": c.bar_press_limit,
            "bar_yaw": c.bar_torque_limit,
        }
        for joint in self._joints:
            actuator = plant.AddJointActuator(f"{joint.name()}_actuator", joint, limits[joint.name()])
            yaw = joint.name() == "bar_yaw"
            actuator.set_controller_gains(
                PdControllerGains(p=c.bar_yaw_kp if yaw else c.bar_kp, d=c.bar_yaw_kd if yaw else c.bar_kd)
            )
        bar_geometry = add_pusher_geometry(plant, bar, RigidTransform(), p, c)
        plant.Finalize()
        filter_pile_collisions(scene_graph, pile, [bar_geometry], c)
        self._diagram = builder.Build()
        self._plant = plant
        self._scene_graph = scene_graph
        self._context = self._diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._desired = plant.get_desired_state_input_port(bar_instance)
        nq = plant.num_positions()
        q_idx = np.array([[b.floating_positions_start() + k for k in range(PIECE_Q)] for b in self._bodies], int)
        v_idx = np.array(
            [[nq + b.floating_velocities_start_in_v() + k for k in range(PIECE_V)] for b in self._bodies], int
        )
        self._piece_idx = np.concatenate([q_idx, v_idx], axis=1).ravel()
        # the bar's joints in the pusher pose's order (x, y, heading, height)
        pusher_order = [self._joints[i] for i in (0, 1, 3, 2)]
        self._bar_idx = np.array(
            [j.position_start() for j in pusher_order] + [nq + j.velocity_start() for j in pusher_order], int
        )

    # -- state construction -------------------------------------------------------------
    def home_pusher(self) -> PusherPose:
        return self._pymunk.home_pusher()

    def from_planar_state(self, planar_state: np.ndarray) -> np.ndarray:
        """A multibody state with the pieces of a pymunk state (x, y, heading) standing on
        the board at rest, and the bar at the pymunk state's pusher pose."""
        planar = self._pymunk.layout
        poses = planar.carrot_poses(planar_state)
        pusher = planar.pusher(planar_state)
        state = np.zeros(self.layout.size)
        state[:PUSHER_DOF] = pusher.as_array()
        self.layout.bar(state)[:BAR_DOF] = pusher.as_array()
        pieces = self.layout.pieces(state)
        pieces[:, 0] = np.cos(0.5 * poses[:, 2])
        pieces[:, 3] = np.sin(0.5 * poses[:, 2])
        pieces[:, 4:6] = poses[:, :2]
        c = self.config
        pieces[:, 6] = 0.5 * c.height + c.foot_drop  # standing on the feet's undeformed tips
        pieces[:, 10] = UNSETTLED_SPEED  # moving, so the first update lets the pile settle
        return state

    def spawn(self, rng: np.random.Generator, center=(0.0, 0.0), half_size: float | None = None) -> np.ndarray:
        """Pymunk's spawn, pre-settled in pymunk (cheap: it separates overlaps), stood on the board."""
        return self.from_planar_state(self._pymunk.settle(self._pymunk.spawn(rng, center, half_size)))

    def at_rest(self, state: np.ndarray) -> bool:
        return not np.any(self.layout.pieces(state)[:, PIECE_Q:])

    # -- physics ------------------------------------------------------------------------
    def step(self, state: np.ndarray, pusher: PusherPose) -> np.ndarray:
        """Advance the pile by one ``time_step`` while the bar is driven from the pose last
        commanded (in ``state``) to ``pusher``. Pure: the result depends on the arguments
        only. Raises :class:`PileFault` if the result is not physical."""
        state = np.asarray(state, dtype=float)
        pieces = self.layout.pieces(state)
        target = pusher.as_array()
        if not np.all(np.isfinite(target)):
            raise ValueError(f"pusher pose must be finite, got {pusher}")
        out = state.copy()
        out[:PUSHER_DOF] = target
        touching = self.contact_active(pusher) or self.contact_active(self.layout.pusher(state))
        if not touching and not np.any(pieces[:, PIECE_Q:]):
            # raised over a resting pile: nothing to simulate. The bar moves as commanded, at
            # the command's speed (from rest, it would lag the descent that follows).
            bar = self.layout.bar(out)
            delta = target - state[:PUSHER_DOF]
            delta[2] = wrap_angle(delta[2])
            bar[:BAR_DOF], bar[BAR_DOF:] = target, delta / self.params.time_step
            return out
        c = self.config
        awake = self.awake(state, pusher)
        for _attempt in range(self.params.count):
            new_pieces, bar = self._simulate(state, target, awake)
            # a piece that came within touching of a sleeping one: run the update again with it awake
            near = self._touching_sleepers(pieces, new_pieces, awake)
            if not near.any():
                break
            awake = awake | near
        self.steps_simulated += 1
        out[PUSHER_DOF + 2 * BAR_DOF :] = new_pieces.ravel()
        out[PUSHER_DOF : PUSHER_DOF + 2 * BAR_DOF] = bar
        self.check(out)
        speed, spin = self.layout.speeds(out)
        # A piece still pressed into another or into the rim creeps out slowly; frozen,
        # it would stay there.
        still = (speed < c.rest_speed) & (spin < c.rest_angular_speed) & (self.penetrations() <= c.rest_penetration)
        if c.rest_each_piece:
            # As pymunk's pile does: a piece at rest stops, and sleeps from the next update
            # unless the bar or a moving piece can reach it.
            self.layout.pieces(out)[still, PIECE_Q:] = 0.0
        elif not self.contact_active(pusher) and still.all():
            self.layout.pieces(out)[:, PIECE_Q:] = 0.0
        return out

    def penetrations(self) -> np.ndarray:
        """(n,) every piece's deepest contact penetration (m) as the last update left the
        plant (0 for a piece touching nothing, or asleep)."""
        query = self._scene_graph.get_query_output_port().Eval(self._scene_graph.GetMyContextFromRoot(self._context))
        depth = np.zeros(self.params.count)
        for pair in query.ComputePointPairPenetration():
            for gid in (pair.id_A, pair.id_B):
                i = self._piece_of_geometry.get(gid)
                if i is not None and pair.depth > depth[i]:
                    depth[i] = pair.depth
        return depth

    def _simulate(self, state: np.ndarray, target: np.ndarray, awake: np.ndarray):
        """Run the plant over one update with the ``awake`` pieces; (new pieces (n, 13), bar (8,))."""
        p, c = self.params, self.config
        h = p.time_step
        pieces = self.layout.pieces(state)
        start = state[:PUSHER_DOF]
        placed = pieces.copy()
        asleep = np.flatnonzero(~awake)
        placed[asleep, 6] = SKY + SKY_SPACING * np.arange(len(asleep))
        x = self._plant.GetPositionsAndVelocities(self._plant_context)
        x[self._piece_idx] = placed.ravel()
        x[self._bar_idx] = self.layout.bar(state)
        self._plant.SetPositionsAndVelocities(self._plant_context, x)
        delta = target - start
        delta_q = np.array([delta[0], delta[1], delta[3], float(wrap_angle(delta[2]))])  # joint order x, y, z, yaw
        start_q = np.array([start[0], start[1], start[3], start[2]])
        for k in range(c.substeps):
            self._desired.FixValue(
                self._plant_context, np.concatenate([start_q + (k + 1) / c.substeps * delta_q, delta_q / h])
            )
            # Exactly one plant step each (a Simulator's clock would sometimes fit one
            # more or one less step into an update as round-off accumulates).
            self._plant.ExecuteForcedEvents(self._plant_context, publish=False)
        x = self._plant.GetPositionsAndVelocities(self._plant_context)
        new_pieces = x[self._piece_idx].reshape(p.count, PIECE_SIZE)
        new_pieces[:, :4] /= np.linalg.norm(new_pieces[:, :4], axis=1, keepdims=True)
        new_pieces[asleep] = pieces[asleep]
        return new_pieces, x[self._bar_idx]

    def _touching_sleepers(self, before: np.ndarray, after: np.ndarray, awake: np.ndarray) -> np.ndarray:
        """(n,) sleeping pieces that a piece which moved in this update may now touch."""
        moved = awake & (np.linalg.norm(after[:, 4:7] - before[:, 4:7], axis=1) > MOVED)
        if not moved.any() or awake.all():
            return np.zeros(len(awake), bool)
        d2 = ((before[:, None, 4:6] - after[None, moved, 4:6]) ** 2).sum(axis=2)
        return ~awake & (d2 < (2 * self._radius) ** 2).any(axis=1)

    def awake(self, state: np.ndarray, pusher: PusherPose) -> np.ndarray:
        """(n,) which pieces this update simulates: those moving, those the bar can reach
        (its path from the last command to ``pusher``, when lowered), and every piece within
        two hops of reach of these. The others sleep: for the update they are parked in
        the air, out of every contact, and keep their state. A push then costs what the
        pieces near the bar cost, not the whole pile. (Drake can lock a free body instead,
        but locking one while contacts exist crashes Drake 1.51's SAP.) Two hops: every
        piece a moving one can touch is awake, and so is every piece that one touches."""
        p, c = self.params, self.config
        pieces = self.layout.pieces(state)
        xy = pieces[:, 4:6]
        awake = np.any(pieces[:, PIECE_Q:] != 0.0, axis=1)
        reach = self._radius + c.wake_margin
        start = self.layout.pusher(state)
        if self.contact_active(pusher) or self.contact_active(start):
            a, b = np.array([start.x, start.y]), np.array([pusher.x, pusher.y])
            ab = b - a
            u = np.clip(((xy - a) @ ab) / max(ab @ ab, 1e-18), 0.0, 1.0)
            gap = np.linalg.norm(xy - (a + u[:, None] * ab), axis=1)
            awake |= gap < 0.5 * np.hypot(p.bar_width, p.bar_thickness) + reach
        for _hop in range(2):
            if not awake.any() or awake.all():
                break
            d2 = ((xy[:, None, :] - xy[None, awake, :]) ** 2).sum(axis=2)
            awake = awake | (d2 < (2 * reach) ** 2).any(axis=1)
        return awake

    def check(self, state: np.ndarray) -> None:
        """Raise :class:`PileFault` naming the first piece that is not finite, has gone
        through the board, or is beyond the rim."""
        pieces = self.layout.pieces(state)
        bad = ~np.all(np.isfinite(pieces), axis=1)
        what = "has a non-finite pose or velocity"
        if not bad.any():
            z = pieces[:, 6]
            bad = z < -self.config.escape_depth
            what = f"is more than {self.config.escape_depth * 1000:.0f} mm under the board"
        if not bad.any():
            beyond = np.abs(pieces[:, 4:6]).max(axis=1) - self.params.board.half
            bad = beyond > self.config.escape_margin
            what = f"is more than {self.config.escape_margin * 1000:.0f} mm beyond the rim"
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            x, y, z = pieces[i, 4:7]
            raise PileFault(
                f"carrot {i} {what} (at x={x:.3f}, y={y:.3f}, z={z:.3f} m); "
                f"{int(bad.sum())} of {self.params.count} pieces are so"
            )

    # -- derived quantities -------------------------------------------------------------
    def body_transforms(self, state: np.ndarray) -> list[RigidTransform]:
        """Every piece's body frame (at its centre) in B, tilt included."""
        return [
            RigidTransform(RotationMatrix(Quaternion(row[:4] / np.linalg.norm(row[:4]))), row[4:7])
            for row in self.layout.pieces(state)
        ]

    def carrot_transforms(self, state: np.ndarray) -> list[RigidTransform]:
        """Every piece's full pose in B, at its bottom face (the frame the pile plant's
        drawn prisms hang from), tilt included."""
        to_bottom = RigidTransform([0, 0, -0.5 * self.config.height])
        return [X_BC @ to_bottom for X_BC in self.body_transforms(state)]

    def bar_pose(self, state: np.ndarray) -> PusherPose:
        """Where the bar is (it lags the command by its PD tracking error)."""
        return self.layout.bar_pose(state)

    def layers(self, state: np.ndarray) -> int:
        """How many layers the pile has: 1 + the highest piece's centre height over the
        height of one piece, rounded down (a piece on another's top counts as layer 2)."""
        c = self.config
        rise = self.layout.heights(state).max() - (0.5 * c.height + c.foot_drop)
        return 1 + int(np.floor(max(rise, 0.0) / c.height + 0.25))


class _NoDeformableHalfSpaceWarning(logging.Filter):
    """Drops Drake's warning that a rigid half space takes no part in deformable contact:
    the pile's board is one, and the pile has no deformable bodies."""

    def filter(self, record: logging.LogRecord) -> bool:
        return "half spaces are not currently supported for deformable contact" not in record.getMessage()


logging.getLogger("drake").addFilter(_NoDeformableHalfSpaceWarning())

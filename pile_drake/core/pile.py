"""The carrot pile: piece shapes, the pile state vector and its pymunk physics.

No Drake here, so worker processes (data collection, the oracle) stay light.

The pile's whole state is one float64 vector (see :class:`PileLayout`), in SI units in
board frame B. :meth:`PilePhysics.step` is a *pure function* of that vector and the
commanded pusher pose: each call builds a fresh ``pymunk.Space`` from the vector, steps it
and reads it back. That costs a few milliseconds per update, but it is what makes a Drake
Context the only owner of the pile: pymunk's contact cache (warm-started impulses) would
otherwise carry history from one Context into another, and two cloned Contexts stepped in
turn would drift apart. Updates in which nothing can move (the bar is raised and every
piece is at rest) return at once, so the cost is only paid while pieces move.

pymunk works in millimetres internally: its collision slop and tolerances assume shapes
much larger than 0.1 units. :data:`MM` is the single conversion point.
"""

import math
from dataclasses import dataclass, field

import numpy as np
import pymunk

from .board import Board
from .chipmunk_space import SpaceSpec, step_space
from .config import NON_NEGATIVE, POSITIVE, Range, Validated

MM = 1000.0  # pymunk length unit per metre; the only SI <-> pymunk conversion factor
PUSHER_DOF = 4  # pusher pose in the state vector: x, y, theta (B) and height z
PIECE_DOF = 6  # per piece: x, y, theta, vx, vy, omega (B)
#: the pile's physics engines: this module's pymunk pile, and Drake's free bodies
#: (:mod:`pile_drake.multibody`, above this layer: here only its name)
PLANTS = ("pymunk", "multibody")


@dataclass
class PileParams(Validated):
    """Physical parameters of the pile simulation (SI units).

    The defaults follow the authors' public simulator, scaled so that 1 pymunk unit is
    1 mm on a 0.5 m board: pieces of radius 10 mm, an 80 mm bar, friction 0.6, heavy
    damping. ``damping`` is the fraction of velocity a free piece keeps after one second
    (pymunk's convention); with 1e-6 a piece released at the bar speed coasts about 7 mm,
    and the ``rest_speed`` threshold then stops it exactly, so pieces come to rest within
    a few tenths of a second after the bar stops (quasi-static pushing).
    """

    count: int = 100
    carrot_radius: float = 0.010
    hull_points: int = 8
    board_side: float = 0.5
    rim_walls: bool = True
    spawn_margin: float = 0.03
    friction: float = 0.6
    damping: float = 1e-6
    time_step: float = 0.05
    substeps: int = 4
    solver_iterations: int = 15
    rest_speed: float = 0.002
    rest_angular_speed: float = 0.05
    max_settle_time: float = 5.0
    bar_width: float = 0.08
    bar_thickness: float = 0.006
    contact_height: float = 0.02

    RANGES = {
        "count": Range(1, 2000),
        "carrot_radius": POSITIVE,
        "hull_points": Range(3, 64),
        "board_side": Range(0.0, 10.0, lo_open=True),
        "spawn_margin": NON_NEGATIVE,
        "friction": Range(0.0, 10.0),
        "damping": Range(0.0, 1.0, lo_open=True),
        "time_step": Range(0.0, 1.0, lo_open=True),
        "substeps": Range(1, 1000),
        "solver_iterations": Range(1, 1000),
        "rest_speed": NON_NEGATIVE,
        "rest_angular_speed": NON_NEGATIVE,
        "max_settle_time": Range(0.0, 3600.0),
        "bar_width": POSITIVE,
        "bar_thickness": POSITIVE,
        "contact_height": NON_NEGATIVE,
    }

    def validate(self) -> None:
        """Raise ValueError naming the first bad field (also run after YAML loading)."""
        super().validate()
        if self.carrot_radius * 4 > self.board_side:
            raise ValueError("PileParams.carrot_radius is too large for the board")
        if self.spawn_margin + 2 * self.carrot_radius >= self.board.half:
            raise ValueError(f"PileParams.spawn_margin {self.spawn_margin} m leaves no room on a "
                             f"{self.board_side} m board")
        if self.bar_width > self.board_side:
            raise ValueError(f"PileParams.bar_width {self.bar_width} m is wider than the {self.board_side} m board")

    @property
    def board(self) -> Board:
        return Board(self.board_side)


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
                f"pile state must have {self.size} entries for {self.count} carrots, "
                f"got shape {state.shape}"
            )
        return state[PUSHER_DOF:].reshape(self.count, PIECE_DOF)

    def carrot_poses(self, state: np.ndarray) -> np.ndarray:
        """(n, 3) array of x, y, theta of every piece."""
        return self.pieces(state)[:, :3]

    def pusher(self, state: np.ndarray) -> PusherPose:
        return PusherPose(*np.asarray(state)[:PUSHER_DOF].tolist())


@dataclass(frozen=True)
class CarrotShapes:
    """Polygon vertices (m) of every piece in its body frame, centroid at the origin."""

    vertices: tuple[np.ndarray, ...]
    areas: np.ndarray = field(repr=False)

    @staticmethod
    def random(params: PileParams, rng: np.random.Generator) -> "CarrotShapes":
        """Each piece is the convex hull of ``hull_points`` random points on a circle of
        radius ``carrot_radius`` (the paper samples "along a fixed-size circle"). Slivers
        whose area is under a third of the disc are redrawn, since real dice are chunky."""
        verts, areas = [], []
        r = params.carrot_radius
        for _ in range(params.count):
            while True:
                angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, params.hull_points))
                pts = r * np.stack([np.cos(angles), np.sin(angles)], axis=1)
                area = polygon_area(pts)
                if area >= np.pi * r * r / 3.0:
                    break
            verts.append(pts - polygon_centroid(pts))
            areas.append(area)
        return CarrotShapes(tuple(verts), np.asarray(areas))

    def __len__(self) -> int:
        return len(self.vertices)

    def world_polygons(self, poses: np.ndarray) -> list[np.ndarray]:
        """Vertices of every piece in B, for poses (n, 3) of x, y, theta."""
        out = []
        for v, (x, y, th) in zip(self.vertices, np.asarray(poses)):
            c, s = np.cos(th), np.sin(th)
            out.append(v @ np.array([[c, s], [-s, c]]) + (x, y))
        return out


def polygon_area(pts: np.ndarray) -> float:
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def polygon_centroid(pts: np.ndarray) -> np.ndarray:
    x, y = pts[:, 0], pts[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    a = 0.5 * cross.sum()
    cx = ((x + np.roll(x, -1)) * cross).sum() / (6 * a)
    cy = ((y + np.roll(y, -1)) * cross).sum() / (6 * a)
    return np.array([cx, cy])


def wrap_angle(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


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


class PilePhysics(PileEngine):
    """Quasi-static pushing of a carrot pile by a kinematic bar, as a pure step function."""

    def __init__(self, params: PileParams, shapes: CarrotShapes):
        if len(shapes) != params.count:
            raise ValueError(f"{len(shapes)} carrot shapes for a pile of {params.count}")
        self.params = params
        self.shapes = shapes
        self.layout = PileLayout(params.count)
        self._verts_mm = [[tuple(p) for p in v * MM] for v in shapes.vertices]
        # Unit areal density: masses only set the pieces' relative inertia.
        self._mass = [a * MM * MM for a in shapes.areas]
        self._moment = [pymunk.moment_for_poly(m, v) for m, v in zip(self._mass, self._verts_mm)]
        self._space_spec = SpaceSpec(
            self._verts_mm,
            self._mass,
            self._moment,
            self._wall_polygons_mm(),
            params.friction,
            params.damping,
            params.solver_iterations,
            0.5 * params.bar_width * MM,
            0.5 * params.bar_thickness * MM,
        )

    #: the space builder; tests swap in the pymunk-class reference to compare
    step_space = staticmethod(step_space)

    @staticmethod
    def random(params: PileParams, seed) -> tuple["PilePhysics", np.ndarray]:
        """Draw the piece shapes and a settled initial state from ``seed``."""
        rng = np.random.default_rng(seed)
        physics = PilePhysics(params, CarrotShapes.random(params, rng))
        return physics, physics.settle(physics.spawn(rng))

    # -- state construction ----------------------------------------------------------
    def home_pusher(self) -> PusherPose:
        """Where the bar waits, raised, before the first push: over the near rim."""
        return PusherPose(0.0, -self.params.board.half, 0.5 * np.pi, 0.1)

    def spawn(self, rng: np.random.Generator, center=(0.0, 0.0), half_size: float | None = None) -> np.ndarray:
        """Scatter the pieces uniformly over a square region (default: the whole board
        less ``spawn_margin``), rejecting most overlaps."""
        p = self.params
        lim = p.board.half - p.spawn_margin
        half = lim if half_size is None else float(half_size)
        cx, cy = (float(v) for v in center)
        lo = np.array([max(cx - half, -lim), max(cy - half, -lim)])
        hi = np.array([min(cx + half, lim), min(cy + half, lim)])
        if np.any(hi <= lo):
            raise ValueError(f"spawn region centre {center}, half size {half} m lies off the board")
        min_d2 = (1.8 * p.carrot_radius) ** 2
        placed = np.empty((p.count, 2))
        for i in range(p.count):
            for _attempt in range(50):
                xy = rng.uniform(lo, hi)
                if i == 0 or np.min(np.sum((placed[:i] - xy) ** 2, axis=1)) >= min_d2:
                    break
            placed[i] = xy  # crowded piles keep the last draw; settling separates it
        state = np.zeros(self.layout.size)
        state[:PUSHER_DOF] = self.home_pusher().as_received().as_array()
        pieces = self.layout.pieces(state)
        pieces[:, :2] = placed
        pieces[:, 2] = rng.uniform(-np.pi, np.pi, p.count)
        # Mark every piece as moving so the first update resolves any overlap.
        pieces[:, 3] = 2 * p.rest_speed
        return state

    def at_rest(self, state: np.ndarray) -> bool:
        return not np.any(self.layout.pieces(state)[:, 3:])

    # -- physics ---------------------------------------------------------------------
    def step(self, state: np.ndarray, pusher: PusherPose) -> np.ndarray:
        """Advance the pile by one ``time_step`` while the bar moves from the pose in
        ``state`` to ``pusher``. Pure: the result depends on the arguments only."""
        state = np.asarray(state, dtype=float)
        pieces = self.layout.pieces(state)
        target = np.array([pusher.x, pusher.y, pusher.theta, pusher.z], dtype=float)
        if not np.all(np.isfinite(target)):
            raise ValueError(f"pusher pose must be finite, got {pusher}")
        out = state.copy()
        out[:PUSHER_DOF] = target
        touching = self.contact_active(pusher)
        if not touching and not np.any(pieces[:, 3:]):
            return out

        p = self.params
        h = p.time_step
        mm = pieces.copy()
        mm[:, [0, 1, 3, 4]] *= MM
        bar = None
        if touching:
            start = state[:PUSHER_DOF]
            bar = (
                start[0] * MM,
                start[1] * MM,
                start[2],
                (target[0] - start[0]) * MM / h,
                (target[1] - start[1]) * MM / h,
                float(wrap_angle(target[2] - start[2])) / h,
            )
        new = self.step_space(self._space_spec, mm, bar, h / p.substeps, p.substeps)
        new[:, [0, 1, 3, 4]] /= MM
        new[:, 2] = wrap_angle(new[:, 2])
        speed = np.hypot(new[:, 3], new[:, 4])
        resting = (speed < p.rest_speed) & (np.abs(new[:, 5]) < p.rest_angular_speed)
        new[resting, 3:] = 0.0
        out[PUSHER_DOF:] = new.ravel()
        return out

    def _wall_polygons_mm(self) -> list[list[tuple[float, float]]]:
        """Thick static rim walls just outside the board so no piece can leave it."""
        if not self.params.rim_walls:
            return []
        half = self.params.board.half * MM
        t = 100.0  # wall thickness, mm: far thicker than any update's travel
        out = []
        for cx, cy, w, hgt in (
            (0.0, half + t / 2, 2 * half + 2 * t, t),
            (0.0, -half - t / 2, 2 * half + 2 * t, t),
            (half + t / 2, 0.0, t, 2 * half + 2 * t),
            (-half - t / 2, 0.0, t, 2 * half + 2 * t),
        ):
            out.append([(cx + sx * w / 2, cy + sy * hgt / 2) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
        return out

    # -- derived quantities ----------------------------------------------------------

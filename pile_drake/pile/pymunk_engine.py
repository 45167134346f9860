"""The pymunk engine of the carrot pile: quasi-static pushing as a pure step function.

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

import numpy as np
import pymunk

from .chipmunk_space import SpaceSpec, step_space
from .engine import PileEngine
from .params import PileParams
from .shapes import CarrotShapes
from .state import PUSHER_DOF, PileLayout, PusherPose, wrap_angle

MM = 1000.0  # pymunk length unit per metre; the only SI <-> pymunk conversion factor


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

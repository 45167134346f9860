"""Build, step and read back a throw-away Chipmunk space through pymunk's C bindings.

:meth:`pile_drake.pile.pymunk_engine.PilePhysics.step` builds a fresh space on every update (see
that module for why). Through pymunk's Python classes, building costs ~40 us per piece of
attribute guards and weak references, far more than stepping. The same Chipmunk calls
made directly through pymunk's cffi library (``pymunk._chipmunk``, the library pymunk
itself wraps) make a pushing update ~5x faster (``benchmarks/pile_update.py``) and give
bit-identical results;
``tests/test_pile_physics.py`` checks that against the plain pymunk build in
:func:`step_space_reference`.

``pymunk._chipmunk`` is private: pymunk may rename or drop any of it in any release. So
the functions and types used here are listed in :data:`PRIVATE_FUNCTIONS` and
:data:`PRIVATE_TYPES`, and importing this module checks they all exist
(:func:`require_private_api`), raising one :class:`ImportError` that names the installed
pymunk version, what is missing and the range this was tested with
(:data:`TESTED_PYMUNK`), rather than failing mid-step. The check sees names only, not
signatures; ``tests/test_chipmunk_space.py`` checks the lists match the code.

All lengths here are in pymunk units (mm), as the caller converts.
"""

from __future__ import annotations

import importlib.metadata

import numpy as np
import pymunk

#: pymunk releases whose private cffi library was checked to have everything below.
TESTED_PYMUNK = ">=7.0,<7.5"

#: Every ``lib.<name>`` this module calls.
PRIVATE_FUNCTIONS = (
    "cpSpaceNew",
    "cpSpaceSetIterations",
    "cpSpaceSetDamping",
    "cpSpaceGetStaticBody",
    "cpSpaceAddShape",
    "cpSpaceAddBody",
    "cpSpaceStep",
    "cpSpaceFree",
    "cpBodyNew",
    "cpBodyNewKinematic",
    "cpBodySetPosition",
    "cpBodySetAngle",
    "cpBodySetVelocity",
    "cpBodySetAngularVelocity",
    "cpBodyGetPosition",
    "cpBodyGetVelocity",
    "cpBodyGetAngle",
    "cpBodyGetAngularVelocity",
    "cpBodyFree",
    "cpPolyShapeNew",
    "cpSegmentShapeNew",
    "cpShapeSetFriction",
    "cpShapeFree",
)

#: Every C type this module makes with ``ffi.new``.
PRIVATE_TYPES = ("cpTransform *", "cpVect[]")


def check_private_api(lib, ffi) -> list[str]:
    """What of :data:`PRIVATE_FUNCTIONS` ``lib`` lacks and of :data:`PRIVATE_TYPES` ``ffi``
    cannot make, as ``lib.<name>`` and ``ffi type '<type>'``; empty when all is there."""
    missing = [f"lib.{name}" for name in PRIVATE_FUNCTIONS if not hasattr(lib, name)]
    for ctype in PRIVATE_TYPES:
        try:
            ffi.typeof(ctype)
        except Exception:  # cffi raises ffi.error, a plain Exception subclass
            missing.append(f"ffi type '{ctype}'")
    return missing


def installed_pymunk_version() -> str:
    """The installed pymunk's release: its distribution metadata, else ``pymunk.version``
    (pymunk 7.0.0 sets ``pymunk.version`` to "2.0.0", its Chipmunk fork's version)."""
    try:
        return importlib.metadata.version("pymunk")
    except importlib.metadata.PackageNotFoundError:
        return getattr(pymunk, "version", "of unknown version")


def _private_api_error(missing: list[str]) -> ImportError:
    version = installed_pymunk_version()
    return ImportError(
        f"pile_drake.pile.chipmunk_space drives Chipmunk through pymunk's private cffi "
        f"library (pymunk._chipmunk), but the installed pymunk {version} lacks: "
        f"{', '.join(missing)}. It was tested with pymunk{TESTED_PYMUNK}; "
        f'install one of those: pip install "pymunk{TESTED_PYMUNK}"'
    )


def require_private_api(lib, ffi) -> None:
    """Raise :class:`ImportError` unless :func:`check_private_api` finds nothing missing."""
    missing = check_private_api(lib, ffi)
    if missing:
        raise _private_api_error(missing)


def load_private_api():
    """Import pymunk's cffi ``(ffi, lib)`` and :func:`require_private_api` them."""
    try:
        from pymunk._chipmunk import ffi, lib
    except ImportError as e:
        raise _private_api_error([f"pymunk._chipmunk.ffi/lib ({e})"]) from e
    require_private_api(lib, ffi)
    return ffi, lib


ffi, lib = load_private_api()

_IDENTITY = ffi.new("cpTransform *", [1.0, 0.0, 0.0, 1.0, 0.0, 0.0])[0]


class SpaceSpec:
    """What is fixed between updates: piece geometry, masses, walls, solver settings."""

    def __init__(self, verts_mm, masses, moments, walls_mm, friction, damping, iterations, bar_half_width, bar_radius):
        self.verts = [ffi.new("cpVect[]", [tuple(p) for p in v]) for v in verts_mm]
        self.nverts = [len(v) for v in verts_mm]
        self.verts_py = [[tuple(p) for p in v] for v in verts_mm]
        self.masses = [float(m) for m in masses]
        self.moments = [float(i) for i in moments]
        self.walls = [ffi.new("cpVect[]", [tuple(p) for p in w]) for w in walls_mm]
        self.walls_py = [[tuple(p) for p in w] for w in walls_mm]
        self.friction = float(friction)
        self.damping = float(damping)
        self.iterations = int(iterations)
        self.bar_half_width = float(bar_half_width)
        self.bar_radius = float(bar_radius)


def step_space(spec: SpaceSpec, pieces: np.ndarray, bar, dt: float, substeps: int) -> np.ndarray:
    """Build a space with ``pieces`` (n, 6: x, y, angle, vx, vy, omega, mm) and, if ``bar``
    is not None, a kinematic bar ``(x, y, angle, vx, vy, omega)``; step it ``substeps``
    times by ``dt``; return the pieces' new (n, 6) state."""
    space = lib.cpSpaceNew()
    shapes, bodies = [], []
    try:
        lib.cpSpaceSetIterations(space, spec.iterations)
        lib.cpSpaceSetDamping(space, spec.damping)
        static = lib.cpSpaceGetStaticBody(space)
        for w in spec.walls:
            s = lib.cpPolyShapeNew(static, 4, w, _IDENTITY, 0.0)
            lib.cpShapeSetFriction(s, spec.friction)
            lib.cpSpaceAddShape(space, s)
            shapes.append(s)
        for i, row in enumerate(pieces.tolist()):
            b = _add_body(space, lib.cpBodyNew(spec.masses[i], spec.moments[i]), row, bodies)
            s = lib.cpPolyShapeNew(b, spec.nverts[i], spec.verts[i], _IDENTITY, 0.0)
            lib.cpShapeSetFriction(s, spec.friction)
            lib.cpSpaceAddShape(space, s)
            shapes.append(s)
        piece_bodies = list(bodies)
        if bar is not None:
            b = _add_body(space, lib.cpBodyNewKinematic(), bar, bodies)
            hw = spec.bar_half_width
            s = lib.cpSegmentShapeNew(b, (0.0, -hw), (0.0, hw), spec.bar_radius)
            lib.cpShapeSetFriction(s, spec.friction)
            lib.cpSpaceAddShape(space, s)
            shapes.append(s)
        for _ in range(substeps):
            lib.cpSpaceStep(space, dt)
        out = np.empty((len(piece_bodies), 6))
        for i, b in enumerate(piece_bodies):
            p = lib.cpBodyGetPosition(b)
            v = lib.cpBodyGetVelocity(b)
            out[i] = (p.x, p.y, lib.cpBodyGetAngle(b), v.x, v.y, lib.cpBodyGetAngularVelocity(b))
        return out
    finally:
        lib.cpSpaceFree(space)
        for s in shapes:
            lib.cpShapeFree(s)
        for b in bodies:
            lib.cpBodyFree(b)


def _add_body(space, body, state, bodies: list):
    """Add ``body`` to ``space`` with pose and velocity ``(x, y, angle, vx, vy, omega)``."""
    x, y, a, vx, vy, w = state
    bodies.append(body)
    lib.cpSpaceAddBody(space, body)
    lib.cpBodySetPosition(body, (x, y))
    lib.cpBodySetAngle(body, a)
    lib.cpBodySetVelocity(body, (vx, vy))
    lib.cpBodySetAngularVelocity(body, w)
    return body


def step_space_reference(spec: SpaceSpec, pieces: np.ndarray, bar, dt: float, substeps: int) -> np.ndarray:
    """:func:`step_space` written with pymunk's public classes: the readable reference
    the fast path is tested against."""
    space = pymunk.Space()
    space.iterations = spec.iterations
    space.damping = spec.damping
    for w in spec.walls_py:
        s = pymunk.Poly(space.static_body, w)
        s.friction = spec.friction
        space.add(s)
    bodies = []
    for i, (x, y, a, vx, vy, w) in enumerate(pieces.tolist()):
        b = pymunk.Body(spec.masses[i], spec.moments[i])
        b.position, b.angle, b.velocity, b.angular_velocity = (x, y), a, (vx, vy), w
        s = pymunk.Poly(b, spec.verts_py[i])
        s.friction = spec.friction
        space.add(b, s)
        bodies.append(b)
    if bar is not None:
        bx, by, ba, bvx, bvy, bw = bar
        b = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        b.position, b.angle, b.velocity, b.angular_velocity = (bx, by), ba, (bvx, bvy), bw
        s = pymunk.Segment(b, (0.0, -spec.bar_half_width), (0.0, spec.bar_half_width), spec.bar_radius)
        s.friction = spec.friction
        space.add(b, s)
    for _ in range(substeps):
        space.step(dt)
    return np.array(
        [(b.position.x, b.position.y, b.angle, b.velocity.x, b.velocity.y, b.angular_velocity) for b in bodies]
    ).reshape(-1, 6)

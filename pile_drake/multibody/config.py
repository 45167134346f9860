"""MultibodyPileConfig: the contact model and parameters of the multibody pile (no Drake
imports, so scenarios load without Drake; no ``from __future__ import annotations``:
Drake's YAML loader reads the field types). ``docs/multibody.md`` gives the reasons and
the measurements behind every default."""

from dataclasses import dataclass

from ..util.config import NON_NEGATIVE, POSITIVE, Range, Validated

CONTACT_APPROXIMATIONS = ("sap", "similar", "lagged")


@dataclass
class MultibodyPileConfig(Validated):
    """Drake's contact physics for the pile (SI units).

    Each piece is its pymunk polygon extruded ``height`` high (a ``Convex``), with
    ``foot_count`` small spheres at the corners of each flat face, standing ``foot_drop``
    proud of it: point contact between a flat face and a flat surface gives one contact
    point that jumps between corners, and the piece rocks and sinks into it (SAP's
    near-rigid regularisation makes a light piece's corner contact soft); four feet are a
    stable stand, and far cheaper than a hydroelastic patch. Feet on both faces, since
    pieces flip. The feet touch the board and the other pieces; the prism touches the
    other pieces, the bar, the rim and, when the piece is on its side, the board. Prisms are shrunk by ``inset`` so that the pymunk
    pile a multibody pile starts from (pymunk lets pieces overlap by its collision slop)
    does not start in deep contact. ``prism_on_board`` False leaves the board to the feet
    alone (a prism's flat face on the board is one jumping contact point);
    ``feet_on_pieces`` False lets feet touch the board only. docs/multibody.md has what was
    measured either way: neither is better than the default.

    ``substeps`` discrete steps of the plant (SAP) make one pile update
    (``PileParams.time_step``). A piece slower than ``rest_speed`` (and
    ``rest_angular_speed``) in no contact deeper than ``rest_penetration`` is at rest: its
    velocity is zeroed after the update, as pymunk's pile does. Each update simulates only
    the pieces that move or that the bar or a moving piece can reach (within
    ``wake_margin`` of touching); the rest sleep, out of every contact, for that update. A
    pile at rest with the bar raised is not simulated at all. ``rest_each_piece`` False
    zeroes velocities only when the whole pile is at rest with the bar raised (slower: a
    settling pile keeps every piece it ever moved awake).
    The robot holds the bar's weight (``bar_mass``, light, so that it stops on what it
    meets) and presses down with at most ``bar_press_limit``: a piece pinched under the
    bar by more shoots out sideways.
    Contact damping: SAP models it as a linear Kelvin-Voigt term with a relaxation time,
    each geometry's own (the pieces' prisms and feet and the rim ``relaxation_time``, the
    board ``board_relaxation_time``, the bar ``bar_relaxation_time``), a pair's the sum of
    its two (Drake's rule); ``dissipation`` (Hunt-Crossley, s/m) is what the ``similar``
    and ``lagged`` approximations use, and SAP ignores it. A piece pressed ``x`` into a
    neighbour parts at about ``x`` over the pair's relaxation time: short between pieces,
    so that a pile a push has squeezed comes to rest before the image; long against the
    board and the bar, so that a piece does not bounce on its feet nor fly off a bar that
    lands on or pinches it.
    A piece below ``escape_depth`` under the board, or further than ``escape_margin``
    beyond the rim, has escaped: the step raises :class:`~pile_drake.util.faults.PileFault`.
    """

    height: float = 0.010
    inset: float = 0.0002
    prism_on_board: bool = True
    feet_on_pieces: bool = True
    substeps: int = 6
    contact_approximation: str = "sap"
    near_rigid_threshold: float = 0.3
    point_stiffness: float = 1e4
    dissipation: float = 10.0
    relaxation_time: float = 0.02
    board_relaxation_time: float = 0.18
    bar_relaxation_time: float = 0.18
    board_friction: float = 0.5
    density: float = 1000.0
    foot_count: int = 8
    foot_radius: float = 0.001
    foot_drop: float = 0.0005
    rim_height: float = 0.05
    ceiling_height: float = 0.025
    bar_mass: float = 0.02
    bar_force_limit: float = 2.0
    bar_torque_limit: float = 0.3
    bar_press_limit: float = 0.3
    bar_kp: float = 2000.0
    bar_kd: float = 100.0
    bar_yaw_kp: float = 50.0
    bar_yaw_kd: float = 5.0
    rest_speed: float = 0.001
    rest_angular_speed: float = 0.1
    rest_penetration: float = 0.0005
    rest_each_piece: bool = True
    wake_margin: float = 0.005
    escape_depth: float = 0.01
    escape_margin: float = 0.05

    RANGES = {
        "height": Range(0.001, 0.1),
        "inset": Range(0.0, 0.002),
        "substeps": Range(1, 1000),
        "near_rigid_threshold": Range(0.0, 1.0),
        "point_stiffness": Range(1.0, 1e9),
        "dissipation": NON_NEGATIVE,
        "relaxation_time": NON_NEGATIVE,
        "board_relaxation_time": NON_NEGATIVE,
        "bar_relaxation_time": NON_NEGATIVE,
        "board_friction": Range(0.0, 10.0),
        # Real pieces: cork (~120 kg/m^3) to steel (~7800); a 1e-30 piece was a Drake
        # RuntimeError deep in the first step (a mass below its inertia check's bounds).
        "density": Range(10.0, 20000.0),
        "foot_count": Range(3, 64),
        "foot_radius": Range(0.0, 0.01, lo_open=True),
        "foot_drop": Range(0.0, 0.01),
        "rim_height": Range(0.0, 1.0, lo_open=True),
        "ceiling_height": NON_NEGATIVE,
        "bar_mass": Range(1e-4, 10.0),
        "bar_force_limit": POSITIVE,
        "bar_torque_limit": POSITIVE,
        "bar_press_limit": POSITIVE,
        "bar_kp": POSITIVE,
        "bar_kd": NON_NEGATIVE,
        "bar_yaw_kp": POSITIVE,
        "bar_yaw_kd": NON_NEGATIVE,
        "rest_speed": NON_NEGATIVE,
        "rest_angular_speed": NON_NEGATIVE,
        "rest_penetration": NON_NEGATIVE,
        "wake_margin": NON_NEGATIVE,
        "escape_depth": POSITIVE,
        "escape_margin": POSITIVE,
    }

    def validate(self) -> None:
        """Raise ValueError naming the first bad field (also run after YAML loading)."""
        super().validate()
        if self.ceiling_height and not 2 * self.height < self.ceiling_height < self.rim_height:
            raise ValueError(
                f"MultibodyPileConfig.ceiling_height ({self.ceiling_height} m) must lie between two "
                f"pieces' height ({2 * self.height} m) and the rim's ({self.rim_height} m), or be 0 (none)"
            )
        if self.contact_approximation not in CONTACT_APPROXIMATIONS:
            raise ValueError(
                f"MultibodyPileConfig.contact_approximation must be one of "
                f"{', '.join(CONTACT_APPROXIMATIONS)}, got {self.contact_approximation!r}"
            )
        if self.foot_drop >= self.foot_radius:
            raise ValueError(
                f"MultibodyPileConfig.foot_drop ({self.foot_drop} m) must be smaller than "
                f"foot_radius ({self.foot_radius} m)"
            )

"""Scenario dataclasses of the arm and the rendered camera (no Drake imports; no
``from __future__ import annotations``: Drake's YAML loader reads the field types)."""

from dataclasses import dataclass, field

import numpy as np

from ..pile.push_cycle import PushCycle
from ..util.config import NON_NEGATIVE, POSITIVE, Range, Validated


@dataclass
class ArmPushCycle(Validated):
    """What the arm adds to the push cycle: the home pose (bar centre in B and height, m;
    beside the board, out of the camera's view), the retreat duration (s), the IK waypoint
    spacing in contact (s), the allowed tool pitch about the bar's bottom edge (rad), the margin (rad)
    kept from every joint limit, the IK's anchor posture (rad) and the simulated arm's
    time step and controller gains."""

    home: list[float] = field(default_factory=lambda: [-0.4, -0.2, 0.15])
    retreat_time: float = 1.25
    dt_contact: float = 0.05
    max_pitch: float = 0.5
    position_tolerance: float = 2e-4
    joint_margin: float = 0.03
    nominal_posture: list[float] = field(default_factory=lambda: [1.5708, 0.5, 0.0, -1.5, 0.0, 1.1, 0.0])
    time_step: float = 0.002
    kp: float = 400.0
    kd: float = 40.0
    ki: float = 0.0

    RANGES = {
        "retreat_time": POSITIVE,
        "dt_contact": Range(0.0, 1.0, lo_open=True),
        "max_pitch": Range(0.0, 1.5),
        "position_tolerance": Range(0.0, 0.05, lo_open=True),
        "joint_margin": Range(0.0, 0.49),
        "time_step": Range(0.0, 0.1, lo_open=True),
        "kp": POSITIVE,
        "kd": NON_NEGATIVE,
        "ki": NON_NEGATIVE,
    }

    def validate(self) -> None:
        """Raise ValueError naming the first bad field."""
        super().validate()
        if len(self.home) != 3:
            raise ValueError(f"ArmPushCycle.home must be 3 numbers (x, y, z in B), got {self.home!r}")
        if len(self.nominal_posture) != 7:
            raise ValueError(f"ArmPushCycle.nominal_posture must be 7 joint angles, got {self.nominal_posture!r}")

    def check_fits(self, cycle: PushCycle, max_length: float) -> None:
        """Raise if push, lift, retreat and settling do not fit in the push period."""
        busy = cycle.latch_delay + cycle.push_start + max_length / cycle.speed + cycle.lift_time + self.retreat_time
        if busy + cycle.min_settle_time > cycle.period + 1e-9:
            raise ValueError(
                f"with the arm's {self.retreat_time} s retreat, a {max_length} m push needs a push period of at "
                f"least {busy + cycle.min_settle_time:.2f} s, but push_cycle.period is {cycle.period} s"
            )


def arm_push_cycle() -> PushCycle:
    """The push cycle the arm scenario uses: slower approach (from home), a lower raised
    height (reach) and a 6 s period for the retreat."""
    return PushCycle(period=6.0, approach_time=1.5, lower_time=0.4, raised_height=0.05)


@dataclass
class RenderedCameraSpec(Validated):
    """A pinhole colour camera looking at ``target`` from ``eye`` (both in B, m), image
    ``width`` x ``height`` pixels, vertical field of view ``fov_y`` (rad). ``up`` (in B)
    fixes the roll: it points to the top of the image."""

    eye: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    target: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    up: list[float] = field(default_factory=lambda: [0.0, 1.0, 0.0])
    width: int = 480
    height: int = 480
    fov_y: float = 0.62
    light_intensity: float = 1.0  # the scene's light (straight down), as a room's lighting varies
    light_color: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0])  # RGB in [0, 1]: warm or cold white

    RANGES = {
        "width": Range(8, 8192),
        "height": Range(8, 8192),
        "fov_y": Range(0.0, 3.1, lo_open=True),
        "light_intensity": Range(0.0, 10.0, lo_open=True),
    }

    def validate(self) -> None:
        super().validate()
        if len(self.light_color) != 3 or not all(0 <= c <= 1 for c in self.light_color):
            raise ValueError(
                f"RenderedCameraSpec.light_color must be 3 numbers in [0, 1] (RGB), got {self.light_color!r}"
            )
        for name in ("eye", "target", "up"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise ValueError(f"RenderedCameraSpec.{name} must be 3 finite numbers, got {getattr(self, name)!r}")
        if np.linalg.norm(np.subtract(self.target, self.eye)) < 1e-6:
            raise ValueError("RenderedCameraSpec.eye and target must differ")

    def rotation_BC(self) -> np.ndarray:
        """Columns: the optical frame's x (image right), y (image down), z (forward) in B."""
        z = np.subtract(self.target, self.eye).astype(float)
        z /= np.linalg.norm(z)
        x = np.cross(z, np.asarray(self.up, dtype=float))
        if np.linalg.norm(x) < 1e-9:
            raise ValueError("RenderedCameraSpec.up is parallel to the viewing direction")
        x /= np.linalg.norm(x)
        return np.column_stack([x, np.cross(z, x), z])


def oblique_camera() -> RenderedCameraSpec:
    """The oblique camera of the tests, examples and benchmarks: 0.75 m to the right of the
    board's centre and 0.65 m up (about 40 degrees down), looking at the centre."""
    return RenderedCameraSpec(eye=[0.75, 0.1, 0.65], fov_y=0.8)

"""What the LCM path is configured by: channel names, the safety layer's limits and
watchdogs, and the simulated robot's publishing rates (no Drake imports)."""

from dataclasses import dataclass

from ..util.config import POSITIVE, Range, Validated


@dataclass
class LcmChannels(Validated):
    """LCM channel names. ``status`` and ``command`` are the iiwa driver's
    (``lcmt_iiwa_status``, ``lcmt_iiwa_command``), ``camera`` carries ``lcmt_image_array``
    and ``truth`` (simulation only, for evaluation) the carrots' true poses as
    ``lcmt_scope`` (x, y, theta in B per piece)."""

    status: str = "IIWA_STATUS"
    command: str = "IIWA_COMMAND"
    camera: str = "PILE_CAMERA"
    truth: str = "PILE_TRUTH"

    def validate(self) -> None:
        super().validate()
        names = [self.status, self.command, self.camera, self.truth]
        if any(not n or not n.strip() for n in names) or len(set(names)) != 4:
            raise ValueError(f"the LCM channels must be four different non-empty names, got {names}")


@dataclass
class HardwareSafety(Validated):
    """The safety layer: watchdogs on the robot's status (``status_timeout``, s) and the
    camera (``image_timeout``, s), wall-clock time since the last valid message; the
    margin (rad) every joint command keeps from the position limits, the fraction of the
    velocity limits it may use, and the largest distance (rad) between a command and the
    measured position. ``hold_time`` (s): how long the arm is told to hold before the
    controller exits after a stop or Ctrl-C."""

    status_timeout: float = 0.1
    image_timeout: float = 2.0
    joint_margin: float = 0.02
    velocity_fraction: float = 0.95
    max_deviation: float = 1.0
    hold_time: float = 0.1
    startup_timeout: float = 5.0

    RANGES = {
        "status_timeout": Range(0.0, 60.0, lo_open=True),
        "image_timeout": Range(0.0, 600.0, lo_open=True),
        "joint_margin": Range(0.0, 0.49),
        "velocity_fraction": Range(0.0, 1.0, lo_open=True),
        "max_deviation": POSITIVE,
        "hold_time": Range(0.0, 10.0),
        "startup_timeout": Range(0.0, 600.0, lo_open=True),
    }


@dataclass
class RobotSimRates(Validated):
    """What the simulated robot publishes how often (s): the camera image and the true
    carrot poses. The status goes out at the driver's 200 Hz."""

    camera_period: float = 0.5
    truth_period: float = 0.1

    RANGES = {"camera_period": Range(0.01, 60.0), "truth_period": Range(0.005, 60.0)}

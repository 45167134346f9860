"""What the LCM path is configured by: channel names, the safety layer's limits and
watchdogs, and the simulated robot's publishing rates (no Drake imports)."""

from dataclasses import dataclass, field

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
    """The safety layer and the watchdogs of the command stream.

    Watchdogs (wall-clock s, checked by the command stream itself): ``status_timeout``,
    the longest time without a status received; ``command_timeout``, the longest gap
    between two commands sent (the stream itself stalled); ``image_timeout``, the longest
    time without a valid camera image; ``startup_timeout``, the wait for the first status.

    Every command: ``joint_margin`` (rad) from the position limits, at most
    ``velocity_fraction`` of the velocity limits over one nominal status period per step,
    at most ``acceleration_limit`` (rad/s², every joint) from one step to the next, at most
    ``max_deviation`` (rad) from the measured position, and the tool (both ends of the bar's
    bottom edge) inside the box ``workspace_lower`` .. ``workspace_upper`` (x, y, z in the
    board frame, m; the floor just under the board's surface). ``hold_time`` (s): how long
    the arm is held, every status answered, after a stop or Ctrl-C before the controller
    exits."""

    status_timeout: float = 0.1
    command_timeout: float = 0.05
    image_timeout: float = 2.0
    joint_margin: float = 0.02
    velocity_fraction: float = 0.95
    acceleration_limit: float = 100.0
    max_deviation: float = 0.25
    workspace_lower: list[float] = field(default_factory=lambda: [-0.5, -0.38, -0.01])
    workspace_upper: list[float] = field(default_factory=lambda: [0.38, 0.38, 0.35])
    hold_time: float = 0.1
    startup_timeout: float = 5.0

    RANGES = {
        "status_timeout": Range(0.0, 60.0, lo_open=True),
        "command_timeout": Range(0.0, 60.0, lo_open=True),
        "image_timeout": Range(0.0, 600.0, lo_open=True),
        "joint_margin": Range(0.0, 0.49),
        "velocity_fraction": Range(0.0, 1.0, lo_open=True),
        "acceleration_limit": POSITIVE,
        "max_deviation": POSITIVE,
        "hold_time": Range(0.0, 10.0),
        "startup_timeout": Range(0.0, 600.0, lo_open=True),
    }

    def validate(self) -> None:
        super().validate()
        lo, hi = self.workspace_lower, self.workspace_upper
        if len(lo) != 3 or len(hi) != 3 or any(not (a < b) for a, b in zip(lo, hi)):
            raise ValueError(f"the tool workspace needs three lower bounds under three upper ones, got {lo} and {hi}")


@dataclass
class RobotSimRates(Validated):
    """What the simulated robot publishes how often (s): the camera image and the true
    carrot poses. The status goes out at the driver's 200 Hz."""

    camera_period: float = 0.5
    truth_period: float = 0.1

    RANGES = {"camera_period": Range(0.01, 60.0), "truth_period": Range(0.005, 60.0)}

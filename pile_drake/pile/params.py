"""The pile's parameters: how many carrots, their sizes, friction, the rim and the board."""

from dataclasses import dataclass

from ..util.config import NON_NEGATIVE, POSITIVE, Range, Validated
from .board import Board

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
            raise ValueError(
                f"PileParams.spawn_margin {self.spawn_margin} m leaves no room on a {self.board_side} m board"
            )
        if self.bar_width > self.board_side:
            raise ValueError(f"PileParams.bar_width {self.bar_width} m is wider than the {self.board_side} m board")

    @property
    def board(self) -> Board:
        return Board(self.board_side)

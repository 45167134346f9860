"""The four ArUco markers around the board: their dictionary, ids and size, and where each
marker's corners lie in board frame B.

One marker stands diagonally beyond each corner of the board's square, ``gap`` metres out
from both edges, so a carrot on the board never covers one and the pusher rarely does.
Drawn upright (the marker's top edge faces +y of B), so the marker's own corner order
(top-left, top-right, bottom-right, bottom-left) is a fixed order of board points."""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from ..pile.board import Board
from ..util.config import Range, Validated

#: ArUco dictionaries a layout may name: the 4 x 4 to 7 x 7 families OpenCV predefines.
DICTIONARIES = tuple(f"DICT_{b}X{b}_{n}" for b in (4, 5, 6, 7) for n in (50, 100, 250, 1000))

# Board corners in the order of MarkerLayout.ids: (-x,+y), (+x,+y), (+x,-y), (-x,-y).
CORNER_SIGNS = np.array([[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]])


@dataclass
class MarkerLayout(Validated):
    """Four ArUco markers, one diagonally beyond each corner of the board.

    ``ids`` are the markers at the board corners (-x,+y), (+x,+y), (+x,-y), (-x,-y), in
    that order (far-left, far-right, near-right, near-left as seen from the robot).
    ``marker_side`` is the edge (m) of the marker's black square (its border included);
    ``gap`` (m) separates the marker from both edges of the board at its corner. Every
    marker is drawn upright: its top edge faces +y of B."""

    dictionary: str = "DICT_4X4_50"
    ids: list[int] = field(default_factory=lambda: [0, 1, 2, 3])
    marker_side: float = 0.06
    gap: float = 0.03  # clear of a 2 cm rim around the board, as the simulated board has

    RANGES = {
        "ids": Range(0, 999),
        "marker_side": Range(0.0, 1.0, lo_open=True),
        "gap": Range(0.0, 1.0),
    }

    def validate(self) -> None:
        super().validate()
        if self.dictionary not in DICTIONARIES:
            raise ValueError(
                f"MarkerLayout.dictionary must be one of {', '.join(DICTIONARIES)}, got {self.dictionary!r}"
            )
        if len(self.ids) != 4 or len(set(self.ids)) != 4:
            raise ValueError(f"MarkerLayout.ids must be 4 different marker ids, got {list(self.ids)!r}")
        size = int(self.dictionary.rsplit("_", 1)[1])
        if max(self.ids) >= size:
            raise ValueError(f"MarkerLayout.ids must be < {size} for {self.dictionary}, got {list(self.ids)!r}")

    def aruco_dictionary(self):
        """The OpenCV ``aruco.Dictionary`` named by :attr:`dictionary`."""
        return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))

    def extent(self, board: Board) -> float:
        """Half-width (m) of the square that holds the board and the four markers."""
        return board.half + self.gap + self.marker_side


def marker_corners(layout: MarkerLayout, board: Board = Board()) -> dict[int, np.ndarray]:
    """Board coordinates (m) of every marker's four corners: id -> (4, 2), in ArUco's
    corner order (top-left, top-right, bottom-right, bottom-left of the marker as drawn,
    top = +y)."""
    near, far = board.half + layout.gap, board.half + layout.gap + layout.marker_side
    out = {}
    for marker_id, (sx, sy) in zip(layout.ids, CORNER_SIGNS):
        xs = sorted((sx * near, sx * far))  # left, right edge of this marker
        ys = sorted((sy * near, sy * far))  # bottom, top edge
        out[int(marker_id)] = np.array([[xs[0], ys[1]], [xs[1], ys[1]], [xs[1], ys[0]], [xs[0], ys[0]]])
    return out

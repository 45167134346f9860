"""The printable marker sheet: the board area and the four markers at true scale, to print
and lay under (or cut out and glue beside) the board; and the markers as texture files
for a rendered scene."""

from __future__ import annotations

import cv2
import numpy as np

from ..pile.board import Board
from .marker_layout import CORNER_SIGNS, MarkerLayout, marker_corners


def sheet_homography(layout: MarkerLayout, board: Board, pixels_per_metre: float) -> np.ndarray:
    """3 x 3 board-to-pixel homography of :func:`marker_sheet`'s image (pixel centres at
    integer coordinates, as everywhere in OpenCV): what a camera looking straight down at
    the printed sheet, one pixel per ``1 / pixels_per_metre`` metres, would measure."""
    p, e = float(pixels_per_metre), _sheet_half(layout, board)
    return np.array([[p, 0.0, e * p - 0.5], [0.0, -p, e * p - 0.5], [0.0, 0.0, 1.0]])


def _sheet_half(layout: MarkerLayout, board: Board) -> float:
    # A white quiet zone outside the markers as wide as one marker cell (at least the
    # gap): ArUco needs white around the black border to find it.
    bits = int(layout.dictionary.split("_")[1].split("X")[0])
    return layout.extent(board) + max(layout.gap, layout.marker_side / (bits + 2))


def marker_sheet(
    layout: MarkerLayout = MarkerLayout(), board: Board = Board(), pixels_per_metre: float = 2000.0
) -> np.ndarray:
    """The printable sheet, an (S, S) uint8 grey image: white, the board's square outlined
    thin grey, the four markers at true scale beyond its corners (scale
    ``pixels_per_metre``; the sheet's board-to-pixel map is :func:`sheet_homography`).

    Marker edges are rounded to whole pixels, an error of at most half a pixel; choose a
    scale at which the marker side, the gap and the board's half side are whole pixels
    (the default layout at 1000 or 2000 px/m) to make it exact."""
    if not (np.isfinite(pixels_per_metre) and 50 <= pixels_per_metre <= 20000):
        raise ValueError(f"pixels_per_metre must be in [50, 20000], got {pixels_per_metre!r}")
    p = float(pixels_per_metre)
    size = int(round(2 * _sheet_half(layout, board) * p))
    sheet = np.full((size, size), 255, np.uint8)
    H = sheet_homography(layout, board, p)

    def to_px(xy):  # board point -> continuous pixel-edge coordinates (pixel k covers [k, k+1))
        uv = np.column_stack([xy, np.ones(len(xy))]) @ H.T
        return uv[:, :2] / uv[:, 2:3] + 0.5

    # Board outline: about 1 mm wide (at least one pixel), grey so it is not mistaken for
    # a marker's black border.
    corners = np.round(to_px(CORNER_SIGNS * board.half)).astype(np.int32)
    cv2.polylines(sheet, [corners], True, 160, max(1, int(round(0.001 * p))), lineType=cv2.LINE_8)
    dictionary = layout.aruco_dictionary()
    for marker_id, pts in marker_corners(layout, board).items():
        (c0, r0), (c1, r1) = np.round(to_px(pts[[0, 2]])).astype(int)  # top-left, bottom-right edges
        side = c1 - c0
        sheet[r0 : r0 + side, c0 : c0 + side] = cv2.aruco.generateImageMarker(dictionary, marker_id, side)
    return sheet


def marker_texture_files(layout: MarkerLayout, board: Board, folder, pixels_per_cell: int = 24) -> dict[int, tuple]:
    """PNG images of the layout's markers, each with a one-cell white quiet zone, written
    once into ``folder`` (for a renderer that textures geometry from files): id ->
    (path, centre (x, y) in B, side (m) of the textured square)."""
    import os
    from pathlib import Path

    folder = Path(folder)
    bits = int(layout.dictionary.split("_")[1].split("X")[0])
    cells = bits + 2  # the marker's black border is one cell on each side
    cell = layout.marker_side / cells
    out = {}
    for marker_id, pts in marker_corners(layout, board).items():
        path = folder / f"{layout.dictionary}_{marker_id}_{pixels_per_cell}.png"
        if not path.is_file():
            image = cv2.aruco.generateImageMarker(layout.aruco_dictionary(), marker_id, cells * pixels_per_cell)
            image = cv2.copyMakeBorder(image, *(4 * [pixels_per_cell]), cv2.BORDER_CONSTANT, value=255)
            # a temporary name of this process's own: two processes may build scenes at once
            folder.mkdir(parents=True, exist_ok=True)
            tmp = folder / f".{path.stem}.{os.getpid()}.png"
            cv2.imwrite(str(tmp), image)
            os.replace(tmp, path)
        out[marker_id] = (path, pts.mean(axis=0), layout.marker_side + 2 * cell)
    return out

"""The printable marker sheet: the board area and the four markers at true scale, to print
and lay under (or cut out and glue beside) the board; and the markers as texture files
for a rendered scene."""

from __future__ import annotations

import cv2
import numpy as np

from ..pile.board import Board
from .drawing import put_text, put_text_in_box, text_scale
from .marker_layout import CORNER_SIGNS, MarkerLayout, marker_corners

INK = 40  # the words and marks: near black, so any printer prints them solid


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


# The largest sheet drawn, a side in pixels: 400 MB of grey, a 2.5 m sheet at 200 dpi.
MAX_SHEET_PX = 20_000


def marker_sheet(
    layout: MarkerLayout = MarkerLayout(), board: Board = Board(), pixels_per_metre: float = 2000.0
) -> np.ndarray:
    """The printable sheet, an (S, S) uint8 grey image: white, the board's square outlined
    thin grey with its centre marked, the four markers at true scale beyond its corners
    (scale ``pixels_per_metre``; the sheet's board-to-pixel map is
    :func:`sheet_homography`), and what a person needs to lay it down and check the print:
    the robot's edge (-y) in words and an arrow, each marker's id beside it, a 100 mm scale
    bar and the layout's sizes in words (:func:`annotate_sheet`).

    Marker edges are rounded to whole pixels, an error of at most half a pixel; choose a
    scale at which the marker side, the gap and the board's half side are whole pixels
    (the default layout at 1000 or 2000 px/m) to make it exact."""
    if not (np.isfinite(pixels_per_metre) and 50 <= pixels_per_metre <= 25000):
        raise ValueError(f"pixels_per_metre must be in [50, 25000], got {pixels_per_metre!r}")
    p = float(pixels_per_metre)
    size = int(round(2 * _sheet_half(layout, board) * p))
    scale = f"at {p * 0.0254:.0f} dpi ({p:.0f} px/m)"
    if size > MAX_SHEET_PX:
        raise ValueError(
            f"the sheet would be {size} x {size} px ({size * size / 1e9:.1f} GB) {scale}, over {MAX_SHEET_PX} px a side: "
            "print a smaller board or markers, or at a lower resolution"
        )
    bits = int(layout.dictionary.split("_")[1].split("X")[0])
    if layout.marker_side * p < 2 * (bits + 2):
        raise ValueError(
            f"a {layout.marker_side * 1000:g} mm marker is {layout.marker_side * p:.1f} px {scale}: its {bits + 2} "
            f"cells need at least {2 * (bits + 2)} px to be drawn and found; print larger markers or at a higher resolution"
        )
    sheet = np.full((size, size), 255, np.uint8)
    to_px = _board_to_pixel_edges(layout, board, p)
    # Board outline: about 1 mm wide (at least one pixel), grey so it is not mistaken for
    # a marker's black border.
    corners = np.round(to_px(CORNER_SIGNS * board.half)).astype(np.int32)
    cv2.polylines(sheet, [corners], True, 160, max(1, int(round(0.001 * p))), lineType=cv2.LINE_8)
    dictionary = layout.aruco_dictionary()
    for marker_id, pts in marker_corners(layout, board).items():
        (c0, r0), (c1, r1) = np.round(to_px(pts[[0, 2]])).astype(int)  # top-left, bottom-right edges
        side = c1 - c0
        sheet[r0 : r0 + side, c0 : c0 + side] = cv2.aruco.generateImageMarker(dictionary, marker_id, side)
    annotate_sheet(sheet, layout, board, p)
    return sheet


def _board_to_pixel_edges(layout: MarkerLayout, board: Board, pixels_per_metre: float):
    """Board point (m) -> continuous pixel-edge coordinates of the sheet (pixel k covers
    [k, k+1)), the coordinates OpenCV's drawing functions round."""
    H = sheet_homography(layout, board, pixels_per_metre)

    def to_px(xy):
        xy = np.atleast_2d(np.asarray(xy, float))
        uv = np.column_stack([xy, np.ones(len(xy))]) @ H.T
        return uv[:, :2] / uv[:, 2:3] + 0.5

    return to_px


def marker_clearance(layout: MarkerLayout) -> float:
    """How far (m) words and marks stay from a marker's black border: one and a half of
    its cells, more than the one-cell white quiet zone ArUco needs around it."""
    bits = int(layout.dictionary.split("_")[1].split("X")[0])
    return 1.5 * layout.marker_side / (bits + 2)


def annotate_sheet(sheet: np.ndarray, layout: MarkerLayout, board: Board, pixels_per_metre: float) -> None:
    """Draw on ``sheet`` (in place) what tells a person how to lay it and whether it printed
    at scale, each outside every marker's quiet zone (:func:`marker_clearance`) and sized
    in metres: an open cross at the board's centre; in the strip beyond the board's -y
    edge, "ROBOT SIDE" and an arrow towards that edge; beside each marker, towards the
    board's middle, its id; beyond the +y edge, a 100 mm scale bar with 10 mm ticks and the
    layout's sizes in words."""
    p, half = float(pixels_per_metre), board.half
    to_px = _board_to_pixel_edges(layout, board, p)
    clear = marker_clearance(layout)
    reach = _sheet_half(layout, board) - half  # the strips' depth beyond the board's edges
    inner = half + layout.gap - clear  # the strips' half-width between the markers
    line = max(1, int(round(0.0008 * p)))

    def box(x0, y0, x1, y1):  # board rectangle -> (left, top, right, bottom) pixels
        (left, top), (right, bottom) = to_px([[min(x0, x1), max(y0, y1)], [max(x0, x1), min(y0, y1)]])
        return left, top, right, bottom

    # The board's centre: an open cross, so that the point itself stays visible.
    arm, hole = min(0.02, 0.1 * half), min(0.003, 0.015 * half)
    for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        a, b = to_px([[dx * hole, dy * hole], [dx * arm, dy * arm]])
        cv2.line(sheet, tuple(np.round(a).astype(int)), tuple(np.round(b).astype(int)), INK, line, cv2.LINE_AA)

    # -y: the robot's side, in words and an arrow pointing at the edge.
    words = "ROBOT SIDE: this edge faces the robot"
    put_text_in_box(sheet, words, box(-inner, -half - 0.12 * reach, inner, -half - 0.42 * reach), INK)
    tail, head = to_px([[0.0, -half - 0.5 * reach], [0.0, -half - 0.9 * reach]])
    cv2.arrowedLine(
        sheet,
        tuple(np.round(tail).astype(int)),
        tuple(np.round(head).astype(int)),
        INK,
        max(1, int(round(0.002 * p))),
        cv2.LINE_AA,
        tipLength=0.35,
    )

    # Each marker's id, in the strip beside the board's side edge, next to the marker.
    for marker_id, pts in marker_corners(layout, board).items():
        x0, x1 = pts[:, 0].min(), pts[:, 0].max()
        edge = pts[:, 1].min() if pts[0, 1] > 0 else pts[:, 1].max()  # the marker's edge towards y = 0
        toward = -np.sign(edge)
        y0 = edge + toward * clear
        y1 = y0 + toward * 0.25 * layout.marker_side
        put_text_in_box(sheet, f"id {marker_id}", box(x0, y0, x1, y1), INK)

    # +y: the scale bar and the layout in words.
    side_mm, sheet_mm = 1000 * board.side, 1000 * sheet.shape[0] / p
    _scale_bar(sheet, to_px, -inner, inner, half + 0.3 * reach, 0.12 * reach, INK, line)
    lines = (
        f"board {side_mm:g} mm square, its centre marked +; markers {1000 * layout.marker_side:g} mm, "
        f"{1000 * layout.gap:g} mm beyond both edges at each corner",
        f"{layout.dictionary} ids {', '.join(map(str, layout.ids))}; sheet {sheet_mm:.0f} mm square, "
        f"{p:.0f} px/m ({p * 0.0254:.0f} dpi): print at 100 % / actual size",
    )
    left, top, right, bottom = box(-inner, 0.0, inner, 0.14 * reach)
    scale = min(text_scale(text, right - left, bottom - top) for text in lines)
    for k, text in enumerate(lines):
        put_text(sheet, text, to_px([[0.0, half + (0.74 - 0.16 * k) * reach]])[0], scale, INK)


def _scale_bar(sheet, to_px, x_lo, x_hi, y, tick, color, line) -> None:
    """A 100 mm bar with 10 mm ticks at height ``y`` (m) and its words, centred between
    ``x_lo`` and ``x_hi`` (m); ``tick``: the long ticks' length (m). Left out when the
    strip is too narrow."""
    words = "100 mm: check with a ruler"
    room = x_hi - x_lo
    if room < 0.15:
        return
    word_width = min(room - 0.11, 0.16)
    x0 = 0.5 * (x_lo + x_hi) - 0.5 * (0.1 + 0.01 + word_width)
    a, b = to_px([[x0, y], [x0 + 0.1, y]])
    cv2.line(sheet, tuple(np.round(a).astype(int)), tuple(np.round(b).astype(int)), color, line, cv2.LINE_8)
    for k in range(11):
        length = tick if k % 5 == 0 else 0.5 * tick
        a, b = to_px([[x0 + 0.01 * k, y], [x0 + 0.01 * k, y + length]])
        cv2.line(sheet, tuple(np.round(a).astype(int)), tuple(np.round(b).astype(int)), color, line, cv2.LINE_8)
    (left, top), (right, bottom) = to_px([[x0 + 0.11, y + tick], [x0 + 0.11 + word_width, y]])
    scale = text_scale(words, right - left, bottom - top)
    put_text(sheet, words, (left, 0.5 * (top + bottom)), scale, color, align="left")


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

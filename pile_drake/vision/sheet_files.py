"""Printable sheets as files that print at their true size (no Drake): a PNG that carries
its dpi, a PDF whose page is the sheet, and a PDF of paper-sized tiles with overlaps and
alignment marks for a sheet larger than the printer's paper.

Pillow writes both: its PDF page measures ``pixels / dpi`` inches, so a viewer printing at
"100 % / actual size" reproduces the sheet's millimetres. Images are stored as JPEG in the
PDF (Pillow's only codec for grey pages) at a quality that keeps edges within a pixel."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..util.files import atomic_path
from .drawing import put_text, text_scale

#: Paper sizes (width, height) in metres, portrait.
PAPERS = {"a4": (0.210, 0.297), "letter": (0.2159, 0.2794)}
SUFFIXES = (".png", ".pdf")
_JPEG_QUALITY = 95
# A tiled page: its margin (beyond most printers' unprintable 5 mm, with room for the
# page's words) and the band two neighbouring tiles share.
TILE_MARGIN = 0.015
TILE_OVERLAP = 0.015
_MARK_ARM, _MARK_SPACING, _MARK_CLEAR = 0.004, 0.04, 0.012  # alignment crosses (m)


def save_sheet(image: np.ndarray, path, dpi: float) -> Path:
    """Write the (H, W) uint8 ``image`` to ``path`` at ``dpi`` pixels per inch: ``.png``
    with its dpi in the file (pHYs), ``.pdf`` as one page of the sheet's true size.
    Atomic."""
    from PIL import Image

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(f"{str(path)!r} must be a .png or .pdf file")
    picture = Image.fromarray(np.ascontiguousarray(image))
    with atomic_path(path, suffix=suffix) as tmp:
        if suffix == ".png":
            picture.save(tmp, format="PNG", dpi=(dpi, dpi))
        else:
            picture.save(tmp, format="PDF", resolution=dpi, quality=_JPEG_QUALITY)
    return path


@dataclass(frozen=True, eq=False)
class Tile:
    """One page of a tiled sheet: ``page`` (uint8 image of the whole paper), its place
    ``row``, ``col`` (from the sheet's top-left, 0-based) and the sheet pixel ``origin``
    (x, y) drawn at the content area's top-left, ``margin`` pixels in from the paper's
    top-left."""

    page: np.ndarray
    row: int
    col: int
    origin: tuple[int, int]
    margin: int


def tile_sheet(image: np.ndarray, dpi: float, paper: str = "a4", title: str = "sheet") -> list[Tile]:
    """Cut ``image`` (a sheet at ``dpi``) into pages of ``paper`` (portrait or landscape,
    whichever needs fewer), row by row from the top-left. Neighbouring pages share a
    :data:`TILE_OVERLAP` band; a cross of thin grey lines marks every cut line wherever
    the sheet is white around it (never on a marker or a word), so that a page trimmed
    along its frame and laid over its neighbour completes the crosses beneath. Each page's
    margin says which page it is, where it goes and how to join it (``title`` names the
    sheet)."""
    if paper not in PAPERS:
        raise ValueError(f"paper must be one of {', '.join(PAPERS)}, got {paper!r}")
    ppm = dpi / 0.0254
    H, W = image.shape
    margin, overlap = int(round(TILE_MARGIN * ppm)), int(round(TILE_OVERLAP * ppm))
    options = []
    for pw, ph in (PAPERS[paper], PAPERS[paper][::-1]):
        page = (int(round(pw * ppm)), int(round(ph * ppm)))
        content = (page[0] - 2 * margin, page[1] - 2 * margin)
        counts = tuple(_tiles_along(n, c, overlap) for n, c in zip((W, H), content))
        options.append((counts[0] * counts[1], page, content, counts))
    _, page, content, (cols, rows) = min(options, key=lambda o: o[0])
    steps = (content[0] - overlap, content[1] - overlap)
    marked = _with_alignment_marks(
        image, [c * steps[0] for c in range(1, cols)], [r * steps[1] for r in range(1, rows)], ppm
    )
    # Pad the sheet white to a whole number of tiles.
    padded = np.full(((rows - 1) * steps[1] + content[1], (cols - 1) * steps[0] + content[0]), 255, np.uint8)
    padded[:H, :W] = marked
    tiles, line = [], max(1, int(round(0.0003 * ppm)))
    for r in range(rows):
        for c in range(cols):
            x0, y0 = c * steps[0], r * steps[1]
            sheet = np.full((page[1], page[0]), 255, np.uint8)
            sheet[margin : margin + content[1], margin : margin + content[0]] = padded[
                y0 : y0 + content[1], x0 : x0 + content[0]
            ]
            # The frame to trim along, one line outside the content.
            cv2.rectangle(sheet, (margin - line, margin - line), (margin + content[0], margin + content[1]), 150, line)
            _page_words(sheet, r, c, rows, cols, margin, title, paper)
            tiles.append(Tile(sheet, r, c, (x0, y0), margin))
    return tiles


def save_tiles(image: np.ndarray, path, dpi: float, paper: str = "a4", title: str = "sheet") -> int:
    """Write :func:`tile_sheet`'s pages to the PDF ``path`` (each page at its paper's
    true size), atomically; returns the number of pages."""
    from PIL import Image

    path = Path(path)
    if path.suffix.lower() != ".pdf":
        raise ValueError(f"{str(path)!r} must be a .pdf file: tiles are pages")
    pages = [Image.fromarray(t.page) for t in tile_sheet(image, dpi, paper, title)]
    with atomic_path(path, suffix=".pdf") as tmp:
        pages[0].save(tmp, format="PDF", resolution=dpi, quality=_JPEG_QUALITY, save_all=True, append_images=pages[1:])
    return len(pages)


def pdf_page_sizes(path) -> list[tuple[float, float]]:
    """(width, height) in metres of every page of the PDF at ``path``, from its MediaBox."""
    from PIL import PdfParser

    pdf = PdfParser.PdfParser(str(path))
    try:
        sizes = []
        for page in pdf.pages:
            x0, y0, x1, y1 = pdf.read_indirect(page)[b"MediaBox"]
            sizes.append(((x1 - x0) * 0.0254 / 72, (y1 - y0) * 0.0254 / 72))
        return sizes
    finally:
        pdf.close()


def _tiles_along(length: int, content: int, overlap: int) -> int:
    return 1 if length <= content else math.ceil((length - overlap) / (content - overlap))


def _with_alignment_marks(image: np.ndarray, xs, ys, ppm: float) -> np.ndarray:
    """A copy of ``image`` with a cross every :data:`_MARK_SPACING` along each vertical cut
    line x in ``xs`` and horizontal one y in ``ys`` (pixels), where the sheet is white for
    :data:`_MARK_CLEAR` around it."""
    out = image.copy()
    arm, spacing, clear = (int(round(v * ppm)) for v in (_MARK_ARM, _MARK_SPACING, _MARK_CLEAR))
    line = max(1, int(round(0.0003 * ppm)))
    H, W = image.shape
    reach = arm + clear
    centres = [(x, y) for x in xs for y in range(spacing // 2, H, spacing)]
    centres += [(x, y) for y in ys for x in range(spacing // 2, W, spacing)]
    for x, y in centres:
        if (
            reach <= x < W - reach
            and reach <= y < H - reach
            and image[y - reach : y + reach, x - reach : x + reach].min() == 255
        ):
            cv2.line(out, (x - arm, y), (x + arm, y), 110, line)
            cv2.line(out, (x, y - arm), (x, y + arm), 110, line)
    return out


def _page_words(page: np.ndarray, r: int, c: int, rows: int, cols: int, margin: int, title: str, paper: str) -> None:
    """What a page says in its margins: the sheet and page, where it goes, how to join it."""
    number, total = r * cols + c + 1, rows * cols
    top = (
        f"{title}: page {number} of {total}, row {r + 1} of {rows} from the top, column {c + 1} of {cols} from the left"
    )
    joins = [side for side, has in (("left", c > 0), ("top", r > 0)) if has]
    if joins:
        neighbours = " and ".join("left" if j == "left" else "upper" for j in joins)
        how = f"trim the {' and '.join(joins)} margin along the grey frame, lay it on its {neighbours} neighbour, the half crosses completing theirs"
    else:
        how = "the top-left page: lay the others on it"
    bottom = f"{how}; {paper.upper()} at 100 % / actual size"
    width, height = page.shape[1] - 2 * margin, 0.4 * margin
    scale = min(text_scale(top, width, height), text_scale(bottom, width, height))
    put_text(page, top, (page.shape[1] / 2, margin / 2), scale, 60)
    put_text(page, bottom, (page.shape[1] / 2, page.shape[0] - margin / 2), scale, 60)

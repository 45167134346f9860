"""Which board samples are carrot: colour in a perceptual space, thresholds chosen per photo,
and the carrots' top faces told from their lit sides by geometry (no Drake).

- **Colour** (CIE L*a*b*): a carrot is orange, far more chromatic than any wood (chroma
  C* = |(a*, b*)| ~ 60-80 against 15-30 for pale and dark woods alike, which the HSV
  saturation of a dark walnut, ~0.8, does not tell apart), and chroma, unlike lightness,
  keeps its order under half or one and a half times the light.
- **Thresholds** are chosen per photo (:func:`chroma_threshold`): Otsu's split of the
  board's chroma histogram, kept between the board's own level (from the empty-board photo,
  :class:`BoardBackground`, or else the photo's majority) plus a margin and a ceiling
  below any carrot's.
- **Top faces, not sides** (:func:`lit_tops`): an oblique camera sees the side of a piece
  that faces it, which read on the carrots' top plane lies just outside the piece, on the
  camera's side, and in a pile fills the gaps narrower than the parallax (a centimetre
  at 40 degrees): no geometry recovers what the sides hide. Their light does: tops face
  the room's lights, sides face sideways, so among the carrot samples the tops are the
  brighter of two lightness classes (relative to the board's own lightness nearby, so
  the light's falloff divides out). Where the classes are not distinct (a light
  straight down leaves the sides black, never carrot), every carrot sample is a top.
- **Plausibility** (:class:`SegmentationReport`): the mass seen, the threshold used, and a
  refusal when the board itself passes as carrot.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

#: hue angles (degrees in the a*b* plane) of carrot: red-orange to yellow-orange
CARROT_HUE = (20.0, 88.0)
#: the threshold is kept at least this far above the board's chroma (C* units) ...
BOARD_MARGIN = 12.0
#: ... and the spread of the board's chroma (MAD-based sigma) times this
BOARD_SIGMAS = 5.0
#: and never above this (a shaded carrot side at half light still reaches ~45)
CHROMA_CEILING = 42.0
#: a sample darker than this fraction of the board's lightness is not bare board (a
#: carrot's unlit side), though a shadow on the board (~0.5) still is
BOARD_MIN_LIGHTNESS = 0.35
#: the luminance split of the carrot samples (tops against sides) is taken only when the
#: two classes' mean log2 luminance differ by more than this (a factor 1.5): one class
#: of tops alone (a light straight down leaves the sides black) splits by less
SIDE_SPLIT_MIN_GAP = 0.6
#: ... and each class holds at least this share of them (a tail of mixed edge samples
#: is not a class of sides)
SIDE_SPLIT_MIN_SHARE = 0.12
#: a board more than this fraction carrot is the board passing as carrot
MAX_CARROT_FRACTION = 0.6


def lab(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) float32 L* (0-100), a*, b* of uint8 RGB samples."""
    return cv2.cvtColor(np.ascontiguousarray(rgb[..., :3], dtype=np.uint8), cv2.COLOR_RGB2Lab).astype(np.float32) * (
        np.array([100.0 / 255.0, 1.0, 1.0], np.float32)
    ) - np.array([0.0, 128.0, 128.0], np.float32)


def chroma_and_hue(lab_samples: np.ndarray):
    a, b = lab_samples[..., 1], lab_samples[..., 2]
    return np.hypot(a, b), np.degrees(np.arctan2(b, a))


@dataclass(frozen=True)
class BoardBackground:
    """The empty board's chroma on a coarse grid of the board's top (``grid`` x ``grid``),
    and its spread: what "not carrot" looks like at each place, texture included."""

    chroma: np.ndarray  # (g, g) mean C* per cell
    spread: float  # MAD-based sigma of C* over the board

    @classmethod
    def from_samples(cls, top_rgb: np.ndarray, grid: int = 32) -> BoardBackground:
        """The background of an empty board's (fine, fine, 3) top-plane samples."""
        c, _ = chroma_and_hue(lab(top_rgb))
        fine = c.shape[0]
        k = fine // grid
        means = c[: k * grid, : k * grid].reshape(grid, k, grid, k).mean(axis=(1, 3))
        spread = 1.4826 * float(np.median(np.abs(c - np.median(c))))
        return cls(means.astype(np.float32), spread)

    def at(self, fine: int) -> np.ndarray:
        """The background chroma at every fine sample."""
        return cv2.resize(self.chroma, (fine, fine), interpolation=cv2.INTER_LINEAR)

    def to_dict(self) -> dict:
        return {"chroma": np.round(self.chroma, 2).tolist(), "spread": float(self.spread)}

    @classmethod
    def from_dict(cls, data) -> BoardBackground:
        try:
            chroma = np.asarray(data["chroma"], dtype=np.float32)
            spread = float(data["spread"])
        except (KeyError, TypeError, ValueError):
            raise ValueError("the calibration's background is not a chroma grid and a spread") from None
        if chroma.ndim != 2 or chroma.shape[0] != chroma.shape[1] or not np.all(np.isfinite(chroma)):
            raise ValueError(f"the calibration's background chroma must be a square grid, got shape {chroma.shape}")
        return cls(chroma, spread)


def otsu_classes(values: np.ndarray, bins: int, value_range: tuple[float, float]):
    """Otsu's two classes at every split of ``values``' histogram: (edges, centres, the
    lower and upper classes' counts and means, and the between-class variance, -1 where
    a class is empty), one entry per split after each bin."""
    hist, edges = np.histogram(values, bins=bins, range=value_range)
    centres = 0.5 * (edges[1:] + edges[:-1])
    w0 = np.cumsum(hist).astype(float)
    w1 = w0[-1] - w0
    m = np.cumsum(hist * centres)
    with np.errstate(invalid="ignore", divide="ignore"):
        mu0, mu1 = m / w0, (m[-1] - m) / w1
        between = np.where((w0 > 0) & (w1 > 0), w0 * w1 * (mu0 - mu1) ** 2, -1.0)
    return edges, centres, w0, w1, mu0, mu1, between


def otsu_threshold(values: np.ndarray, lo: float, hi: float) -> float:
    """Otsu's threshold of ``values`` over [lo, hi] (the split that maximises the
    between-class variance), or ``hi`` when nothing lies above ``lo``."""
    _, centres, _, _, _, _, between = otsu_classes(values[np.isfinite(values)], 256, (0.0, 128.0))
    between[(centres < lo) | (centres > hi) | ~np.isfinite(between)] = -1.0
    return float(centres[int(np.argmax(between))]) if between.max() > 0 else hi


@dataclass(frozen=True)
class SegmentationReport:
    """What the segmentation counted: the threshold (C* above the board's level), the
    board's level, the fraction of the board seen as carrot, and whether that is
    plausible."""

    threshold: float
    board_chroma: float
    carrot_fraction: float

    @property
    def plausible(self) -> bool:
        return self.carrot_fraction <= MAX_CARROT_FRACTION

    def to_dict(self) -> dict:
        return {
            "chroma_threshold": round(self.threshold, 2),
            "board_chroma": round(self.board_chroma, 2),
            "carrot_fraction": round(self.carrot_fraction, 4),
        }


def chroma_threshold(excess: np.ndarray, spread: float) -> float:
    """The chroma excess over the board (C* units) above which a sample is carrot."""
    lo = max(BOARD_MARGIN, BOARD_SIGMAS * spread)
    return otsu_threshold(excess.ravel(), lo, max(lo, CHROMA_CEILING))


def carrot_samples(rgb_samples: np.ndarray, background: np.ndarray, threshold: float) -> np.ndarray:
    """Boolean mask of samples whose chroma exceeds ``background + threshold`` at a
    carrot's hue."""
    c, h = chroma_and_hue(lab(rgb_samples))
    return ((c - background) > threshold) & (h >= CARROT_HUE[0]) & (h <= CARROT_HUE[1])


def relative_luminance(lab_samples: np.ndarray, board: np.ndarray, window: int = 31) -> np.ndarray:
    """log2 of each sample's linear luminance over the board's own around it (the board's
    samples, ``board`` mask, averaged over a ``window``-sample box with the carrots left
    out): the light's falloff across the board divides out, and a face's shading is a
    plain factor (L* would compress it by a cube root)."""
    L = lab_samples[..., 0]
    Y = np.where(L > 8.0, ((L + 16.0) / 116.0) ** 3, L / 903.3).astype(np.float32)
    weight = cv2.boxFilter(board.astype(np.float32), -1, (window, window), normalize=True)
    total = cv2.boxFilter((Y * board).astype(np.float32), -1, (window, window), normalize=True)
    fallback = float(np.median(Y[board])) if board.any() else 0.2
    level = np.where(weight > 0.05, total / np.maximum(weight, 1e-6), fallback)
    return np.log2(np.maximum(Y, 1e-4) / np.maximum(level, 1e-4))


def lit_tops(relative: np.ndarray, carrot: np.ndarray) -> np.ndarray:
    """The carrot samples that are top faces: the brighter of the two luminance classes
    of ``carrot``'s samples (Otsu on ``relative``, log2 luminance), where the classes are
    far enough apart and both large enough to be tops and sides; all of them otherwise."""
    values = relative[carrot]
    if values.size < 50:
        return carrot
    edges, _, w0, w1, mu0, mu1, between = otsu_classes(values, 160, (-5.0, 5.0))
    k = int(np.argmax(between))
    smaller = min(w0[k], w1[k]) / max(w0[-1], 1.0)
    if between[k] <= 0 or mu1[k] - mu0[k] < SIDE_SPLIT_MIN_GAP or smaller < SIDE_SPLIT_MIN_SHARE:
        return carrot
    return carrot & (relative > edges[k + 1])


def segment(planes: dict, background: BoardBackground | None, top: float, split_sides: bool = True):
    """The carrot footprint on the fine grid, from samples of the carrots' top plane
    ``top`` (``planes``: {z: (fine, fine, 3) uint8}), and its :class:`SegmentationReport`.
    ``split_sides``: tell top faces from sides by lightness (off for flat carrots)."""
    top_lab = lab(planes[top])
    c, _ = chroma_and_hue(top_lab)
    fine = c.shape[0]
    if background is not None:
        level, spread = background.at(fine), background.spread
    else:
        # The photo's own board: the lower half of the chroma (the pile covers well
        # under half of it) gives its level and spread.
        low = c[c <= np.median(c)]
        level = float(np.median(low)) if low.size else 0.0
        spread = 1.4826 * float(np.median(np.abs(low - level))) if low.size else 0.0
    threshold = chroma_threshold(c - level, spread)
    mask = carrot_samples(planes[top], level, threshold)
    if split_sides:
        board = ((c - level) <= threshold) & ~mask
        if board.any():
            board &= top_lab[..., 0] >= BOARD_MIN_LIGHTNESS * float(np.median(top_lab[..., 0][board]))
        mask = lit_tops(relative_luminance(top_lab, board), mask)
    report = SegmentationReport(threshold, float(np.mean(level)), float(mask.mean()))
    return mask, report

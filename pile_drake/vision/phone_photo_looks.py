"""What the things in a phone photo of the board look like: albedo textures in linear
light (wood grain, the table, the printed sheet, carrot faces, skin) and the colour curve.

Every texture is a float32 array of linear reflectance, drawn from a numpy Generator so a
seed gives the same look. The table and the wood's fine grain come from real photographs
(scikit-image's bundled sample images, imported only here and only when a photo is made):
procedural grain alone looks like plastic."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

MM = 1e-3


def srgb_to_linear(srgb) -> np.ndarray:
    """Linear light in [0, 1] of sRGB values in [0, 255] (the exact sRGB curve)."""
    c = np.asarray(srgb, dtype=np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


@functools.lru_cache(maxsize=1)
def _encode_table() -> np.ndarray:
    x = np.linspace(0.0, 1.0, 65536)
    s = np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)
    return np.round(255.0 * s).astype(np.uint8)


def linear_to_srgb8(linear: np.ndarray) -> np.ndarray:
    """uint8 sRGB of linear light (clipped to [0, 1]), by a 16-bit table: exact to the
    8-bit step and ~10x faster than the power law on a 12-megapixel photo."""
    q = np.clip(np.asarray(linear, np.float32) * 65535.0 + 0.5, 0.0, 65535.0).astype(np.uint16)
    return _encode_table()[q]


def smooth_noise(rng: np.random.Generator, shape, rows_px: float, cols_px: float) -> np.ndarray:
    """(h, w) float32 noise, spread ~0.7, whose features are ``rows_px`` x ``cols_px``
    pixels: white noise on a coarse grid, upsampled (cheap at any correlation length)."""
    h, w = shape
    small = rng.standard_normal((int(h / max(rows_px, 1.0)) + 3, int(w / max(cols_px, 1.0)) + 3), dtype=np.float32)
    return cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC if min(rows_px, cols_px) > 1.5 else cv2.INTER_LINEAR)


@functools.lru_cache(maxsize=4)
def _sample_photo(name: str) -> np.ndarray:
    import skimage.data  # only the generator needs scikit-image (the `test` extra)

    return np.ascontiguousarray(getattr(skimage.data, name)(), dtype=np.float32) / 255.0


def photo_detail(name: str, shape, tile_px: tuple[float, float]) -> np.ndarray:
    """The fine detail (high-pass, unit spread) of a real photo tiled, mirrored, over
    ``shape``; one tile is ``tile_px`` (rows, cols) pixels, so a stretched tile gives
    streaks along the stretch."""
    g = _sample_photo(name)
    g = (g - cv2.GaussianBlur(g, (0, 0), 6.0)).astype(np.float32)
    g /= float(g.std())
    th, tw = max(int(tile_px[0]), 2), max(int(tile_px[1]), 2)
    tile = cv2.resize(g, (tw, th), interpolation=cv2.INTER_AREA if th * tw < g.size else cv2.INTER_CUBIC)
    return np.pad(tile, ((0, max(shape[0] - th, 0)), (0, max(shape[1] - tw, 0))), mode="symmetric")[
        : shape[0], : shape[1]
    ]


# ----------------------------------------------------------------------------- wood
@dataclass(frozen=True)
class WoodColours:
    """sRGB of early wood (the light part of a growth ring), late wood (the dark line),
    pores and sapwood; how much the glued strips' tones differ; how sharp the rings'
    late wood is (a ring's darkness rises as its phase to ``ring_power``) and how dark
    (``ring_depth`` of the way to ``late``)."""

    early: tuple
    late: tuple
    pore: tuple
    sapwood: tuple
    tone_spread: float
    sapwood_chance: float
    pore_chance: float
    ring_power: float
    ring_depth: float


WOOD = {
    # maple or beech: light beige, HSV saturation ~0.25-0.35
    "pale": WoodColours((234, 210, 172), (200, 164, 120), (186, 150, 108), (240, 220, 186), 0.07, 0.0, 0.004, 4.0, 0.7),
    # walnut: dark brown, the late wood and pores reaching saturation ~0.8 at low value
    "dark": WoodColours((110, 68, 38), (56, 26, 8), (40, 19, 6), (150, 108, 72), 0.12, 0.12, 0.03, 2.0, 1.0),
}


@dataclass(frozen=True)
class WoodStrips:
    """An edge-grain board's glued strips, each 3 to 6 cm wide along y: ``edges`` (x, m,
    from -half to +half), and per strip its ``tone`` (a factor), growth-ring ``spacing``
    (m) and ``phase`` (0..1), the grain's ``slope`` (dx/dy) and whether it is ``sapwood``."""

    edges: np.ndarray
    tone: np.ndarray
    spacing: np.ndarray
    phase: np.ndarray
    slope: np.ndarray
    sapwood: np.ndarray

    @staticmethod
    def random(wood: str, half: float, rng: np.random.Generator) -> WoodStrips:
        colours = WOOD[wood]
        edges = [-half]
        while edges[-1] < half:
            edges.append(edges[-1] + rng.uniform(0.03, 0.06))
        edges[-1] = half
        n = len(edges) - 1
        return WoodStrips(
            np.asarray(edges),
            rng.normal(1.0, colours.tone_spread, n).clip(0.7, 1.3),
            rng.uniform(1.2, 5.0, n) * MM,
            rng.uniform(0.0, 1.0, n),
            rng.normal(0.0, 0.01, n),
            rng.random(n) < colours.sapwood_chance,
        )

    def of(self, x: np.ndarray) -> np.ndarray:
        """The strip index at each x (m)."""
        return np.clip(np.searchsorted(self.edges, x) - 1, 0, len(self.edges) - 2)


def wood_top(
    wood: str, strips: WoodStrips, half: float, density: float, rng: np.random.Generator
) -> tuple[np.ndarray, float]:
    """(albedo, density): the (n, n, 3) linear albedo of a board top, the square of half
    side ``half`` (m) around B's origin, row 0 at +y, ``density`` pixels per metre
    (returned as used, n / (2 half)). Edge grain along y: glued ``strips``, growth rings
    as parallel lines that wander, fibres, pores, knife marks; a real photo's detail,
    stretched along the grain, breaks the procedural regularity."""
    colours = WOOD[wood]
    n = max(int(np.ceil(2 * half * density)), 8)
    D = n / (2 * half)
    x = -half + (np.arange(n) + 0.5) / D
    y = (half - (np.arange(n) + 0.5) / D).astype(np.float32)
    strip = strips.of(x)
    # per column: ring phase at y = 0, its change with y (the grain's slant), rings per metre
    per_m = (1.0 / strips.spacing[strip]).astype(np.float32)
    at_0 = ((x - strips.edges[strip]) * per_m + strips.phase[strip]).astype(np.float32)
    slant = (strips.slope[strip] * per_m).astype(np.float32)
    wander = (1.0 * MM) * smooth_noise(rng, (n, n), 0.08 * D, 0.01 * D)
    late = (at_0 + y[:, None] * slant + wander * per_m) % 1.0
    late **= colours.ring_power  # early wood darkens slowly into the late wood, then the next ring starts
    early_rgb = srgb_to_linear(colours.early).astype(np.float32)
    late_rgb = srgb_to_linear(colours.late).astype(np.float32)
    albedo = early_rgb + (late_rgb - early_rgb) * (colours.ring_depth * late)[..., None]
    sap = strips.sapwood[strip]
    if np.any(sap):  # walnut's pale sapwood, fading into the heartwood across its strip
        across = (x - strips.edges[strip]) / (strips.edges[strip + 1] - strips.edges[strip])
        fade = np.where(sap, np.clip(1.5 - 2.0 * across, 0.0, 1.0), 0.0).astype(np.float32)[None, :, None]
        sap_rgb = srgb_to_linear(colours.sapwood).astype(np.float32)
        albedo += (sap_rgb + (albedo - early_rgb) * 0.6 - albedo) * fade
    grain = 1.0 + 0.05 * smooth_noise(rng, (n, n), 0.02 * D, 1.0)  # fibres: long along y, one pixel across
    grain += 0.07 * photo_detail("grass", (n, n), (0.5 * D, 0.08 * D))
    grain += 0.04 * smooth_noise(rng, (n, n), 0.15 * D, 0.15 * D)  # oil and wear, board-wide
    glue = np.min(np.abs(x[:, None] - strips.edges[None, :]), axis=1) < 0.3 * MM
    grain *= (strips.tone[strip] * np.where(glue, 0.85, 1.0)).astype(np.float32)
    grain *= 1.0 + 0.12 * _knife_marks(rng, n, D)  # cut fibres catch the light
    albedo *= grain[..., None]
    pores = cv2.resize(
        (rng.random((max(n // max(int(0.004 * D), 1), 2), n)) < colours.pore_chance).astype(np.float32),
        (n, n),
        interpolation=cv2.INTER_LINEAR,
    )
    pore_rgb = srgb_to_linear(colours.pore).astype(np.float32)
    albedo += (pore_rgb - albedo) * (0.7 * pores)[..., None]
    return np.clip(albedo, 0.0, 1.0, out=albedo), D


def _knife_marks(rng: np.random.Generator, n: int, D: float) -> np.ndarray:
    marks = np.zeros((n, n), np.uint8)
    for _ in range(rng.integers(20, 50)):
        c = rng.uniform(0, n, 2)
        a = rng.uniform(0, np.pi)
        r = 0.5 * rng.uniform(0.01, 0.06) * D
        d = r * np.array([np.cos(a), np.sin(a)])
        p0, p1 = np.round((c - d) * 16).astype(int), np.round((c + d) * 16).astype(int)
        cv2.line(marks, tuple(map(int, p0)), tuple(map(int, p1)), int(rng.integers(60, 200)), 1, cv2.LINE_AA, 4)
    return marks.astype(np.float32) / 255.0


def wood_end_grain(
    wood: str, strips: WoodStrips, x: np.ndarray, depth: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Linear albedo (h, w, 3) of a board's side where the strips end: x (w,) along the
    side and depth (h,) below the top (m); each strip's rings as arcs round its tree's
    heart, in its tone, darker than the top (end grain drinks light)."""
    colours = WOOD[wood]
    strip = strips.of(x)
    phase = strips.phase[strip]
    centre_x = 0.5 * (strips.edges[strip] + strips.edges[strip + 1]) + (phase - 0.5) * 0.05
    r = np.hypot(x - centre_x, depth[:, None] + 0.02 + 0.05 * phase)
    late = ((r / strips.spacing[strip] + phase) % 1.0) ** 3
    early_rgb = srgb_to_linear(colours.early).astype(np.float32)
    late_rgb = srgb_to_linear(colours.late).astype(np.float32)
    albedo = early_rgb + (late_rgb - early_rgb) * (0.8 * late)[..., None].astype(np.float32)
    tone = strips.tone[strip] * 0.7
    speckle = 1.0 + 0.08 * rng.standard_normal(albedo.shape[:2]).astype(np.float32)
    return np.clip(albedo * (tone * speckle)[..., None], 0.0, 1.0).astype(np.float32)


# ----------------------------------------------------------------------------- table
#: name -> (metres one texture tile spans, sRGB of its dark and light tones)
TABLE_LOOKS = {
    "granite": (0.22, (58, 55, 54), (190, 186, 180)),  # gravel at a stone's size: a speckled worktop
    "terrazzo": (0.25, (112, 108, 102), (206, 202, 194)),  # fine chips on the moon's mottled grey
}


@functools.lru_cache(maxsize=2)
def table_texture(name: str) -> tuple[np.ndarray, float]:
    """(albedo (512, 512, 3) linear float32, metres per tile) of the table around the
    board: a real photo's greys mapped between two tones (a granite worktop, a terrazzo
    one); the renderer tiles it mirrored."""
    metres, dark, light = TABLE_LOOKS[name]
    g = _sample_photo("gravel")
    if name == "terrazzo":
        chips = cv2.resize(g, (256, 256), interpolation=cv2.INTER_AREA)
        chips = np.block([[chips, chips[:, ::-1]], [chips[::-1], chips[::-1, ::-1]]])  # seamless when mirrored
        mottle = cv2.GaussianBlur(_sample_photo("moon"), (0, 0), 40.0)
        g = 0.35 * (chips - chips.mean()) / chips.std() + 0.1 * (mottle - mottle.mean()) / mottle.std()
    g = (g - g.min()) / max(float(np.ptp(g)), 1e-6)
    lo, hi = srgb_to_linear(dark).astype(np.float32), srgb_to_linear(light).astype(np.float32)
    return (lo + (hi - lo) * (g**1.6)[..., None]).astype(np.float32), metres


# ----------------------------------------------------------------------------- paper
PAPER_TINT = np.array([1.0, 0.985, 0.955], np.float32)  # office paper under its brighteners
PAPER_ALBEDO, INK_ALBEDO = 0.82, 0.035


def paper_albedo(sheet: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Linear albedo (float32, grey) of the printed ``sheet`` (uint8 grey): matte black ink
    on white paper a little uneven where the sheet is not flat."""
    ink = srgb_to_linear(np.arange(256)).astype(np.float32)[sheet]
    a = INK_ALBEDO + (PAPER_ALBEDO - INK_ALBEDO) * ink
    n = sheet.shape[0]
    a *= 1.0 + 0.04 * smooth_noise(rng, sheet.shape, n / 4, n / 4)
    return a


# ----------------------------------------------------------------------------- carrots
CARROT_SRGB = (235, 115, 30)
CORE_SRGB = (246, 168, 72)  # the xylem core of a carrot's cross-section: paler, yellower


@dataclass(frozen=True)
class CarrotLook:
    """One piece's look: ``base`` linear RGB; its top's cut shows the pale core ``core``
    (``"ring"``: a cross-section, the core a disc around ``core_at``; ``"band"``: a cut
    along the root, the core a band through ``core_at`` along ``core_dir``; ``"none"``)
    of radius ``core_radius`` (m). ``tilt``: the unit normal of its top, which is never
    quite level (so only some tops catch the light's reflection)."""

    base: np.ndarray
    core: str
    core_at: np.ndarray
    core_dir: np.ndarray
    core_radius: float
    tilt: np.ndarray


def carrot_looks(polygons: list[np.ndarray], rng: np.random.Generator) -> list[CarrotLook]:
    """A look for each piece: colour varied per piece, the core on some top faces."""
    base = srgb_to_linear(CARROT_SRGB)
    out = []
    for poly in polygons:
        colour = base * rng.normal(1.0, 0.07) * np.array([1.0, rng.normal(1.0, 0.08), rng.normal(1.0, 0.25)])
        kind = rng.choice(["ring", "band", "none"], p=[0.4, 0.3, 0.3])
        a = rng.uniform(0, 2 * np.pi)
        out.append(
            CarrotLook(
                colour.clip(0, 1).astype(np.float32),
                str(kind),
                poly.mean(axis=0) + rng.uniform(-8, 8, 2) * MM,
                np.array([np.cos(a), np.sin(a)]),
                rng.uniform(4, 7) * MM,
                _unit(np.array([*rng.normal(0.0, 0.06, 2), 1.0])),
            )
        )
    return out


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def carrot_top_albedo(look: CarrotLook, xy: np.ndarray, rng: np.random.Generator, density: float) -> np.ndarray:
    """Linear albedo (h, w, 3) of a piece's top at board points ``xy`` (h, w, 2): orange,
    mottled, with its pale core and the lighter ring (cambium) around it."""
    rel = xy - look.core_at
    if look.core == "ring":
        d = np.hypot(rel[..., 0], rel[..., 1])
    elif look.core == "band":
        d = np.abs(rel[..., 0] * look.core_dir[1] - rel[..., 1] * look.core_dir[0])
    else:
        d = np.full(xy.shape[:2], 1.0)
    rc = look.core_radius
    core = 1.0 - np.clip((d - rc + 0.6 * MM) / (1.2 * MM), 0.0, 1.0)
    ring = np.exp(-(((d - rc) / (0.35 * MM)) ** 2))
    pale = srgb_to_linear(CORE_SRGB).astype(np.float32)
    albedo = look.base + (pale - look.base) * (0.45 * core + 0.25 * ring)[..., None].astype(np.float32)
    mottle = 1.0 + 0.05 * smooth_noise(rng, xy.shape[:2], 0.5 * MM * density, 0.5 * MM * density)
    return (albedo * mottle[..., None]).astype(np.float32)


def carrot_side_albedo(look: CarrotLook, shape, rng: np.random.Generator, density: float) -> np.ndarray:
    """Linear albedo (h, w, 3) of a piece's cut side: orange with fibres along the root."""
    fibres = 1.0 + 0.05 * smooth_noise(rng, shape, 3.0 * MM * density, 0.3 * MM * density)
    return (look.base * 0.95 * fibres[..., None]).astype(np.float32)


def wet_glints(
    normal: np.ndarray, u: np.ndarray, v: np.ndarray, half_vector: np.ndarray, shape, rng, density: float
) -> np.ndarray | float:
    """(h, w) specular reflectance of a wet cut face (unit ``normal``, in-plane axes ``u``,
    ``v``) for the light-view ``half_vector``: the light's reflection, broken up by bumps
    ~1.5 mm across (a knife's cut is never flat); 0.0 where the face is too far from the
    mirror direction for any bump to reflect the light."""
    if float(np.dot(normal, half_vector)) < np.cos(np.radians(15.0)):
        return 0.0
    bumps = smooth_noise(rng, shape, 1.5 * MM * density, 1.5 * MM * density)
    gy, gx = np.gradient(bumps)
    slope = 0.03 / max(float(np.hypot(gx, gy).std()), 1e-6)
    n = normal + slope * (gx[..., None] * u + gy[..., None] * v)
    c = np.clip((n @ half_vector) / np.linalg.norm(n, axis=-1), 0.0, 1.0).astype(np.float32)
    return 0.35 * c**300 + 0.01 * float(np.dot(normal, half_vector)) ** 10


# ----------------------------------------------------------------------------- hand
SKIN_SRGB, SLEEVE_SRGB = (222, 170, 138), (118, 120, 126)

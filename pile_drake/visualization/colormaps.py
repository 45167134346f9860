"""The colour maps of every picture of a pile image, in Meshcat and in the PNG figures
alike, so one image looks the same wherever it is shown (matplotlib's maps, no Drake).

- pile images (coverage 0 to 1): ``Oranges``, white empty, dark orange full;
- differences of images: ``RdBu_r``, red where there is more carrot than expected;
- distance maps ``D``: ``viridis``, from 0 in the target;
- kernels of the switched-linear model: ``magma``.
"""

from __future__ import annotations

import numpy as np

IMAGE = "Oranges"
DIFFERENCE = "RdBu_r"
DISTANCE = "viridis"
KERNEL = "magma"


def colorize(values, cmap: str, vmin: float, vmax: float) -> np.ndarray:
    """(..., 3) float RGB in [0, 1] of ``values`` through matplotlib's ``cmap``, the
    range ``[vmin, vmax]`` mapped onto the whole map (values outside it clipped), as
    ``imshow(values, cmap=cmap, vmin=vmin, vmax=vmax)`` draws them."""
    import matplotlib

    t = np.clip((np.asarray(values, dtype=float) - vmin) / max(vmax - vmin, 1e-12), 0.0, 1.0)
    return matplotlib.colormaps[cmap](t)[..., :3]


def image_colors(values) -> np.ndarray:
    """A pile image (coverage fractions), 0 white to 1 dark orange."""
    return colorize(values, IMAGE, 0.0, 1.0)


def difference_colors(values, scale: float = 1.0) -> np.ndarray:
    """A difference of images, blue (-scale) through white to red (+scale)."""
    return colorize(values, DIFFERENCE, -scale, scale)


def distance_colors(values) -> np.ndarray:
    """A distance map, from 0 (in the target) to its largest value."""
    v = np.asarray(values, dtype=float)
    return colorize(v, DISTANCE, 0.0, max(float(v.max()), 1e-9))

"""The image Lyapunov function V(I) = sum(D * I) / sum(I) and its ground-truth twins.

``V`` is the carrot-mass-weighted mean distance (m) of the image to the target set; it is
0 exactly when every carrot pixel lies in the target. An image with no carrot mass has no
defined mean: ``V`` is ``inf`` for it (documented and tested), so a model that predicts
carrots vanishing can never look like it reached the target.

``V_true`` and ``coverage`` use the carrots themselves: the mean p-norm distance of the
piece centroids to the target, and the fraction of centroids inside it.
"""

from __future__ import annotations

import numpy as np

from ..pile.board import check_image, check_resolution
from .targets import TargetSet, _check_norm

EMPTY_MASS = 1e-6  # total pixel mass below which an image counts as having no carrots


class LyapunovFunction:
    """``V`` for one target set, resolution and distance norm."""

    def __init__(self, target: TargetSet, resolution: int = 32, p=2):
        self.target = target
        self.resolution = check_resolution(resolution)
        self.p = _check_norm(p)
        self.D = target.distance_map(self.resolution, self.p)
        self.d = self.D.ravel()

    def value(self, image) -> float:
        """V of one (N, N) image; ``inf`` if it holds no carrot mass."""
        img = check_image(image, self.resolution)
        mass = float(img.sum())
        if mass < EMPTY_MASS:
            return float("inf")
        return float(np.dot(self.d, img.ravel()) / mass)

    def values(self, images) -> np.ndarray:
        """V of a batch (B, N, N) of images, ``inf`` where an image is empty."""
        imgs = np.asarray(images, dtype=float)
        if imgs.ndim != 3 or imgs.shape[1:] != (self.resolution, self.resolution):
            raise ValueError(f"images must have shape (B, {self.resolution}, {self.resolution}), got {imgs.shape}")
        flat = imgs.reshape(len(imgs), -1)
        return ratio_values(flat @ self.d, flat.sum(axis=1))

    def true_value(self, carrot_poses) -> float:
        """``V_true``: mean distance (m) of the piece centroids to the target."""
        xy = np.asarray(carrot_poses, dtype=float).reshape(-1, 3)[:, :2]
        return float(np.mean(self.target.distance_at(xy, self.p)))

    def coverage(self, carrot_poses) -> float:
        """Fraction of pieces whose centroid lies inside the target."""
        xy = np.asarray(carrot_poses, dtype=float).reshape(-1, 3)[:, :2]
        return float(np.mean(self.target.contains(xy)))

    def metrics(self, image, carrot_poses) -> dict:
        """``{V, V_true, coverage}`` of one state, as reported per push."""
        return {
            "V": self.value(image),
            "V_true": self.true_value(carrot_poses),
            "coverage": self.coverage(carrot_poses),
        }


def ratio_values(weighted: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """``weighted / mass`` with ``inf`` where the mass is empty and never below 0: the one
    place the rules of ``V`` live, shared by direct and compiled scoring. ``V`` is a mean
    distance, so a predicted image whose pixels dip below zero (a linear model's can, by a
    few 1e-6) must not score below a pile that is entirely in the target."""
    weighted = np.asarray(weighted, dtype=float)
    mass = np.asarray(mass, dtype=float)
    out = np.full(weighted.shape, np.inf)
    ok = mass >= EMPTY_MASS
    out[ok] = np.maximum(weighted[ok] / mass[ok], 0.0)
    return out

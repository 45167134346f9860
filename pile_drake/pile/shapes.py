"""The carrot pieces' convex polygons, drawn at random from the pile's parameters."""

from dataclasses import dataclass, field

import numpy as np

from .params import PileParams


@dataclass(frozen=True)
class CarrotShapes:
    """Polygon vertices (m) of every piece in its body frame, centroid at the origin."""

    vertices: tuple[np.ndarray, ...]
    areas: np.ndarray = field(repr=False)

    @staticmethod
    def random(params: PileParams, rng: np.random.Generator) -> "CarrotShapes":
        """Each piece is the convex hull of ``hull_points`` random points on a circle of
        radius ``carrot_radius`` (the paper samples "along a fixed-size circle"). Slivers
        whose area is under a third of the disc are redrawn, since real dice are chunky."""
        verts, areas = [], []
        r = params.carrot_radius
        for _ in range(params.count):
            while True:
                angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, params.hull_points))
                pts = r * np.stack([np.cos(angles), np.sin(angles)], axis=1)
                area = polygon_area(pts)
                if area >= np.pi * r * r / 3.0:
                    break
            verts.append(pts - polygon_centroid(pts))
            areas.append(area)
        return CarrotShapes(tuple(verts), np.asarray(areas))

    def __len__(self) -> int:
        return len(self.vertices)

    def world_polygons(self, poses: np.ndarray) -> list[np.ndarray]:
        """Vertices of every piece in B, for poses (n, 3) of x, y, theta."""
        out = []
        for v, (x, y, th) in zip(self.vertices, np.asarray(poses)):
            c, s = np.cos(th), np.sin(th)
            out.append(v @ np.array([[c, s], [-s, c]]) + (x, y))
        return out


def polygon_area(pts: np.ndarray) -> float:
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def polygon_centroid(pts: np.ndarray) -> np.ndarray:
    x, y = pts[:, 0], pts[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    a = 0.5 * cross.sum()
    cx = ((x + np.roll(x, -1)) * cross).sum() / (6 * a)
    cy = ((y + np.roll(y, -1)) * cross).sum() / (6 * a)
    return np.array([cx, cy])

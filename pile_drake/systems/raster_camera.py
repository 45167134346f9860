"""PileRasterCamera: carrot poses in, the N x N coverage image out."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from ..vision.raster import PileRasterizer


class PileRasterCamera(LeafSystem):
    """Input ``carrot_poses`` (3n). Output ``image``: an (N, N) float32 array, the
    fraction of each pixel covered by carrots (area-exact,
    :func:`~pile_drake.vision.raster.rasterize_polygons`). Any N >= 4.

    .. pydrake_system::

        name: PileRasterCamera
        input_ports:
        - carrot_poses
        output_ports:
        - image
    """

    def __init__(self, shapes, board, resolution: int = 32, supersample: int = 16):
        LeafSystem.__init__(self)
        self.rasterizer = PileRasterizer(shapes, board, resolution, supersample)
        self.resolution = self.rasterizer.resolution
        self._poses_port = self.DeclareVectorInputPort("carrot_poses", 3 * len(shapes))
        n = self.resolution
        self.DeclareAbstractOutputPort(
            "image", lambda: AbstractValue.Make(np.zeros((n, n), np.float32)), self._calc_image
        )

    def _calc_image(self, context, output):
        output.set_value(self.rasterizer.render(self._poses_port.Eval(context)))

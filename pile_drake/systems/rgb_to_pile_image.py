"""RgbToPileImage: a colour camera image in, the N x N pile image out."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import CameraInfo, ImageRgba8U

from ..pile.board import Board
from ..vision.photo import CarrotColor, PileImageFromRgb


class RgbToPileImage(LeafSystem):
    """Input ``color_image`` (``ImageRgba8U``, e.g. an ``RgbdSensor``'s). Output ``image``:
    the (N, N) float32 fraction of each board pixel seen as carrot
    (:class:`~pile_drake.vision.photo.PileImageFromRgb`: colour threshold, then the
    board-plane homography from ``camera_info`` and the camera pose ``X_WC``; the optical
    frame C has x right, y down, z forward, as Drake's cameras do).

    A camera that does not see the whole board is refused at construction.
    :meth:`from_calibration` builds one from a measured
    :class:`~pile_drake.vision.calibration.BoardCalibration` instead of a known camera pose.

    .. pydrake_system::

        name: RgbToPileImage
        input_ports:
        - color_image
        output_ports:
        - image
    """

    def __init__(
        self,
        camera_info: CameraInfo,
        X_WC: RigidTransform,
        X_WB: RigidTransform,
        board: Board = Board(),
        resolution: int = 32,
        plane_height: float = 0.015,
        color: CarrotColor = CarrotColor(),
        converter=None,
    ):
        LeafSystem.__init__(self)
        if converter is None:
            X_CB = (X_WC.inverse() @ X_WB).GetAsMatrix4()
            converter = PileImageFromRgb(
                camera_info.intrinsic_matrix(), X_CB, board, resolution, plane_height, color=color
            )
        self.converter = converter
        self.width, self.height = camera_info.width(), camera_info.height()
        if not self.converter.sees_whole_board(self.width, self.height):
            raise ValueError(
                f"the camera does not see the whole board: its corners project to pixels "
                f"{np.round(self.converter.board_corners_px, 1).tolist()} of a {self.width} x {self.height} image"
            )
        self.resolution = self.converter.resolution
        self._color_port = self.DeclareAbstractInputPort(
            "color_image", AbstractValue.Make(ImageRgba8U(self.width, self.height))
        )
        n = self.resolution
        self.DeclareAbstractOutputPort(
            "image", lambda: AbstractValue.Make(np.zeros((n, n), np.float32)), self._calc_image
        )

    @classmethod
    def from_calibration(cls, calibration, resolution: int = 32) -> RgbToPileImage:
        """The conversion of a camera calibrated from its own image (ArUco markers,
        :func:`~pile_drake.vision.calibration.calibrate`): its homography, colour range and
        image size; photos of another size are refused."""
        from ..vision.pile_perception import pile_image_converter

        width, height = calibration.image_size
        return cls(
            CameraInfo(width, height, 1.0),
            RigidTransform(),
            RigidTransform(),
            converter=pile_image_converter(calibration, resolution),
        )

    def _calc_image(self, context, output):
        image = self._color_port.Eval(context)
        if (image.width(), image.height()) != (self.width, self.height):
            raise ValueError(
                f"color_image is {image.width()} x {image.height()}, expected {self.width} x {self.height}"
            )
        output.set_value(self.converter(image.data))

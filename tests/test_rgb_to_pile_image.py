"""RgbToPileImage on a VTK-rendered scene: the same pile image as the raster camera,
straight down and oblique."""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.sensors import CameraInfo, ImageRgba8U

from pile_drake.arm.config import RenderedCameraSpec, oblique_camera
from pile_drake.diagrams import build_closed_loop
from pile_drake.scenario import ClosedLoopScenario, RenderedCamera
from pile_drake.systems.rgb_to_pile_image import RgbToPileImage


@pytest.mark.parametrize(
    "spec",
    [RenderedCameraSpec(), oblique_camera(), RenderedCameraSpec(eye=[-0.4, -0.6, 0.7], fov_y=0.8)],
    ids=["straight-down", "oblique-right", "oblique-front-left"],
)
def test_rendered_image_matches_the_raster_image(spec):
    sc = ClosedLoopScenario(model="identity", camera=RenderedCamera.of(spec))
    loop = build_closed_loop(sc)
    sim = Simulator(loop.diagram)
    sim.Initialize()
    ctx = sim.get_context()
    image = loop.diagram.GetOutputPort("image").Eval(ctx)
    raster = loop.diagram.GetOutputPort("raster_image").Eval(ctx)
    assert image.shape == raster.shape == (32, 32)
    assert np.abs(image - raster).mean() < 0.05
    assert abs(image.sum() - raster.sum()) < 0.15 * raster.sum()
    # the controller reads the rendered image
    color = loop.diagram.GetOutputPort("color_image").Eval(ctx)
    assert (color.width(), color.height()) == (spec.width, spec.height)


def test_camera_that_misses_the_board_is_refused():
    info = CameraInfo(64, 64, 0.3)
    X_WC = RigidTransform([0.0, 0.0, 0.3])  # looking up, away from the board
    with pytest.raises(ValueError, match="does not see the whole board"):
        RgbToPileImage(info, X_WC, RigidTransform())


def test_wrong_image_size_is_a_clear_error():
    from pydrake.math import RollPitchYaw

    info = CameraInfo(64, 64, 1.2)
    X_WC = RigidTransform(RollPitchYaw(np.pi, 0, 0), [0.0, 0.0, 0.5])
    system = RgbToPileImage(info, X_WC, RigidTransform(), resolution=8)
    ctx = system.CreateDefaultContext()
    system.GetInputPort("color_image").FixValue(ctx, ImageRgba8U(32, 32))
    with pytest.raises(ValueError, match="32 x 32, expected 64 x 64"):
        system.GetOutputPort("image").Eval(ctx)

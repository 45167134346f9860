import numpy as np
import pytest

from pile_drake.systems import PileRasterCamera
from pile_drake.vision.raster import PileRasterizer


@pytest.mark.parametrize("n", [20, 32])
def test_camera_renders_the_input_poses(small_pile, n):
    physics, state = small_pile
    camera = PileRasterCamera(physics.shapes, physics.params.board, n)
    ctx = camera.CreateDefaultContext()
    poses = physics.carrot_poses(state)
    camera.GetInputPort("carrot_poses").FixValue(ctx, poses.ravel())
    image = camera.GetOutputPort("image").Eval(ctx)
    assert image.shape == (n, n) and image.dtype == np.float32
    assert np.array_equal(image, PileRasterizer(physics.shapes, physics.params.board, n).render(poses))
    # moving every piece off to the left empties the right half
    shifted = poses.copy()
    shifted[:, 0] = -0.2
    camera.GetInputPort("carrot_poses").FixValue(ctx, shifted.ravel())
    assert camera.GetOutputPort("image").Eval(ctx)[:, n // 2 :].sum() == 0

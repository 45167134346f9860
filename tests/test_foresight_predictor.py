import numpy as np

from pile_drake.foresight import IdentityModel
from pile_drake.systems import ForesightPredictor


def test_predictor_wraps_the_model():
    model = IdentityModel(8)
    system = ForesightPredictor(model)
    ctx = system.CreateDefaultContext()
    image = np.random.default_rng(0).uniform(0, 1, (8, 8)).astype(np.float32)
    system.GetInputPort("image").FixValue(ctx, image)
    system.GetInputPort("action").FixValue(ctx, [0.0, 0.0, 0.0, 0.1])
    out = system.GetOutputPort("predicted_image").Eval(ctx)
    assert out.shape == (8, 8) and np.array_equal(out, image)

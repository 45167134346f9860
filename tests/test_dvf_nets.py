import pytest
import torch

from pile_drake.foresight.dvf_nets import DVFNet, parameter_count


def test_parameter_counts_are_close_to_the_paper():
    original = DVFNet(32, action_dim=5)
    affine = DVFNet(32, action_dim=0)
    assert abs(parameter_count(original) - 2_382_721) / 2_382_721 < 0.01
    assert abs(parameter_count(affine) - 2_317_185) / 2_317_185 < 0.05


def test_shapes_skips_and_action_dependence():
    torch.manual_seed(0)
    net = DVFNet(16, action_dim=5, widths=(4, 8, 8, 8), hidden=16)
    images = torch.rand(3, 16, 16)
    a = torch.rand(3, 5)
    out = net(images, a)
    assert out.shape == (3, 16, 16) and torch.all(out >= 0)
    # one encoding, many actions: skips broadcast over the batch of actions
    z, skips = net.encode(images[:1])
    many = net.decode(z.expand(4, -1, -1, -1), skips, torch.rand(4, 5), images[:1])
    assert many.shape == (4, 16, 16)
    # an untrained network is the identity map (its output layer starts at zero) ...
    assert torch.allclose(out, images)
    # ... and once that layer has weights, the action changes the prediction
    torch.nn.init.normal_(net.out.weight)
    assert not torch.allclose(net(images, a), net(images, a + 1.0))
    with pytest.raises(ValueError, match="divisible by 8"):
        DVFNet(20)

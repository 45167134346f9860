import numpy as np
import pytest

from pile_drake.foresight.dvf import DVFOriginalModel, encode_actions, load_dvf_net, save_dvf
from pile_drake.foresight.dvf_nets import DVFNet
from pile_drake.pile.board import Board
from pile_drake.task.lyapunov import LyapunovFunction
from pile_drake.task.targets import make_target

ARCH = {"widths": (4, 8, 8, 8), "hidden": 16}


def data(n=40, res=16, seed=0):
    rng = np.random.default_rng(seed)
    x = (rng.uniform(size=(n, res, res)) > 0.7).astype(np.float32)
    y = np.roll(x, 1, axis=2)  # "push" everything one pixel right
    acts = np.column_stack([rng.uniform(-0.2, 0.2, (n, 2)), rng.uniform(0, 6, n), rng.uniform(0.04, 0.2, n)])
    return x, y, encode_actions(acts, Board(), 0.2), acts


def test_save_load_and_batched_scores(tmp_path):
    x, y, u, acts = data()
    net = DVFNet(16, 5, **ARCH)
    path = save_dvf(net, tmp_path / "dvf", {"trained_on": "test"})
    loaded, meta = load_dvf_net(path, **ARCH)
    assert meta["parameters"] > 0 and meta["trained_on"] == "test"
    # a loaded network scores where the machine is fastest: the GPU where there is one
    from pile_drake.foresight.dvf import device

    assert {p.device for p in loaded.parameters()} == {device()}
    model = DVFOriginalModel(loaded, Board(), 0.2, meta, batch_size=7, precision="float32")
    lyap = LyapunovFunction(make_target("square"), 16)
    scores = model.lyapunov_values(x[0], acts, lyap)
    direct = lyap.values(model.predict(x[0], acts))
    np.testing.assert_allclose(scores, direct, rtol=1e-4)
    path.write_bytes(path.read_bytes()[:100])
    with pytest.raises(ValueError, match="truncated, corrupt"):
        load_dvf_net(path, **ARCH)
    with pytest.raises(FileNotFoundError, match="pile-drake train"):
        load_dvf_net(tmp_path / "nothing", **ARCH)


def test_the_bins_of_a_dotted_name_are_files_of_their_own(tmp_path):
    """``train dvf-affine --out t_lr0.01`` names its bins t_lr0.01_bin<k>: each its own file
    (Path.with_suffix made all of them t_lr0.safetensors)."""
    names = [save_dvf(DVFNet(16, 5, **ARCH), tmp_path / f"t_lr0.01_bin{k}", {}) for k in range(3)]
    assert [p.name for p in names] == [f"t_lr0.01_bin{k}.safetensors" for k in range(3)]
    assert all((tmp_path / f"t_lr0.01_bin{k}.json").is_file() for k in range(3))
    assert load_dvf_net(tmp_path / "t_lr0.01_bin2", **ARCH)[0].resolution == 16


def test_dvf_affine_batched_scores_and_identity_start():
    from pile_drake.foresight.dvf import DVFAffineModel, load_dvf_model

    x, y, _, acts = data(n=30)
    lyap = LyapunovFunction(make_target("square"), 16)
    nets = [DVFNet(16, 0, **ARCH) for _ in range(2)]
    model = DVFAffineModel(nets, [0.1, 0.2], Board(), precision="float32")  # bfloat16: its own test below
    # untrained = identity map in the push frame, so the residual blend returns the image
    np.testing.assert_allclose(model.predict(x[0], acts[:3]), np.broadcast_to(x[0], (3, 16, 16)), atol=1e-6)
    for net in nets:
        torch_init(net)
    scores = model.lyapunov_values(x[0], acts, lyap)
    np.testing.assert_allclose(scores, lyap.values(model.predict(x[0], acts)), rtol=1e-4)
    with pytest.raises(FileNotFoundError, match="train one with"):
        load_dvf_model("dvf-affine", "missing")


def torch_init(net):
    import torch

    torch.manual_seed(0)
    torch.nn.init.normal_(net.out.weight, std=0.1)


@pytest.mark.parametrize("name", ["dvf-original", "dvf-affine"])
def test_shipped_dvf_models_load_and_predict(name):
    from pile_drake.foresight import make_model

    model = make_model(name, board=Board(), resolution=32)
    x = np.zeros((32, 32), np.float32)
    x[10:14, 10:14] = 1.0
    acts = np.array([[-0.1, 0.1, 0.0, 0.12], [0.1, -0.1, 3.0, 0.04]])
    pred = model.predict(x, acts)
    assert pred.shape == (2, 32, 32) and np.all(np.isfinite(pred))
    assert model.metadata["training_pairs"] >= 5000
    from pile_drake.foresight.registry import shipped_model_path

    with pytest.raises(ValueError, match="is 32x32, the loop 16x16"):
        make_model(name, board=Board(), resolution=16, model_path=str(shipped_model_path(name, 32)))
    with pytest.raises(FileNotFoundError, match="_16"):
        make_model(name, board=Board(), resolution=16)


def test_scoring_precision_is_chosen_and_bfloat16_scores_agree(monkeypatch):
    import torch

    from pile_drake.foresight.dvf import DVFAffineModel, scoring_dtype

    assert scoring_dtype("float32") == torch.float32 and scoring_dtype("bfloat16") == torch.bfloat16
    monkeypatch.setenv("PILE_DRAKE_DVF_PRECISION", "float32")
    assert scoring_dtype() == torch.float32
    with pytest.raises(ValueError, match="precision must be one of"):
        scoring_dtype("float8")
    x, _, _, acts = data(n=30)
    lyap = LyapunovFunction(make_target("square"), 16)
    nets = [DVFNet(16, 0, **ARCH) for _ in range(2)]
    for net in nets:
        torch_init(net)
    full = DVFAffineModel(nets, [0.1, 0.2], Board(), precision="float32").lyapunov_values(x[0], acts, lyap)
    half = DVFAffineModel(nets, [0.1, 0.2], Board(), precision="bfloat16").lyapunov_values(x[0], acts, lyap)
    np.testing.assert_allclose(half, full, rtol=2e-2)


def test_one_image_under_many_actions_is_the_batched_network_to_rounding():
    """DVF-Original's control step convolves the image's skip features once for all its
    actions: the same predictions as the image repeated once an action."""
    import torch

    x, _, u, _ = data(n=9)
    torch.manual_seed(0)
    net = DVFNet(16, 5, **ARCH).eval()
    for p in net.out.parameters():  # the output layer starts at zero: make the decoder count
        torch.nn.init.normal_(p, std=0.5)
    with torch.no_grad():
        image = torch.as_tensor(x[:1])
        actions = torch.as_tensor(u)
        z, skips = net.encode(image)  # as the control step scores one image
        shared = net.decode(z.expand(len(u), -1, -1, -1), skips, actions, image)
        repeated = net(image.expand(len(u), -1, -1).contiguous(), actions)
    assert shared.shape == repeated.shape == (9, 16, 16)
    assert float((repeated - image).abs().max()) > 1e-3  # the decoder changes the image
    torch.testing.assert_close(shared, repeated, rtol=1e-5, atol=1e-6)

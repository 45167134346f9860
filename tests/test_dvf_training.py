import json

import numpy as np

from pile_drake.core.board import Board
from pile_drake.foresight.dvf import DVFAffineModel, load_dvf_net
from pile_drake.foresight.dvf_nets import DVFNet
from pile_drake.foresight.dvf_training import train, train_dvf

from test_dvf import ARCH, data


def test_training_lowers_the_loss_and_resumes(tmp_path):
    x, y, u, _ = data()
    ckpt = tmp_path / "ckpt"
    net = DVFNet(16, 5, **ARCH)
    h1 = train(net, x, y, u, ckpt, epochs=3, restarts=1, lr=0.01, step=2, batch_size=8, progress=False)
    assert len(h1["train"]) == 3 and h1["train"][-1] < h1["train"][0]
    # asking for more epochs resumes from the checkpoint instead of starting again
    net2 = DVFNet(16, 5, **ARCH)
    h2 = train(net2, x, y, u, ckpt, epochs=3, restarts=2, lr=0.01, step=2, batch_size=8, progress=False)
    assert len(h2["train"]) == 6 and h2["train"][:3] == h1["train"]


def test_an_interrupted_run_resumes_to_the_same_result(tmp_path):
    x, y, u, _ = data()
    whole = DVFNet(16, 5, **ARCH)
    h_whole = train(whole, x, y, u, tmp_path / "whole", epochs=4, restarts=1, step=2, batch_size=8, progress=False)
    # 2 epochs, "killed", then resumed with the same arguments: Adam's state comes back too
    train(DVFNet(16, 5, **ARCH), x, y, u, tmp_path / "cut", epochs=2, restarts=1, step=2, batch_size=8, progress=False)
    resumed = DVFNet(16, 5, **ARCH)
    assert json.loads((tmp_path / "cut.json").read_text())["epochs_done"] == 2
    h_resumed = train(resumed, x, y, u, tmp_path / "cut", epochs=4, restarts=1, step=2, batch_size=8, progress=False)
    assert np.allclose(h_resumed["train"], h_whole["train"]) and np.allclose(h_resumed["validation"], h_whole["validation"])


def test_train_dvf_affine_writes_one_network_per_bin_that_loads(tmp_path):
    x, y, _, acts = data(n=30)
    arrays = {"before": x, "after": y, "action": np.column_stack([acts[:, :3], np.where(np.arange(30) % 2, 0.2, 0.1)])}
    meta = train_dvf("dvf-affine", arrays, [0.1, 0.2], Board(), tmp_path / "aff", epochs=1, restarts=1,
                     batch_size=8, progress=False, **ARCH)
    assert [h["train"][0] > 0 for h in meta["histories"]] == [True, True]
    assert [json.loads((tmp_path / f"{name}.json").read_text())["training_pairs"] for name in meta["bins"]] == [15, 15]
    loaded = DVFAffineModel([load_dvf_net(tmp_path / name, **ARCH)[0] for name in meta["bins"]], meta["push_lengths"])
    assert loaded.resolution == 16 and len(loaded.nets) == 2

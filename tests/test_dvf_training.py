import json
import os

import numpy as np
import pytest
import torch
from test_dvf import ARCH, data

from pile_drake.foresight import dvf_training
from pile_drake.foresight.dvf import DVFAffineModel, load_dvf_net
from pile_drake.foresight.dvf_nets import DVFNet
from pile_drake.foresight.dvf_training import train, train_dvf
from pile_drake.pile.board import Board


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
    assert np.allclose(h_resumed["train"], h_whole["train"]) and np.allclose(
        h_resumed["validation"], h_whole["validation"]
    )


def test_train_dvf_affine_writes_one_network_per_bin_that_loads(tmp_path):
    x, y, _, acts = data(n=30)
    arrays = {"before": x, "after": y, "action": np.column_stack([acts[:, :3], np.where(np.arange(30) % 2, 0.2, 0.1)])}
    meta = train_dvf(
        "dvf-affine",
        arrays,
        [0.1, 0.2],
        Board(),
        tmp_path / "aff",
        epochs=1,
        restarts=1,
        batch_size=8,
        progress=False,
        **ARCH,
    )
    assert [h["train"][0] > 0 for h in meta["histories"]] == [True, True]
    assert [json.loads((tmp_path / f"{name}.json").read_text())["training_pairs"] for name in meta["bins"]] == [15, 15]
    loaded = DVFAffineModel([load_dvf_net(tmp_path / name, **ARCH)[0] for name in meta["bins"]], meta["push_lengths"])
    assert loaded.resolution == 16 and len(loaded.nets) == 2


def run(ckpt, epochs):
    x, y, u, _ = data()
    torch.manual_seed(1)  # the same initial weights for every run (a resumed one loads its own)
    net = DVFNet(16, 5, **ARCH)
    history = train(net, x, y, u, ckpt, epochs=epochs, restarts=1, step=2, batch_size=8, progress=False)
    return net, history


def same_weights(a, b):
    sa, sb = a.state_dict(), b.state_dict()
    return sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)


def test_a_run_killed_mid_checkpoint_resumes_from_the_last_whole_one(tmp_path, monkeypatch):
    whole, h_whole = run(tmp_path / "whole", 3)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "whole.e3.adam.safetensors",
        "whole.e3.safetensors",
        "whole.json",
    ]
    run(tmp_path / "cut", 2)

    # interrupted after epoch 3's weights and Adam state are written, before the state naming them
    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(dvf_training, "atomic_write_json", interrupt)
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path / "cut", 3)
    monkeypatch.undo()
    assert json.loads((tmp_path / "cut.json").read_text())["epochs_done"] == 2
    assert (tmp_path / "cut.e3.safetensors").exists() and (tmp_path / "cut.e2.safetensors").exists()
    (tmp_path / "cut.e3.safetensors.tmp").write_bytes(b"half-written")  # as a SIGKILL mid-write leaves it
    resumed, h_resumed = run(tmp_path / "cut", 3)
    assert h_resumed == {**h_whole, "epoch_seconds": h_resumed["epoch_seconds"]} and same_weights(resumed, whole)
    assert sorted(p.name for p in tmp_path.glob("cut*")) == [
        "cut.e3.adam.safetensors",
        "cut.e3.safetensors",
        "cut.json",
    ]


def test_a_corrupt_or_missing_checkpoint_is_never_used(tmp_path):
    run(tmp_path / "ckpt", 1)
    weights = tmp_path / "ckpt.e1.safetensors"
    good = weights.read_bytes()
    weights.write_bytes(good[: len(good) // 2])
    with pytest.raises(ValueError, match=r"ckpt\.e1\.safetensors.*truncated or corrupt.*delete the checkpoint folder"):
        run(tmp_path / "ckpt", 2)
    weights.write_bytes(good[:-1] + bytes([good[-1] ^ 1]))  # one flipped bit: loads, but is not what was written
    with pytest.raises(ValueError, match="SHA-256"):
        run(tmp_path / "ckpt", 2)
    (tmp_path / "ckpt.e1.adam.safetensors").unlink()
    weights.write_bytes(good)
    with pytest.raises(ValueError, match=r"ckpt\.e1\.adam\.safetensors.*cannot be read"):
        run(tmp_path / "ckpt", 2)


def test_an_older_versions_checkpoint_resumes_unless_interrupted_between_its_writes(tmp_path):
    whole, _ = run(tmp_path / "whole", 2)
    run(tmp_path / "old", 1)
    # the older layout: weights and Adam state in place, then a state that names no files
    (tmp_path / "old.e1.safetensors").rename(tmp_path / "old.safetensors")
    (tmp_path / "old.e1.adam.safetensors").rename(tmp_path / "old.adam.safetensors")
    state = json.loads((tmp_path / "old.json").read_text())
    del state["files"]
    (tmp_path / "old.json").write_text(json.dumps(state))
    stamp = (tmp_path / "old.json").stat().st_mtime_ns
    os.utime(tmp_path / "old.safetensors", ns=(stamp + 10**9, stamp + 10**9))  # weights written after the state
    with pytest.raises(ValueError, match="newer than its state"):
        run(tmp_path / "old", 2)
    os.utime(tmp_path / "old.safetensors", ns=(stamp - 10**9, stamp - 10**9))
    resumed, _ = run(tmp_path / "old", 2)
    assert same_weights(resumed, whole)
    assert sorted(p.name for p in tmp_path.glob("old*")) == [
        "old.e2.adam.safetensors",
        "old.e2.safetensors",
        "old.json",
    ]


def test_the_same_seed_gives_the_same_weights_in_any_process(tmp_path):
    x, y, u, acts = data(n=20)
    arrays = {"before": x, "after": y, "action": acts}
    weights = []
    for k in range(2):
        torch.manual_seed(100 + k)  # as each new process starts: torch seeds itself at random
        train_dvf(
            "dvf-original",
            arrays,
            [0.2],
            Board(),
            tmp_path / f"run{k}",
            epochs=1,
            restarts=1,
            batch_size=8,
            progress=False,
            **ARCH,
        )
        weights.append(load_dvf_net(tmp_path / f"run{k}", **ARCH)[0])
    assert same_weights(*weights)


def test_a_resume_with_other_settings_is_refused_naming_them_before_anything_is_loaded(tmp_path):
    x, y, u, _ = data()
    ckpt = tmp_path / "ckpt"
    args = dict(epochs=2, restarts=1, step=2, batch_size=8, progress=False)
    train(DVFNet(16, 5, **ARCH), x, y, u, ckpt, **args)
    state = (tmp_path / "ckpt.json").read_bytes()
    with pytest.raises(dvf_training.SettingsMismatch) as err:
        train(DVFNet(16, 5, **ARCH), x, y, u, ckpt, **{**args, "batch_size": 3}, lr=0.5, seed=7)
    assert sorted(d[0] for d in err.value.differences) == ["batch_size", "lr", "seed"]
    assert ("lr", 0.01, 0.5) in err.value.differences
    with pytest.raises(dvf_training.SettingsMismatch) as err:
        train(DVFNet(16, 5, **ARCH), x[::-1], y[::-1], u[::-1], ckpt, **args)  # the same pairs in another order
    assert [d[0] for d in err.value.differences] == ["data_sha256"]
    with pytest.raises(dvf_training.SettingsMismatch) as err:
        train(DVFNet(16, 5, **{**ARCH, "hidden": 2 * ARCH["hidden"]}), x, y, u, ckpt, **args)
    assert "network_sha256" in [d[0] for d in err.value.differences]
    assert (tmp_path / "ckpt.json").read_bytes() == state  # nothing was trained or rewritten


def test_more_epochs_or_rounds_resume_while_the_finished_ones_start_the_new_schedule(tmp_path):
    x, y, u, _ = data()
    ckpt = tmp_path / "ckpt"
    args = dict(step=2, batch_size=8, progress=False)
    train(DVFNet(16, 5, **ARCH), x, y, u, ckpt, epochs=2, restarts=1, **args)
    assert len(train(DVFNet(16, 5, **ARCH), x, y, u, ckpt, epochs=2, restarts=2, **args)["train"]) == 4
    # 4 epochs done in rounds of 2: rounds of 3 would have run epoch 2 at another rate
    with pytest.raises(dvf_training.SettingsMismatch) as err:
        train(DVFNet(16, 5, **ARCH), x, y, u, ckpt, epochs=3, restarts=2, **args)
    assert [d[0] for d in err.value.differences] == ["epochs"]
    with pytest.raises(dvf_training.SettingsMismatch):  # fewer epochs than are done
        train(DVFNet(16, 5, **ARCH), x, y, u, ckpt, epochs=2, restarts=1, **args)

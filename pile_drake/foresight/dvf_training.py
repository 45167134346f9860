"""Training DVF-Original and DVF-Affine: the resumable loop and the two recipes.

:func:`train` follows the paper's schedule by default: Adam, lr 0.01, StepLR x0.1 every
100 epochs for 500 epochs, then 500 more resumed from there (the scheduler restarted);
Frobenius loss; a held-out validation split; a checkpoint (safetensors weights, Adam's
state, and a JSON state) after every epoch, from which an interrupted run resumes.
:func:`train_dvf` trains either model from a push dataset's arrays and writes its files
(:func:`~pile_drake.foresight.dvf.save_dvf`). A GPU is used when torch sees one; nothing
requires it.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from ..core.actions import nearest_length_bin
from ..core.board import Board
from ..core.files import atomic_write_json
from .dvf import FORMAT, device, encode_actions, save_dvf
from .dvf_nets import DVFNet
from .fit_linear import push_frame_pairs
from .registry import DVF_MODELS as KINDS


def train(net: DVFNet, inputs: np.ndarray, targets: np.ndarray, actions: np.ndarray | None, checkpoint: Path,
          epochs: int = 500, restarts: int = 2, lr: float = 0.01, step: int = 100, gamma: float = 0.1,
          batch_size: int = 64, validation: float = 0.1, seed: int = 0, progress: bool = True) -> dict:
    """Train ``net`` to map ``inputs`` (and ``actions``) to ``targets``; resumable.

    ``restarts`` rounds of ``epochs`` epochs, each with a fresh StepLR schedule from
    ``lr`` (the paper: 2 x 500). State is checkpointed after every epoch to
    ``checkpoint`` (.safetensors + .json); calling again with the same arguments resumes
    from the last finished epoch. Returns the history (train / validation loss per epoch)."""
    from safetensors.torch import load_file, save_file

    checkpoint = Path(checkpoint)
    state_path = checkpoint.with_suffix(".json")
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(inputs))
    n_val = max(1, int(round(validation * len(inputs))))
    val, tr = order[:n_val], order[n_val:]
    dev = device()
    net.to(dev)
    X = torch.as_tensor(np.asarray(inputs, np.float32))
    Y = torch.as_tensor(np.asarray(targets, np.float32))
    U = None if actions is None else torch.as_tensor(np.asarray(actions, np.float32))
    history = {"train": [], "validation": [], "epoch_seconds": []}
    done = 0
    # One Adam for the whole run: its moment estimates carry from epoch to epoch (and,
    # through the checkpoint, across an interruption); StepLR only sets its rate.
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    opt_path = checkpoint.parent / (checkpoint.name + ".adam.safetensors")
    if state_path.exists() and checkpoint.with_suffix(".safetensors").exists():
        state = json.loads(state_path.read_text())
        net.load_state_dict(load_file(str(checkpoint.with_suffix(".safetensors"))))
        if opt_path.exists():
            _load_adam(opt, load_file(str(opt_path)))
        history, done = state["history"], state["epochs_done"]
    total = epochs * restarts
    bar = tqdm(total=total, initial=done, desc=f"train {checkpoint.stem}", unit="epoch", disable=not progress)
    for epoch in range(done, total):
        round_epoch = epoch % epochs
        for group in opt.param_groups:
            group["lr"] = lr * gamma ** (round_epoch // step)
        t = time.perf_counter()
        net.train()
        perm = torch.as_tensor(np.random.default_rng([seed, epoch]).permutation(tr))
        losses = []
        for lo in range(0, len(perm), batch_size):
            idx = perm[lo:lo + batch_size]
            x, y = X[idx].to(dev), Y[idx].to(dev)
            pred = net(x, None if U is None else U[idx].to(dev))
            loss = torch.linalg.matrix_norm(pred - y).mean()  # the paper's Frobenius loss
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(loss.item())
        net.eval()
        with torch.inference_mode():
            vidx = torch.as_tensor(val)
            vpred = net(X[vidx].to(dev), None if U is None else U[vidx].to(dev))
            vloss = float(torch.linalg.matrix_norm(vpred - Y[vidx].to(dev)).mean())
        history["train"].append(float(np.mean(losses)))
        history["validation"].append(vloss)
        history["epoch_seconds"].append(time.perf_counter() - t)
        save_file({k: v.detach().cpu().contiguous() for k, v in net.state_dict().items()}, str(checkpoint.with_suffix(".safetensors")))
        save_file(_adam_tensors(opt), str(opt_path))
        atomic_write_json(state_path, {"epochs_done": epoch + 1, "history": history}, indent=None)
        bar.update(1)
        bar.set_postfix(train=f"{history['train'][-1]:.3f}", val=f"{vloss:.3f}")
    bar.close()
    net.cpu().eval()
    return history


def _adam_tensors(opt: torch.optim.Adam) -> dict:
    """Adam's per-parameter state as flat named tensors (safetensors holds no pickles)."""
    out = {}
    for i, st in opt.state_dict()["state"].items():
        for key, value in st.items():
            out[f"{i}.{key}"] = torch.as_tensor(value).detach().cpu().contiguous()
    return out


def _load_adam(opt: torch.optim.Adam, tensors: dict) -> None:
    state = {}
    for name, value in tensors.items():
        i, key = name.split(".", 1)
        state.setdefault(int(i), {})[key] = value
    opt.load_state_dict({"state": state, "param_groups": opt.state_dict()["param_groups"]})


def train_dvf(kind: str, arrays: dict, lengths, board: Board, out, epochs: int = 500, restarts: int = 2,
              lr: float = 0.01, step: int = 100, batch_size: int = 64, seed: int = 0, progress: bool = True,
              half: bool = False, **arch) -> dict:
    """Train DVF-Original (``kind="dvf-original"``, on (I_k, u, I_{k+1}) triples) or
    DVF-Affine (``"dvf-affine"``, one network per bin on push-frame pairs); checkpoints in
    ``<out>.ckpt/`` so an interrupted run resumes; final weights and sidecars at ``out``.
    Returns the metadata written."""
    out = Path(out)
    ckpt = out.parent / (out.name + ".ckpt")
    ckpt.mkdir(parents=True, exist_ok=True)
    n = arrays["before"].shape[-1]
    common = {"epochs": epochs, "restarts": restarts, "lr": lr, "step": step, "batch_size": batch_size, "seed": seed,
              "device": str(device())}
    if kind == "dvf-original":
        net = DVFNet(n, 5, **arch)
        u = encode_actions(arrays["action"], board, max(lengths))
        hist = train(net, arrays["before"], arrays["after"], u, ckpt / "net", epochs, restarts, lr, step,
                     batch_size=batch_size, seed=seed, progress=progress)
        meta = {**common, "model": "dvf-original", "training_pairs": int(len(u)), "history": hist,
                "max_length": float(max(lengths)), "board_side": board.side}
        save_dvf(net, out, meta, half)
        return meta
    if kind not in KINDS:
        raise ValueError(f"unknown DVF kind {kind!r}: one of {', '.join(KINDS)}")
    lengths = np.asarray(lengths, dtype=float)
    bins = nearest_length_bin(arrays["action"][:, 3], lengths)
    histories = []
    for b in range(len(lengths)):
        idx = np.flatnonzero(bins == b)
        X, Y = push_frame_pairs(arrays["before"][idx], arrays["after"][idx], arrays["action"][idx], board)
        net = DVFNet(n, 0, **arch)
        hist = train(net, X.reshape(-1, n, n), Y.reshape(-1, n, n), None, ckpt / f"bin{b}", epochs, restarts, lr, step,
                     batch_size=batch_size, seed=seed + b, progress=progress)
        save_dvf(net, out.parent / f"{out.name}_bin{b}", {**common, "model": "dvf-affine", "bin": b,
                                                           "length": float(lengths[b]), "training_pairs": int(len(idx)), "history": hist}, half)
        histories.append(hist)
    meta = {**common, "model": "dvf-affine", "push_lengths": lengths.tolist(), "board_side": board.side,
            "bins": [f"{out.name}_bin{b}" for b in range(len(lengths))], "training_pairs": int(len(bins)),
            "format": FORMAT, "resolution": n}
    atomic_write_json(out.with_suffix(".json"), {**meta, "histories": histories})
    return {**meta, "histories": histories}

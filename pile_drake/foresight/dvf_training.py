"""Training DVF-Original and DVF-Affine: the resumable loop and the two recipes.

:func:`train` follows the paper's schedule by default: Adam, lr 0.01, StepLR x0.1 every
100 epochs for 500 epochs, then 500 more resumed from there (the scheduler restarted);
Frobenius loss; a held-out validation split; a checkpoint (safetensors weights, Adam's
state, and a JSON state naming them, written as one unit) after every epoch, from which an
interrupted or killed run resumes to the weights an uninterrupted run gives.
:func:`train_dvf` trains either model from a push dataset's arrays and writes its files
(:func:`~pile_drake.foresight.dvf.save_dvf`). A GPU is used when torch sees one; nothing
requires it.
"""

from __future__ import annotations

import glob
import hashlib
import re
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from ..pile.actions import nearest_length_bin
from ..pile.board import Board
from ..util.files import atomic_path, atomic_write_json, format_path, read_json
from .dvf import FORMAT, device, encode_actions, save_dvf
from .dvf_nets import DVFNet
from .registry import DVF_MODELS as KINDS
from .switched_linear.fit import push_frame_pairs


def train(
    net: DVFNet,
    inputs: np.ndarray,
    targets: np.ndarray,
    actions: np.ndarray | None,
    checkpoint: Path,
    epochs: int = 500,
    restarts: int = 2,
    lr: float = 0.01,
    step: int = 100,
    gamma: float = 0.1,
    batch_size: int = 64,
    validation: float = 0.1,
    seed: int = 0,
    progress: bool = True,
    recorded: dict | None = None,
) -> dict:
    """Train ``net`` to map ``inputs`` (and ``actions``) to ``targets``; resumable.

    ``restarts`` rounds of ``epochs`` epochs, each with a fresh StepLR schedule from
    ``lr`` (the paper: 2 x 500). State is checkpointed after every epoch (see
    :func:`_write_checkpoint`: the JSON state ``checkpoint`` .json naming that epoch's
    weights and Adam state); calling again with the same arguments resumes from the last
    finished epoch, to the weights an uninterrupted run ends with. The checkpoint records
    every setting and a digest of the data and the network's layout (``recorded``
    overrides entries with what the caller's user gave, e.g. the seed of the whole run):
    calling with other ones raises :class:`SettingsMismatch` before anything is loaded. A kill or Ctrl-C at any
    point leaves the last finished epoch's checkpoint whole (KeyboardInterrupt propagates);
    a checkpoint whose files are missing or corrupt raises ValueError, never resumes.
    Returns the history (train / validation loss per epoch)."""
    checkpoint = Path(checkpoint)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(inputs))
    n_val = max(1, int(round(validation * len(inputs))))
    val, tr = order[:n_val], order[n_val:]
    dev = device()
    net.to(dev)
    inputs, targets = np.ascontiguousarray(inputs, np.float32), np.ascontiguousarray(targets, np.float32)
    actions = None if actions is None else np.ascontiguousarray(actions, np.float32)
    X, Y = torch.as_tensor(inputs), torch.as_tensor(targets)
    U = None if actions is None else torch.as_tensor(actions)
    history = {"train": [], "validation": [], "epoch_seconds": []}
    settings = {
        "epochs": epochs,
        "restarts": restarts,
        "lr": lr,
        "step": step,
        "gamma": gamma,
        "batch_size": batch_size,
        "validation": validation,
        "seed": seed,
        "data_sha256": _data_digest(inputs, targets, actions),
        "network_sha256": _network_digest(net),
        **(recorded or {}),
    }
    # One Adam for the whole run: its moment estimates carry from epoch to epoch (and,
    # through the checkpoint, across an interruption); StepLR only sets its rate.
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    done, state = 0, _read_checkpoint(checkpoint, net, opt, settings)
    if state is not None:
        history, done = state["history"], state["epochs_done"]
    total = epochs * restarts
    with tqdm(total=total, initial=done, desc=f"train {checkpoint.stem}", unit="epoch", disable=not progress) as bar:
        for epoch in range(done, total):
            round_epoch = epoch % epochs
            for group in opt.param_groups:
                group["lr"] = lr * gamma ** (round_epoch // step)
            t = time.perf_counter()
            net.train()
            perm = torch.as_tensor(np.random.default_rng([seed, epoch]).permutation(tr))
            losses = []
            for lo in range(0, len(perm), batch_size):
                idx = perm[lo : lo + batch_size]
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
            _write_checkpoint(checkpoint, epoch + 1, history, net, opt, settings)
            bar.update(1)
            bar.set_postfix(train=f"{history['train'][-1]:.3f}", val=f"{vloss:.3f}")
    net.cpu().eval()
    return history


# A checkpoint ``<dir>/<name>`` is the JSON state ``<name>.json`` (epochs done, history,
# and the names and SHA-256 of the two files below) and the files of the epoch it names:
# ``<name>.e<epochs done>.safetensors`` (weights) and ``.e<epochs done>.adam.safetensors``.
# Older versions wrote ``<name>.safetensors`` and ``<name>.adam.safetensors`` in place.
_STATE_FILES = ("weights", "adam")


def _state_path(checkpoint: Path) -> Path:
    return format_path(checkpoint, ".json")


def _epoch_file(checkpoint: Path, epochs_done: int, what: str) -> Path:
    infix = "" if what == "weights" else ".adam"
    return checkpoint.parent / f"{checkpoint.name}.e{epochs_done}{infix}.safetensors"


class SettingsMismatch(ValueError):
    """A checkpoint made with other settings than a resumed run's: resuming would mix
    the weights of one run with the record of another. ``differences`` lists
    ``(setting, checkpoint's value, this run's value)``; ``checkpoint`` is its folder."""

    def __init__(self, checkpoint: Path, differences: list[tuple]):
        self.checkpoint, self.differences = Path(checkpoint), differences
        told = ", ".join(f"{name} {old!r} -> {new!r}" for name, old, new in differences)
        super().__init__(
            f"the training checkpoint in {str(self.checkpoint)!r} was made with other settings ({told}); "
            f"train with the first run's settings to resume it, or delete {str(self.checkpoint)!r} to start afresh"
        )


def _data_digest(*arrays) -> str:
    """SHA-256 over the training arrays (float32, C-contiguous; None skipped): other data,
    another run."""
    h = hashlib.sha256()
    for a in arrays:
        if a is not None:
            h.update(repr(a.shape).encode())
            h.update(a)
    return h.hexdigest()


def _network_digest(net: DVFNet) -> str:
    """SHA-256 of the network's parameter names and shapes: its architecture."""
    layout = [(k, tuple(v.shape)) for k, v in net.state_dict().items()]
    return hashlib.sha256(repr(layout).encode()).hexdigest()


def _check_settings(checkpoint: Path, state: dict, settings: dict) -> None:
    """SettingsMismatch unless resuming the checkpoint (``state``) gives what a run of
    ``settings`` from the start gives: every setting the same, except that the rounds
    and epochs may change while the finished epochs are still the start of the new
    schedule (more rounds after the paper's first 500 epochs; a longer first round). A
    checkpoint of an older version records no settings and is taken as it is."""
    found = state.get("settings")
    if found is None:
        return
    if not isinstance(found, dict):
        raise ValueError(f"training checkpoint {str(checkpoint)!r} has damaged settings; delete its folder to start")
    done = state.get("epochs_done", 0)
    schedule = ("epochs", "restarts")
    differences = [(k, found.get(k), v) for k, v in settings.items() if k not in schedule and found.get(k) != v]
    same_start = found.get("epochs") == settings["epochs"] or done <= min(found.get("epochs", 0), settings["epochs"])
    if not same_start or done > settings["epochs"] * settings["restarts"]:
        differences += [(k, found.get(k), settings[k]) for k in schedule if found.get(k) != settings[k]]
    if differences:
        raise SettingsMismatch(checkpoint.parent, differences)


def _write_checkpoint(
    checkpoint: Path, epochs_done: int, history: dict, net: DVFNet, opt: torch.optim.Adam, settings: dict
) -> None:
    """Checkpoint as one unit. The epoch's two files are written under new names (each
    atomically), then the JSON state naming them replaces the previous one atomically,
    and only then are the previous epoch's files deleted. The state is the commit point:
    a kill anywhere before its rename leaves the previous state with the files it names
    (the new files are orphans, removed on resume), a kill after it leaves the new one;
    never the weights of one epoch with the Adam state or history of another."""
    from safetensors.torch import save

    blobs = {
        "weights": save({k: v.detach().cpu().contiguous() for k, v in net.state_dict().items()}),
        "adam": save(_adam_tensors(opt)),
    }
    files = {}
    for what, blob in blobs.items():
        path = _epoch_file(checkpoint, epochs_done, what)
        with atomic_path(path) as tmp:
            tmp.write_bytes(blob)
        files[what] = {"file": path.name, "sha256": hashlib.sha256(blob).hexdigest()}
    atomic_write_json(
        _state_path(checkpoint),
        {"epochs_done": epochs_done, "history": history, "files": files, "settings": settings},
        indent=None,
    )
    _remove_orphans(checkpoint, {f["file"] for f in files.values()})


def _remove_orphans(checkpoint: Path, keep: set) -> None:
    """Delete this checkpoint's epoch files other than ``keep``: the previous epoch's,
    those of an epoch killed before its state was written, half-written temporaries, and
    the in-place files of older versions."""
    pattern = re.compile(rf"{re.escape(checkpoint.name)}(\.e\d+)?(\.adam)?\.safetensors(\.tmp)?")
    for path in checkpoint.parent.glob(f"{glob.escape(checkpoint.name)}.*"):
        if pattern.fullmatch(path.name) and path.name not in keep:
            path.unlink(missing_ok=True)
    _state_path(checkpoint).with_name(_state_path(checkpoint).name + ".tmp").unlink(missing_ok=True)


def _read_checkpoint(checkpoint: Path, net: DVFNet, opt: torch.optim.Adam, settings: dict) -> dict | None:
    """Load the checkpoint's weights into ``net`` and Adam state into ``opt``; return its
    state (None, after removing any orphaned files, when there is no checkpoint yet).
    Missing, corrupt or mismatched files raise ValueError naming the file; a checkpoint
    of other ``settings`` raises :class:`SettingsMismatch` before anything is loaded."""
    from safetensors.torch import load

    state_path = _state_path(checkpoint)
    if not state_path.is_file():
        _remove_orphans(checkpoint, set())
        return None
    start_again = f"delete the checkpoint folder {str(checkpoint.parent)!r} to train from the start"
    try:
        state = read_json(state_path, "training checkpoint state")
    except ValueError as err:
        raise ValueError(f"{err}: {start_again}") from None
    _check_settings(checkpoint, state, settings)
    if "files" not in state:
        return _read_legacy_checkpoint(checkpoint, state, net, opt, start_again)
    try:
        files = {what: state["files"][what] for what in _STATE_FILES}
        done = int(state["epochs_done"])
        state["history"]["train"]
    except (KeyError, TypeError, ValueError) as err:
        raise ValueError(
            f"training checkpoint state {str(state_path)!r} is incomplete ({err!r}): {start_again}"
        ) from None
    tensors = {}
    for what, entry in files.items():
        path = checkpoint.parent / entry["file"]
        try:
            blob = path.read_bytes()
        except OSError as err:
            raise ValueError(
                f"checkpoint file {str(path)!r}, named by {str(state_path)!r}, cannot be read ({err.strerror}): "
                f"{start_again}"
            ) from None
        if hashlib.sha256(blob).hexdigest() != entry.get("sha256"):
            raise ValueError(
                f"checkpoint file {str(path)!r} is truncated or corrupt (its SHA-256 does not match "
                f"{str(state_path)!r}): {start_again}"
            )
        tensors[what] = _load_tensors(load, blob, path, start_again)
    _load_state(net, opt, tensors, checkpoint, start_again)
    _remove_orphans(checkpoint, {entry["file"] for entry in files.values()})
    return {**state, "epochs_done": done}


def _read_legacy_checkpoint(
    checkpoint: Path, state: dict, net: DVFNet, opt: torch.optim.Adam, start_again: str
) -> dict | None:
    """A checkpoint of an older version: weights and Adam state rewritten in place each
    epoch, then the JSON state. It is consistent only if the state was written after both
    files (a kill between the writes leaves a newer file with an older state)."""
    from safetensors.torch import load

    state_path = _state_path(checkpoint)
    weights, adam = format_path(checkpoint, ".safetensors"), checkpoint.parent / f"{checkpoint.name}.adam.safetensors"
    if not weights.is_file():  # what older versions did: no weights, no checkpoint
        return None
    stamp = state_path.stat().st_mtime_ns
    for path in (weights, adam):
        if path.is_file() and path.stat().st_mtime_ns > stamp:
            raise ValueError(
                f"checkpoint file {str(path)!r} is newer than its state {str(state_path)!r} "
                f"(the run was interrupted between the two): {start_again}"
            )
    tensors = {"weights": _load_tensors(load, weights.read_bytes(), weights, start_again)}
    if adam.is_file():
        tensors["adam"] = _load_tensors(load, adam.read_bytes(), adam, start_again)
    _load_state(net, opt, tensors, checkpoint, start_again)
    return state


def _load_tensors(load, blob: bytes, path: Path, start_again: str) -> dict:
    from safetensors import SafetensorError

    try:
        return load(blob)
    except (SafetensorError, ValueError, RuntimeError) as err:
        raise ValueError(f"checkpoint file {str(path)!r} is truncated or corrupt ({err}): {start_again}") from None


def _load_state(net: DVFNet, opt: torch.optim.Adam, tensors: dict, checkpoint: Path, start_again: str) -> None:
    try:
        net.load_state_dict(tensors["weights"])
        if "adam" in tensors:
            _load_adam(opt, tensors["adam"])
    except (RuntimeError, ValueError, KeyError) as err:
        raise ValueError(
            f"checkpoint {str(checkpoint)!r} does not fit this network (another architecture or "
            f"resolution?): {err}: {start_again}"
        ) from None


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


def train_dvf(
    kind: str,
    arrays: dict,
    lengths,
    board: Board,
    out,
    epochs: int = 500,
    restarts: int = 2,
    lr: float = 0.01,
    step: int = 100,
    batch_size: int = 64,
    seed: int = 0,
    progress: bool = True,
    half: bool = False,
    **arch,
) -> dict:
    """Train DVF-Original (``kind="dvf-original"``, on (I_k, u, I_{k+1}) triples) or
    DVF-Affine (``"dvf-affine"``, one network per bin on push-frame pairs); checkpoints in
    ``<out>.ckpt/`` so an interrupted run resumes; final weights and sidecars at ``out``.
    The initial weights come from ``seed`` too, so the same arguments give the same
    weights in any process. Returns the metadata written."""
    out = Path(out)
    ckpt = out.parent / (out.name + ".ckpt")
    ckpt.mkdir(parents=True, exist_ok=True)
    n = arrays["before"].shape[-1]
    common = {
        "epochs": epochs,
        "restarts": restarts,
        "lr": lr,
        "step": step,
        "batch_size": batch_size,
        "seed": seed,
        "device": str(device()),
    }
    if kind == "dvf-original":
        torch.manual_seed(seed)  # torch seeds itself at random in each process: fix the initial weights
        net = DVFNet(n, 5, **arch)
        u = encode_actions(arrays["action"], board, max(lengths))
        hist = train(
            net,
            arrays["before"],
            arrays["after"],
            u,
            ckpt / "net",
            epochs,
            restarts,
            lr,
            step,
            batch_size=batch_size,
            seed=seed,
            progress=progress,
        )
        meta = {
            **common,
            "model": "dvf-original",
            "training_pairs": int(len(u)),
            "history": hist,
            "max_length": float(max(lengths)),
            "board_side": board.side,
        }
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
        torch.manual_seed(seed + b)
        net = DVFNet(n, 0, **arch)
        hist = train(
            net,
            X.reshape(-1, n, n),
            Y.reshape(-1, n, n),
            None,
            ckpt / f"bin{b}",
            epochs,
            restarts,
            lr,
            step,
            batch_size=batch_size,
            seed=seed + b,
            progress=progress,
            recorded={"seed": seed, "bin": b},
        )
        save_dvf(
            net,
            out.parent / f"{out.name}_bin{b}",
            {
                **common,
                "model": "dvf-affine",
                "bin": b,
                "length": float(lengths[b]),
                "training_pairs": int(len(idx)),
                "history": hist,
            },
            half,
        )
        histories.append(hist)
    meta = {
        **common,
        "model": "dvf-affine",
        "push_lengths": lengths.tolist(),
        "board_side": board.side,
        "bins": [f"{out.name}_bin{b}" for b in range(len(lengths))],
        "training_pairs": int(len(bins)),
        "format": FORMAT,
        "resolution": n,
    }
    atomic_write_json(format_path(out, ".json"), {**meta, "histories": histories})
    return {**meta, "histories": histories}

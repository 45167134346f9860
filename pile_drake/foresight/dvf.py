"""DVF-Original and DVF-Affine as foresight models, their training, and their files.

- ``DVFOriginalModel``: one :class:`~pile_drake.foresight.dvf_nets.DVFNet` with the action
  appended to the latent. Scoring a grid encodes the image once and decodes every action
  in batches (skips broadcast), under ``torch.inference_mode``.
- ``DVFAffineModel``: one image-to-image network per push-length bin, applied in the push
  frame with the switched-linear model's operators: ``f(y, u) = y + S (net_i(T y) - T y)``
  (the same rim-aware residual blend, :mod:`~pile_drake.foresight.switched_linear`).

Training (:func:`train`) follows the paper's schedule by default: Adam, lr 0.01, StepLR
x0.1 every 100 epochs for 500 epochs, then 500 more resumed from there (the scheduler
restarted); Frobenius loss; a held-out validation split; a checkpoint (safetensors weights
plus a JSON state) after every epoch, from which an interrupted run resumes. A GPU is used
when torch sees one; nothing requires it.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import torch

from ..core.board import Board
from ..core.lyapunov import ratio_values
from ..core.push_frame import push_frames
from .base import ForesightModel
from .dvf_nets import DVFNet, parameter_count
from .files import read_json

FORMAT = "pile_drake.dvf/1"


def encode_actions(actions, board: Board, max_length: float) -> np.ndarray:
    """(A, 5) network inputs: x / half, y / half, cos theta, sin theta, l / max length."""
    a = np.asarray(actions, dtype=float).reshape(-1, 4)
    return np.stack([a[:, 0] / board.half, a[:, 1] / board.half, np.cos(a[:, 2]), np.sin(a[:, 2]),
                     a[:, 3] / max_length], axis=1).astype(np.float32)


def device() -> torch.device:
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


PRECISIONS = ("auto", "float32", "bfloat16")


def scoring_dtype(precision: str | None = None) -> torch.dtype:
    """The dtype control steps score in: ``precision`` (default ``$PILE_DRAKE_DVF_PRECISION``,
    else ``auto``). ``auto`` is bfloat16 where the CPU computes it natively (AVX512-BF16 /
    AMX: 2-3x faster here, V changes by ~1e-4 m) and float32 elsewhere. Prediction
    (``predict``, the evaluation tables) always runs in float32."""
    import os

    precision = precision or os.environ.get("PILE_DRAKE_DVF_PRECISION", "auto")
    if precision not in PRECISIONS:
        raise ValueError(f"DVF scoring precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
    if precision == "auto":
        native = torch.cuda.is_available() or torch.ops.mkldnn._is_mkldnn_bf16_supported()
        return torch.bfloat16 if native else torch.float32
    return torch.bfloat16 if precision == "bfloat16" else torch.float32


def scoring_context(dtype: torch.dtype, dev: torch.device):
    """Autocast to ``dtype`` (weights stay float32, so a net trained in place is scored as
    it is now), or nothing for float32."""
    import contextlib

    return contextlib.nullcontext() if dtype == torch.float32 else torch.autocast(dev.type, dtype=dtype)


class DVFOriginalModel(ForesightModel):
    name = "dvf-original"

    def __init__(self, net: DVFNet, board: Board = Board(), max_length: float = 0.2, metadata: dict | None = None,
                 batch_size: int = 256, precision: str | None = None):
        super().__init__(net.resolution)
        self.net = net.eval()
        self.board = board
        self.max_length = float(max_length)
        self.metadata = dict(metadata or {})
        self.batch_size = batch_size
        self.dtype = scoring_dtype(precision)

    def predict(self, images, actions):
        images, actions = self._broadcast(images, actions)
        dev = next(self.net.parameters()).device
        out = []
        with torch.inference_mode():
            for lo in range(0, len(actions), self.batch_size):
                x = torch.as_tensor(np.ascontiguousarray(images[lo:lo + self.batch_size]), device=dev)
                u = torch.as_tensor(encode_actions(actions[lo:lo + self.batch_size], self.board, self.max_length), device=dev)
                out.append(self.net(x, u).cpu().numpy())
        return np.concatenate(out).astype(np.float32)

    def lyapunov_values(self, image, actions, lyapunov, *, pile_state=None):
        actions = np.asarray(actions, dtype=float).reshape(-1, 4)
        dev = next(self.net.parameters()).device
        d = torch.as_tensor(lyapunov.d, dtype=torch.float32, device=dev)
        num, den = [], []
        with torch.inference_mode():
            x = torch.as_tensor(np.asarray(image, np.float32)[None], device=dev)
            with scoring_context(self.dtype, dev):
                z, skips = self.net.encode(x)
            for lo in range(0, len(actions), self.batch_size):
                u = torch.as_tensor(encode_actions(actions[lo:lo + self.batch_size], self.board, self.max_length), device=dev)
                with scoring_context(self.dtype, dev):  # the network only; the sums in float32
                    pred = self.net.decode(z.expand(len(u), -1, -1, -1), skips, u, x)
                pred = pred.float().flatten(1)
                num.append((pred @ d).cpu().numpy())
                den.append(pred.sum(1).cpu().numpy())
        return ratio_values(np.concatenate(num), np.concatenate(den))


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
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, initial=done, desc=f"train {checkpoint.stem}", unit="epoch")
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
        state_path.write_text(json.dumps({"epochs_done": epoch + 1, "history": history}))
        if bar is not None:
            bar.update(1)
            bar.set_postfix(train=f"{history['train'][-1]:.3f}", val=f"{vloss:.3f}")
    if bar is not None:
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


def save_dvf(net: DVFNet, path, metadata: dict, half: bool = False) -> Path:
    """Weights as safetensors plus a JSON sidecar (architecture, training, test error);
    ``half`` stores them as float16 (half the size; loading casts them back)."""
    from safetensors.torch import save_file

    path = Path(path).with_suffix(".safetensors")
    path.parent.mkdir(parents=True, exist_ok=True)
    dtype = torch.float16 if half else torch.float32
    save_file({k: v.detach().cpu().to(dtype).contiguous() for k, v in net.state_dict().items()}, str(path))
    meta = {**metadata, "format": FORMAT, "resolution": net.resolution, "action_dim": net.action_dim,
            "parameters": parameter_count(net), "stored_as": str(dtype).replace("torch.", "")}
    path.with_suffix(".json").write_text(json.dumps(meta, indent=2))
    return path


def load_dvf_net(path, **arch) -> tuple[DVFNet, dict]:
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    path = Path(path).with_suffix(".safetensors")
    if not path.is_file():
        raise FileNotFoundError(f"DVF weights {str(path)!r} do not exist (train them with pile-drake train)")
    meta = read_json(path.with_suffix(".json"), "DVF metadata sidecar", FORMAT)
    net = DVFNet(meta["resolution"], meta["action_dim"], **arch)
    try:
        net.load_state_dict(load_file(str(path)))
    except (SafetensorError, RuntimeError, OSError) as err:
        raise ValueError(f"DVF weights {str(path)!r} are truncated, corrupt or of another architecture: {err}") from None
    return net.eval(), meta


class DVFAffineModel(ForesightModel):
    """One image-to-image network per push-length bin, in the push frame:
    ``f(y, u) = y + S (net_i(T y) - T y)``, the switched-linear model's blend."""

    name = "dvf-affine"

    def __init__(self, nets: list[DVFNet], lengths, board: Board = Board(), metadata: dict | None = None,
                 batch_size: int = 256, precision: str | None = None):
        super().__init__(nets[0].resolution)
        if len(nets) != len(lengths):
            raise ValueError(f"{len(nets)} networks for {len(lengths)} push lengths")
        self.nets = [n.eval() for n in nets]
        self.dtype = scoring_dtype(precision)
        self.lengths = np.asarray(lengths, dtype=float)
        self.board = board
        self.metadata = dict(metadata or {})
        self.batch_size = batch_size

    def _warped(self, image, actions):
        """(A, P) push-frame images T_u y and the frames."""
        frames = push_frames(actions, self.board, self.resolution)
        y = np.asarray(image, dtype=float).ravel()
        return np.stack([f.forward @ y for f in frames]), frames

    def _net_outputs(self, Z: np.ndarray, bins: np.ndarray, scoring: bool = False) -> np.ndarray:
        """The networks' push-frame outputs; with ``scoring`` in the scoring dtype."""
        n = self.resolution
        out = np.empty_like(Z)
        dev = next(self.nets[0].parameters()).device
        dtype = self.dtype if scoring else torch.float32
        with torch.inference_mode():
            for b in np.unique(bins):
                idx = np.flatnonzero(bins == b)
                for lo in range(0, len(idx), self.batch_size):
                    sel = idx[lo:lo + self.batch_size]
                    x = torch.as_tensor(Z[sel].reshape(-1, n, n).astype(np.float32), device=dev)
                    with scoring_context(dtype, dev):
                        y = self.nets[b](x)
                    out[sel] = y.float().flatten(1).cpu().numpy()
        return out

    def _bins(self, actions):
        return np.argmin(np.abs(np.asarray(actions)[:, 3][:, None] - self.lengths), axis=1)

    def predict(self, images, actions):
        images, actions = self._broadcast(images, actions)
        n = self.resolution
        out = np.empty((len(actions), n, n), np.float32)
        bins = self._bins(actions)
        for i, (img, a) in enumerate(zip(images, actions)):
            Z, frames = self._warped(img, a[None])
            change = self._net_outputs(Z, bins[i:i + 1]) - Z
            out[i] = (img.ravel() + frames[0].splat @ change[0]).reshape(n, n)
        return out

    def lyapunov_values(self, image, actions, lyapunov, *, pile_state=None):
        actions = np.asarray(actions, dtype=float).reshape(-1, 4)
        Z, frames = self._warped(image, actions)
        change = self._net_outputs(Z, self._bins(actions), scoring=True) - Z
        y = np.asarray(image, dtype=float).ravel()
        d = lyapunov.d
        # V of y + S c is (d.y + (S^T d).c) / (1.y + (S^T 1).c): two dot products an action.
        num = np.array([d @ y + (f.splat.T @ d) @ c for f, c in zip(frames, change)])
        den = np.array([y.sum() + np.asarray(f.splat.sum(axis=0)).ravel() @ c for f, c in zip(frames, change)])
        return ratio_values(num, den)


def train_dvf(kind: str, arrays: dict, lengths, board: Board, out, epochs: int = 500, restarts: int = 2,
              lr: float = 0.01, step: int = 100, batch_size: int = 64, seed: int = 0, progress: bool = True,
              half: bool = False, **arch) -> dict:
    """Train DVF-Original (``kind="dvf-original"``, on (I_k, u, I_{k+1}) triples) or
    DVF-Affine (``"dvf-affine"``, one network per bin on push-frame pairs); checkpoints in
    ``<out>.ckpt/`` so an interrupted run resumes; final weights and sidecars at ``out``.
    Returns the metadata written."""
    from .fit_linear import push_frame_pairs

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
    if kind != "dvf-affine":
        raise ValueError(f"unknown DVF kind {kind!r}: dvf-original or dvf-affine")
    lengths = np.asarray(lengths, dtype=float)
    bins = np.argmin(np.abs(arrays["action"][:, 3][:, None] - lengths), axis=1)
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
    out.with_suffix(".json").write_text(json.dumps({**meta, "histories": histories}, indent=2))
    return {**meta, "histories": histories}


def load_dvf_model(kind: str, path, resolution: int | None = None, board: Board | None = None):
    """A trained DVF-Original or DVF-Affine model from its files."""
    path = Path(path)
    if kind == "dvf-original":
        net, meta = load_dvf_net(path)
        model = DVFOriginalModel(net, Board(meta["board_side"]), meta["max_length"], meta)
    else:
        meta = read_json(path.with_suffix(".json"), "DVF-Affine index (train it with pile-drake train dvf-affine)")
        nets = [load_dvf_net(path.parent / name)[0] for name in meta["bins"]]
        model = DVFAffineModel(nets, meta["push_lengths"], Board(meta["board_side"]), meta)
    if resolution is not None and model.resolution != resolution:
        raise ValueError(f"{kind} model {str(path)!r} is {model.resolution}x{model.resolution}, the loop {resolution}x{resolution}")
    if board is not None and abs(model.board.side - board.side) > 1e-9:
        raise ValueError(f"{kind} model {str(path)!r} was trained on a {model.board.side} m board, not {board.side} m")
    return model

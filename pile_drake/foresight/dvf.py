"""DVF-Original and DVF-Affine as foresight models, and their weight files.

- ``DVFOriginalModel``: one :class:`~pile_drake.foresight.dvf_nets.DVFNet` with the action
  appended to the latent. Scoring a grid encodes the image once and decodes every action
  in batches (skips broadcast), under ``torch.inference_mode``.
- ``DVFAffineModel``: one image-to-image network per push-length bin, applied in the push
  frame with the switched-linear model's operators: ``f(y, u) = y + S (net_i(T y) - T y)``
  (the same rim-aware residual blend, :mod:`~pile_drake.foresight.switched_linear.model`).

Weights are safetensors files with a JSON sidecar (:func:`save_dvf`, :func:`load_dvf_net`);
training them is :mod:`pile_drake.foresight.dvf_training`.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import numpy as np
import torch

from ..pile.actions import nearest_length_bin
from ..pile.board import Board
from ..task.lyapunov import ratio_values
from ..util.files import (
    atomic_path,
    atomic_write_json,
    format_file,
    format_path,
    read_json,
    sibling_path,
)
from .base import ForesightModel, describe_sidecar
from .dvf_nets import DVFNet, parameter_count
from .push_frame import push_frames

FORMAT = "pile_drake.dvf/1"


def encode_actions(actions, board: Board, max_length: float) -> np.ndarray:
    """(A, 5) network inputs: x / half, y / half, cos theta, sin theta, l / max length."""
    a = np.asarray(actions, dtype=float).reshape(-1, 4)
    return np.stack(
        [a[:, 0] / board.half, a[:, 1] / board.half, np.cos(a[:, 2]), np.sin(a[:, 2]), a[:, 3] / max_length], axis=1
    ).astype(np.float32)


def device() -> torch.device:
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


PRECISIONS = ("auto", "float32", "bfloat16")


def scoring_dtype(precision: str | None = None) -> torch.dtype:
    """The dtype control steps score in: ``precision`` (default ``$PILE_DRAKE_DVF_PRECISION``,
    else ``auto``). ``auto`` is bfloat16 where the CPU computes it natively (AVX512-BF16 /
    AMX: 2-3x faster here, V changes by ~1e-4 m) and float32 elsewhere. Prediction
    (``predict``, the evaluation tables) always runs in float32."""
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
    return contextlib.nullcontext() if dtype == torch.float32 else torch.autocast(dev.type, dtype=dtype)


class DVFOriginalModel(ForesightModel):
    name = "dvf-original"

    def __init__(
        self,
        net: DVFNet,
        board: Board = Board(),
        max_length: float = 0.2,
        metadata: dict | None = None,
        batch_size: int = 256,
        precision: str | None = None,
    ):
        super().__init__(net.resolution)
        self.net = net.eval()
        self.board = board
        self.max_length = float(max_length)
        self.metadata = dict(metadata or {})
        self.batch_size = batch_size
        self.dtype = scoring_dtype(precision)

    def predict(self, images, actions, pile_state=None):
        images, actions = self._broadcast(images, actions)
        dev = next(self.net.parameters()).device
        out = []
        with torch.inference_mode():
            for lo in range(0, len(actions), self.batch_size):
                x = torch.as_tensor(np.ascontiguousarray(images[lo : lo + self.batch_size]), device=dev)
                u = torch.as_tensor(
                    encode_actions(actions[lo : lo + self.batch_size], self.board, self.max_length), device=dev
                )
                out.append(self.net(x, u).cpu().numpy())
        return np.concatenate(out).astype(np.float32)

    def lyapunov_values(self, image, actions, lyapunov, pile_state=None):
        actions = np.asarray(actions, dtype=float).reshape(-1, 4)
        dev = next(self.net.parameters()).device
        d = torch.as_tensor(lyapunov.d, dtype=torch.float32, device=dev)
        num, den = [], []
        with torch.inference_mode():
            x = torch.as_tensor(np.asarray(image, np.float32)[None], device=dev)
            with scoring_context(self.dtype, dev):
                z, skips = self.net.encode(x)
            for lo in range(0, len(actions), self.batch_size):
                u = torch.as_tensor(
                    encode_actions(actions[lo : lo + self.batch_size], self.board, self.max_length), device=dev
                )
                with scoring_context(self.dtype, dev):  # the network only; the sums in float32
                    pred = self.net.decode(z.expand(len(u), -1, -1, -1), skips, u, x)
                pred = pred.float().flatten(1)
                num.append((pred @ d).cpu().numpy())
                den.append(pred.sum(1).cpu().numpy())
        return ratio_values(np.concatenate(num), np.concatenate(den))


def save_dvf(net: DVFNet, path, metadata: dict, half: bool = False) -> Path:
    """Weights as safetensors plus a JSON sidecar (architecture, training, test error);
    ``half`` stores them as float16 (half the size; loading casts them back)."""
    from safetensors.torch import save_file

    path = format_path(path, ".safetensors")
    dtype = torch.float16 if half else torch.float32
    with atomic_path(path) as tmp:
        save_file({k: v.detach().cpu().to(dtype).contiguous() for k, v in net.state_dict().items()}, str(tmp))
    meta = {
        **metadata,
        "format": FORMAT,
        "resolution": net.resolution,
        "action_dim": net.action_dim,
        "parameters": parameter_count(net),
        "stored_as": str(dtype).replace("torch.", ""),
    }
    atomic_write_json(sibling_path(path, ".safetensors", ".json"), meta)
    return path


def load_dvf_net(path, **arch) -> tuple[DVFNet, dict]:
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    path = format_file(path, ".safetensors", "DVF weights", "train them with pile-drake train")
    meta = read_json(sibling_path(path, ".safetensors", ".json"), "DVF metadata sidecar", FORMAT)
    net = DVFNet(meta["resolution"], meta["action_dim"], **arch)
    try:
        state = load_file(str(path))
        net.load_state_dict(state)
    except (SafetensorError, RuntimeError, OSError) as err:
        raise ValueError(
            f"DVF weights {str(path)!r} are truncated, corrupt or of another architecture: {err}"
        ) from None
    bad = [name for name, tensor in state.items() if not bool(torch.isfinite(tensor).all())]
    if bad:
        raise ValueError(
            f"DVF weights {str(path)!r} hold non-finite values (NaN or infinity) in {bad[0]}; retrain them"
        )
    # On the GPU where there is one (the control step's 7 s on 2 CPU cores is its network)
    return net.to(device()).eval(), meta


class DVFAffineModel(ForesightModel):
    """One image-to-image network per push-length bin, in the push frame:
    ``f(y, u) = y + S (net_i(T y) - T y)``, the switched-linear model's blend."""

    name = "dvf-affine"

    def __init__(
        self,
        nets: list[DVFNet],
        lengths,
        board: Board = Board(),
        metadata: dict | None = None,
        batch_size: int = 256,
        precision: str | None = None,
    ):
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
                    sel = idx[lo : lo + self.batch_size]
                    x = torch.as_tensor(Z[sel].reshape(-1, n, n).astype(np.float32), device=dev)
                    with scoring_context(dtype, dev):
                        y = self.nets[b](x)
                    out[sel] = y.float().flatten(1).cpu().numpy()
        return out

    def _bins(self, actions):
        return nearest_length_bin(np.asarray(actions)[:, 3], self.lengths)

    def predict(self, images, actions, pile_state=None):
        images, actions = self._broadcast(images, actions)
        n = self.resolution
        out = np.empty((len(actions), n, n), np.float32)
        bins = self._bins(actions)
        for i, (img, a) in enumerate(zip(images, actions)):
            Z, frames = self._warped(img, a[None])
            change = self._net_outputs(Z, bins[i : i + 1]) - Z
            out[i] = (img.ravel() + frames[0].splat @ change[0]).reshape(n, n)
        return out

    def lyapunov_values(self, image, actions, lyapunov, pile_state=None):
        actions = np.asarray(actions, dtype=float).reshape(-1, 4)
        Z, frames = self._warped(image, actions)
        change = self._net_outputs(Z, self._bins(actions), scoring=True) - Z
        y = np.asarray(image, dtype=float).ravel()
        d = lyapunov.d
        # V of y + S c is (d.y + (S^T d).c) / (1.y + (S^T 1).c): two dot products an action.
        num = np.array([d @ y + (f.splat.T @ d) @ c for f, c in zip(frames, change)])
        den = np.array([y.sum() + np.asarray(f.splat.sum(axis=0)).ravel() @ c for f, c in zip(frames, change)])
        return ratio_values(num, den)


def load_dvf_model(kind: str, path, resolution: int | None = None, board: Board | None = None):
    """A trained DVF-Original or DVF-Affine model from its files."""
    path = Path(path)
    if kind == "dvf-original":
        net, meta = load_dvf_net(path)
        model = DVFOriginalModel(net, Board(meta["board_side"]), meta["max_length"], meta)
    else:
        index = format_file(path, ".json", "DVF-Affine index", "train one with pile-drake train dvf-affine")
        meta = read_json(index, "DVF-Affine index")
        if meta.get("model") != "dvf-affine" or not isinstance(meta.get("bins"), list):
            raise ValueError(
                f"{str(path)!r} is not a DVF-Affine index (the .json pile-drake train dvf-affine writes beside "
                f"its networks): it is {describe_sidecar(meta)}"
            )
        nets = [load_dvf_net(path.parent / name)[0] for name in meta["bins"]]
        model = DVFAffineModel(nets, meta["push_lengths"], Board(meta["board_side"]), meta)
    if resolution is not None and model.resolution != resolution:
        raise ValueError(
            f"{kind} model {str(path)!r} is {model.resolution}x{model.resolution}, the loop {resolution}x{resolution}"
        )
    if board is not None and abs(model.board.side - board.side) > 1e-9:
        raise ValueError(f"{kind} model {str(path)!r} was trained on a {model.board.side} m board, not {board.side} m")
    return model

"""The switched-linear foresight model: one matrix per push-length bin, in the push frame.

For an action u in length bin i, with push-frame operators ``W`` (= T), ``W'`` (= T^-1)
and blend mask ``M = W' W 1`` (:mod:`pile_drake.foresight.push_frame`), two blends are offered:

- ``paper``: ``f(y, u) = M * (W' A_i W y) + (1 - M) * y``, the paper's formula;
- ``residual`` (the default): ``f(y, u) = y + S (A_i - I) W y``: the push-frame *change*
  is splatted back (``S``, mass-conserving, clamped at the rim) and added to the image.
  With ``A_i = I`` it returns ``y`` exactly, whereas the paper's blend replaces every
  masked pixel by its bilinear round trip ``W' W y``, a blur that alone costs more test
  error than predicting no change; and mass a push moves past the rim stays on the board,
  as the rim walls keep it (docs/decisions.md has the numbers). The matrices are fitted
  the same way for both blends.

Both are linear in the image ``y`` for a fixed action, so ``V`` of the prediction is a
ratio of two linear functionals of ``y``. With ``u_d = W'^T (d * M)``, ``u_1 = W'^T M``
for the paper's blend and ``u_d = S^T d``, ``u_1 = S^T 1`` for the residual one:

    paper:     g_u = W^T A_i^T u_d + d * (1 - M),     h_u = W^T A_i^T u_1 + (1 - M)
    residual:  g_u = d + W^T (A_i^T u_d - u_d),       h_u = 1 + W^T (A_i^T u_1 - u_1)

with ``d . f(y, u) = g_u . y`` and ``1 . f(y, u) = h_u . y``: the scores of a whole action
grid are ``(G y) / (H y)``, two matrix-vector products with ``G`` and ``H`` precomputed
once per (action grid, target set). That is :class:`CompiledScorer`;
:meth:`SwitchedLinearModel.predict` is the direct path.
"""

from __future__ import annotations

import hashlib
import zipfile
from collections import OrderedDict
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ...pile.actions import nearest_length_bin
from ...pile.board import Board, check_resolution
from ...task.lyapunov import ratio_values
from ...util.files import atomic_path, atomic_write_json, format_file, format_path, read_json, sibling_path
from ..base import ForesightModel
from ..push_frame import PushFrame, push_frames
from . import scorer_cache

try:  # scipy's own kernel of a CSR matrix times dense vectors, without building the matrix
    from scipy.sparse._sparsetools import csr_matvecs
except ImportError:  # a scipy that moved it: the public product, ~40 us a step slower
    csr_matvecs = None
try:  # the kernel that ``A.T @ v`` runs for a CSR matrix A
    from scipy.sparse._sparsetools import csc_matvec
except ImportError:  # a scipy that moved it: ``A.T @ v`` itself
    csc_matvec = None

FORMAT = "pile_drake.switched_linear/1"
BLENDS = ("residual", "paper")


def _transposed_times(matrix: sp.csr_matrix, vector) -> np.ndarray:
    """``matrix.T @ vector`` (float64) for a float64 CSR ``matrix``, by the kernel scipy runs
    for it, without building the transposed matrix: the same sums in the same order, and
    building 13,000 transposes was half of compiling the 3,240-action grid."""
    vector = np.ascontiguousarray(vector, dtype=np.float64)
    if csc_matvec is None or matrix.dtype != np.float64:
        return np.asarray(matrix.T @ vector)
    out = np.zeros(matrix.shape[1])
    csc_matvec(matrix.shape[1], matrix.shape[0], matrix.indptr, matrix.indices, matrix.data, vector, out)
    return out


class CompiledScorer:
    """``V(f(y, u))`` for every action of one grid and one Lyapunov function at once.

    ``weights`` holds ``G`` and ``H`` side by side, transposed (P x 2A: a pixel's row has
    its weight in every action's numerator, then in every denominator) and in float32: a
    control step reads only the rows of the image's carrot pixels (about a third of a
    pile's image), at half the bytes of float64. Scores agree with float64 to about 1e-6
    relative (``benchmarks/control_step.py`` measures it).

    ``updatable`` keeps each action's back-projected weights (``u_d``, ``u_1``), so that
    :meth:`update_rows` follows a change of some rows of one bin's matrix (online
    adaptation) at the cost of one product per action of that bin, not a recompile."""

    #: the version of the weights' layout and of the way they are computed: part of the
    #: key of a scorer kept on disk (:mod:`~pile_drake.foresight.switched_linear.scorer_cache`),
    #: so bump it with any change that changes a weight's bits
    VERSION = 1

    def __init__(self, model: SwitchedLinearModel, actions: np.ndarray, lyapunov, updatable: bool = False):
        actions = np.asarray(actions, dtype=float)
        d = lyapunov.d
        P = d.size
        A = len(actions)
        self.weights = np.empty((P, 2 * A), np.float32)
        bins = model.length_bin(actions[:, 3])
        # What update_rows needs: each action's operators and, per bin, its back-projections.
        # Otherwise one bin's operators at a time, let go after it: a 3,240-action grid's
        # are 260 MB at 32 x 32, ten times its weights.
        frames = model.push_frames(actions) if updatable else None
        self._frames, self._projections = frames, {}
        for b in np.unique(bins):
            idx = np.flatnonzero(bins == b)
            fs = [frames[i] for i in idx] if updatable else model.push_frames(actions[idx], keep=False)
            # Back-projected weights u_d and u_1 of every action in this bin, as columns;
            # then one dense product with A_b^T for the whole bin.
            if model.blend == "paper":
                Ud = np.column_stack([_transposed_times(f.inverse, d * f.mask) for f in fs])
                Um = np.column_stack([_transposed_times(f.inverse, f.mask) for f in fs])
            else:
                # S^T 1 as a product, not splat.sum(axis=0): the same sums in the same
                # order (scipy sums by that product), at a fraction of the cost
                ones = np.ones(P)
                Ud = np.column_stack([_transposed_times(f.splat, d) for f in fs])
                Um = np.column_stack([_transposed_times(f.splat, ones) for f in fs])
            At = model.matrices[b].T.astype(float).tocsr()
            Vd, Vm = At @ Ud, At @ Um
            G, H = np.empty((P, len(idx))), np.empty((P, len(idx)))
            for k, f in enumerate(fs):
                if model.blend == "paper":
                    G[:, k] = _transposed_times(f.forward, Vd[:, k]) + d * (1.0 - f.mask)
                    H[:, k] = _transposed_times(f.forward, Vm[:, k]) + (1.0 - f.mask)
                else:
                    G[:, k] = d + _transposed_times(f.forward, Vd[:, k] - Ud[:, k])
                    H[:, k] = 1.0 + _transposed_times(f.forward, Vm[:, k] - Um[:, k])
            self.weights[:, idx], self.weights[:, A + idx] = G, H
            if updatable:
                self._projections[int(b)] = (idx, Ud, Um)
            del fs  # before the next bin's are built
        self.count = A
        self.updatable = updatable

    @classmethod
    def from_weights(cls, weights: np.ndarray, count: int) -> CompiledScorer:
        """A scorer of ``count`` actions from weights compiled before (P x 2 count,
        float32); not updatable."""
        weights = np.ascontiguousarray(weights, dtype=np.float32)
        if weights.ndim != 2 or weights.shape[1] != 2 * count:
            raise ValueError(f"weights of {count} actions must be (P, {2 * count}), got {weights.shape}")
        scorer = cls.__new__(cls)
        scorer.weights, scorer.count, scorer.updatable = weights, int(count), False
        scorer._frames, scorer._projections = None, {}
        return scorer

    def update_rows(self, length_bin: int, rows: np.ndarray, delta) -> None:
        """Follow ``A_b[rows] += delta`` (``delta``: len(rows) x P) for bin ``b``: every
        action of the bin gains ``F^T delta^T u[rows]`` in its numerator and denominator
        weights (for both blends, the matrix enters only as ``F^T A^T u``)."""
        if not self.updatable:
            raise ValueError("this scorer was compiled without updatable=True")
        if int(length_bin) not in self._projections:
            return  # no action of this grid uses the bin
        idx, Ud, Um = self._projections[int(length_bin)]
        delta = sp.csr_matrix(delta)
        Dd, Dm = delta.T @ Ud[rows], delta.T @ Um[rows]
        A = self.count
        for k, i in enumerate(idx):
            Ft = self._frames[i].forward.T
            self.weights[:, i] += Ft @ Dd[:, k]
            self.weights[:, A + i] += Ft @ Dm[:, k]

    def scores(self, image) -> np.ndarray:
        """The Lyapunov value of every action's predicted image (A,)."""
        y = np.asarray(image, dtype=np.float32).ravel()
        if y.size != self.weights.shape[0]:
            raise ValueError(f"the image has {y.size} pixels, the scorer {self.weights.shape[0]}")
        carrots = np.flatnonzero(y)
        # The image as a one-row sparse matrix: scipy's product reads only the weights of
        # the carrot pixels, copies nothing, and runs on one thread (OpenBLAS's two
        # threads wait on each other when the other core is busy: 2.8 ms became 8 ms).
        # Called directly, the kernel skips building a sparse matrix per step (a sixth
        # of a step, benchmarks/control_step.py).
        if csr_matvecs is not None:
            out32 = np.zeros(self.weights.shape[1], np.float32)
            csr_matvecs(
                1,
                y.size,
                self.weights.shape[1],
                np.array([0, carrots.size], np.intp),
                carrots,
                y[carrots],
                self.weights.ravel(),
                out32,
            )
            out = out32.astype(float)
        else:
            row = sp.csr_array((y[carrots], carrots, np.array([0, carrots.size])), shape=(1, y.size))
            out = np.asarray(row @ self.weights, dtype=float).ravel()
        return ratio_values(out[: self.count], out[self.count :])


class SwitchedLinearModel(ForesightModel):
    """``matrices[i]`` (P x P, P = N^2, dense or scipy sparse) acts in the push frame on
    pushes of length ``lengths[i]``; an action uses the bin of its nearest length."""

    name = "linear"

    def __init__(
        self,
        matrices,
        lengths,
        board: Board = Board(),
        resolution: int | None = None,
        metadata: dict | None = None,
        blend: str = "residual",
    ):
        mats = [
            sp.csr_matrix(m, dtype=np.float32)
            for m in (matrices if isinstance(matrices, (list, tuple)) else np.asarray(matrices))
        ]
        if not mats or any(m.ndim != 2 or m.shape[0] != m.shape[1] or m.shape != mats[0].shape for m in mats):
            raise ValueError(f"matrices must be (bins, N^2, N^2), got {[m.shape for m in mats] or np.shape(matrices)}")
        n = int(round(np.sqrt(mats[0].shape[0])))
        if n * n != mats[0].shape[0]:
            raise ValueError(f"matrix size {mats[0].shape[0]} is not the square of an image side")
        if resolution is not None and check_resolution(resolution) != n:
            raise ValueError(f"matrices are for {n}x{n} images, not {resolution}x{resolution}")
        if len(lengths) != len(mats):
            raise ValueError(f"{len(mats)} matrices for {len(lengths)} push lengths")
        if blend not in BLENDS:
            raise ValueError(f"blend must be one of {', '.join(BLENDS)}, got {blend!r}")
        super().__init__(n)
        self.blend = blend
        # Kept sparse (CSR): NNLS kernels are local, so at N = 64 a bin holds ~1% of its
        # 16.8 million entries.
        self.matrices = mats
        self.lengths = np.asarray(lengths, dtype=float)
        self.board = board
        self.metadata = dict(metadata or {})
        self._scorers: OrderedDict = OrderedDict()
        # The model file's sha256 and the matrices read from it (set by load): a scorer
        # compiled from exactly those is kept on disk between runs.
        self._source: tuple[str, list] | None = None
        #: True once :class:`~pile_drake.foresight.switched_linear.adaptation.OnlineAdaptation` owns the
        #: model: its scorers then keep what :meth:`CompiledScorer.update_rows` needs
        self.adapting = False

    # -- structure -------------------------------------------------------------------
    def length_bin(self, lengths) -> np.ndarray:
        return nearest_length_bin(lengths, self.lengths)

    def push_frames(self, actions, keep: bool = True) -> list[PushFrame]:
        """Push-frame operators of every action, memoised per action grid (``keep``,
        :func:`~pile_drake.foresight.push_frame.push_frames`)."""
        return push_frames(actions, self.board, self.resolution, keep)

    def kernel(self, length_bin: int, row: int, col: int) -> np.ndarray:
        """The paper's kernel of push-frame pixel (row, col): A[i, j, :, :] as an image."""
        n = self.resolution
        return self.matrices[length_bin][row * n + col].toarray().reshape(n, n)

    # -- prediction ------------------------------------------------------------------
    def predict(self, images, actions, pile_state=None):
        images, actions = self._broadcast(images, actions)
        n = self.resolution
        out = np.empty((len(actions), n, n), np.float32)
        bins = self.length_bin(actions[:, 3])
        for i, (a, b) in enumerate(zip(actions, bins)):
            f = PushFrame(a, self.board, n)
            y = images[i].astype(float).ravel()
            z = f.forward @ y
            if self.blend == "paper":
                pred = f.mask * (f.inverse @ (self.matrices[b] @ z)) + (1.0 - f.mask) * y
            else:
                pred = y + f.splat @ (self.matrices[b] @ z - z)
            out[i] = pred.reshape(n, n)
        return out

    def compile(self, actions, lyapunov) -> CompiledScorer:
        """The compiled scorer for this grid and Lyapunov function (cached in memory and,
        for a model loaded from a file, on disk:
        :mod:`~pile_drake.foresight.switched_linear.scorer_cache`; updatable when the model
        adapts online, :mod:`pile_drake.foresight.switched_linear.adaptation`)."""
        actions = np.ascontiguousarray(actions, dtype=float)
        key = (
            hashlib.sha1(actions.tobytes()).hexdigest(),
            hashlib.sha1(np.ascontiguousarray(lyapunov.d).tobytes()).hexdigest(),
        )
        if key not in self._scorers:
            self._scorers[key] = self._compiled(actions, lyapunov)
            while len(self._scorers) > 4:
                self._scorers.popitem(last=False)
        return self._scorers[key]

    def _compiled(self, actions: np.ndarray, lyapunov) -> CompiledScorer:
        """A new scorer; for the unchanged matrices of a model file, loaded from the
        scorer cache when it holds one and stored there when not. A model fitted in
        memory or adapting online compiles as before."""
        if self.adapting or self._source is None or self._source[1] is not self.matrices:
            return CompiledScorer(self, actions, lyapunov, updatable=self.adapting)
        key = scorer_cache.scorer_key(self._source[0], self.blend, actions, lyapunov.d, CompiledScorer.VERSION)
        weights = scorer_cache.load_weights(key, (lyapunov.d.size, 2 * len(actions)))
        if weights is not None:
            return CompiledScorer.from_weights(weights, len(actions))
        scorer = CompiledScorer(self, actions, lyapunov)
        scorer_cache.store_weights(key, scorer.weights)
        return scorer

    def prepare(self, actions, lyapunov) -> None:
        self.compile(actions, lyapunov)

    def lyapunov_values(self, image, actions, lyapunov, pile_state=None):
        if lyapunov.resolution != self.resolution:
            raise ValueError(f"model is {self.resolution}x{self.resolution}, Lyapunov function {lyapunov.resolution}")
        return self.compile(actions, lyapunov).scores(image)

    # -- files -----------------------------------------------------------------------
    def save(self, path) -> tuple[Path, Path]:
        """Write ``path`` (.npz, no pickles) and its metadata sidecar ``path`` .json.
        Each bin is stored sparse (CSR) when that is smaller than dense."""
        path = format_path(path, ".npz")
        arrays = {"lengths": self.lengths, "board_side": np.array(self.board.side)}
        storage = []
        for b, S in enumerate(self.matrices):
            dense_bytes = S.shape[0] * S.shape[1] * 4
            if S.data.nbytes + S.indices.nbytes + S.indptr.nbytes < dense_bytes:
                arrays[f"A{b}_data"], arrays[f"A{b}_indices"], arrays[f"A{b}_indptr"] = (
                    S.data,
                    S.indices.astype(np.int32),
                    S.indptr.astype(np.int64),
                )
                storage.append("csr")
            else:
                arrays[f"A{b}"] = S.toarray()
                storage.append("dense")
        with atomic_path(path, suffix=".npz") as tmp:
            np.savez_compressed(tmp, **arrays)
        meta = {
            **self.metadata,
            "format": FORMAT,
            "model": "switched-linear",
            "resolution": self.resolution,
            "board_side": self.board.side,
            "push_lengths": [float(v) for v in self.lengths],
            "blend": self.blend,
            "storage": storage,
            "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
        }
        sidecar = atomic_write_json(sibling_path(path, ".npz", ".json"), meta)
        return path, sidecar

    @staticmethod
    def load(
        path, resolution: int | None = None, board: Board | None = None, blend: str | None = None
    ) -> SwitchedLinearModel:
        """Load a model; a missing, truncated or corrupt file, or one of another
        resolution or board size than asked for, raises with the reason. ``blend``
        overrides the blend recorded in the metadata."""
        path = format_file(path, ".npz", "switched-linear model")
        sidecar = sibling_path(path, ".npz", ".json")
        meta = read_json(sidecar, "metadata sidecar of the model", FORMAT)
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        if digest != meta.get("sha256"):
            raise ValueError(f"model file {str(path)!r} is truncated or corrupt (checksum does not match its sidecar)")
        try:
            with np.load(path, allow_pickle=False) as z:
                lengths = z["lengths"]
                side = float(z["board_side"])
                n = int(meta["resolution"])
                mats = []
                for b, kind in enumerate(meta["storage"]):
                    if kind == "csr":
                        mats.append(
                            sp.csr_matrix(
                                (z[f"A{b}_data"], z[f"A{b}_indices"], z[f"A{b}_indptr"]), shape=(n * n, n * n)
                            )
                        )
                    else:
                        mats.append(z[f"A{b}"])
        except (zipfile.BadZipFile, KeyError, ValueError, OSError) as err:
            raise ValueError(f"model file {str(path)!r} is truncated or corrupt: {err}") from None
        if resolution is not None and n != resolution:
            raise ValueError(f"model {str(path)!r} is for {n}x{n} images, but the loop uses {resolution}x{resolution}")
        if board is not None and abs(side - board.side) > 1e-9:
            raise ValueError(f"model {str(path)!r} was trained on a {side} m board, but the board is {board.side} m")
        # a valid checksum says the file is whole, not that its numbers mean anything
        for b, A in enumerate(mats):
            values = A.data if sp.issparse(A) else np.asarray(A)
            if not np.all(np.isfinite(values)):
                raise ValueError(
                    f"model file {str(path)!r} holds non-finite weights (NaN or infinity) in length bin {b}; "
                    f"refit it (pile-drake fit)"
                )
        if not (np.all(np.isfinite(lengths)) and np.isfinite(side)):
            raise ValueError(f"model file {str(path)!r} holds a non-finite push length or board side")
        model = SwitchedLinearModel(
            mats, lengths, Board(side), n, metadata=meta, blend=blend or meta.get("blend", "residual")
        )
        model._source = (digest, model.matrices)
        return model

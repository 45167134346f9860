"""The push-frame transform T of the switched-linear model, as sparse linear operators.

For an action u = (x, y, theta, l) the push frame has its origin at the centre of the push
rectangle, ``c = (x, y) + l/2 (cos theta, sin theta)``, and its x axis along the push. The
push-frame image samples the board image at ``p = c + R(theta) q`` for every pixel centre
``q`` of an N x N grid of the same pixel size, centred on the board origin: after T every
push of one length is the same push, in the middle of the image, towards +x (+column).

Sampling is bilinear with zero padding, so ``T(I) = W vec(I)`` for a sparse matrix ``W``
with at most four entries per row; ``T^-1`` is the same construction the other way, and
the blend mask of the paper is ``M = T^-1(T(1))``. Everything the switched-linear model
does to an image is then a product of sparse and dense matrices: linear in the image.

:attr:`PushFrame.splat` (:func:`bilinear_splat`) is the mass-conserving way back: each push-frame pixel *sends*
its value to the board pixels around ``c + R q`` (bilinear splatting), and a position past
the rim is clamped onto the edge pixels, because the rim walls keep carrots on the board.
Sampling back instead (``T^-1``) drops whatever a prediction moves past the rim, and a
model would then look as if it could push carrots off the board to lower ``V``.
"""

from __future__ import annotations

import functools
import hashlib
from collections import OrderedDict

import numpy as np
import scipy.sparse as sp

from ..pile.board import Board, check_resolution


def push_frame_origin(action) -> tuple[np.ndarray, float]:
    """Centre ``c`` (m, in B) of the push rectangle and the push heading."""
    x, y, theta, length = (float(v) for v in action)
    return np.array([x, y]) + 0.5 * length * np.array([np.cos(theta), np.sin(theta)]), theta


def _bilinear_weights(colrow: np.ndarray, n: int):
    """The four (row, col, weight) neighbours of continuous pixel coordinates."""
    u = colrow[:, 0] - 0.5
    v = colrow[:, 1] - 0.5
    c0 = np.floor(u).astype(np.int64)
    r0 = np.floor(v).astype(np.int64)
    fu, fv = u - c0, v - r0
    for dr, dc, w in ((0, 0, (1 - fu) * (1 - fv)), (0, 1, fu * (1 - fv)), (1, 0, (1 - fu) * fv), (1, 1, fu * fv)):
        yield r0 + dr, c0 + dc, w


def bilinear_splat(colrow: np.ndarray, n: int) -> sp.csr_matrix:
    """The mass-conserving splat of points at continuous pixel coordinates ``colrow``
    (P, 2) onto an N x N image, as a sparse (N^2, P) matrix: each point spreads weight 1
    bilinearly around its position, clamped onto the board (a point past the rim lands
    on the edge pixels, as the rim walls keep carrots on the board)."""
    colrow = np.asarray(colrow, dtype=float)
    (points_to_pixels,) = _blocks(*_splat_entries(colrow, n), len(colrow), n * n)
    return points_to_pixels.T.tocsr()


def _bilinear(colrow: np.ndarray, n: int) -> sp.csr_matrix:
    """Rows: output pixels; columns: source pixels; bilinear weights at continuous pixel
    coordinates ``colrow`` (P, 2) (pixel (r, c) has its centre at (c + 0.5, r + 0.5))."""
    colrow = np.asarray(colrow, dtype=float)
    (matrix,) = _blocks(*_sampling_entries(colrow, n), len(colrow), n * n)
    return matrix


# The operators are built from their entries straight into CSR arrays, for many actions
# at once: scipy's COO conversion and numpy's per-call overhead on 1,024-pixel arrays were
# most of the cost of a grid's 3,240 operators (4.6 s of plan's 5 s compile). A point's
# four neighbours come in increasing pixel order and none twice (a clamped neighbour past
# the edge has weight 0), so these are the arrays scipy's conversion made, bit for bit.


def _sampling_entries(colrow: np.ndarray, n: int):
    """Bilinear sampling of an N x N image at ``colrow`` (M, 2), zero outside: each
    point's (M, 4) neighbour pixels, weights, and which of them are kept."""
    cols, vals, keep = [], [], []
    for rr, cc, w in _bilinear_weights(colrow, n):
        keep.append((rr >= 0) & (rr < n) & (cc >= 0) & (cc < n) & (w > 0))
        cols.append(rr * n + cc)
        vals.append(w)
    return np.stack(cols, axis=1), np.stack(vals, axis=1), np.stack(keep, axis=1)


def _splat_entries(colrow: np.ndarray, n: int):
    """The same for splatting points at ``colrow`` (M, 2), clamped onto the board."""
    cols, vals, keep = [], [], []
    for rr, cc, w in _bilinear_weights(np.clip(colrow, 0.5, n - 0.5), n):
        keep.append(w > 0)
        cols.append(np.clip(rr, 0, n - 1) * n + np.clip(cc, 0, n - 1))
        vals.append(w)
    return np.stack(cols, axis=1), np.stack(vals, axis=1), np.stack(keep, axis=1)


def _blocks(cols, vals, keep, rows: int, width: int) -> list[sp.csr_matrix]:
    """Consecutive blocks of ``rows`` points as (rows, width) CSR matrices (one row per
    point), from each point's neighbour entries (M, 4); the blocks share the arrays."""
    data, indices = vals[keep], cols[keep].astype(np.int32)
    ends = np.zeros(len(keep) + 1, np.int64)
    np.cumsum(keep.sum(axis=1), out=ends[1:])
    blocks = []
    for start in range(0, len(keep), rows):
        lo, hi = ends[start], ends[start + rows]
        indptr = (ends[start : start + rows + 1] - lo).astype(np.int32)
        blocks.append(sp.csr_matrix((data[lo:hi], indices[lo:hi], indptr), shape=(rows, width)))
    return blocks


class PushFrame:
    """T, T^-1 and M for one action at one resolution. T^-1 and M are built when first
    read: only the paper's blend uses them, and they were a third of the cost of the
    operators of a grid."""

    def __init__(self, action, board: Board, resolution: int):
        (frame,) = _frames(np.asarray(action, dtype=float).reshape(1, 4), board, check_resolution(resolution))
        self.__dict__.update(frame.__dict__)

    @classmethod
    def _of(cls, n: int, forward: sp.csr_matrix, splat: sp.csr_matrix, back: np.ndarray) -> PushFrame:
        frame = cls.__new__(cls)
        frame.n, frame.forward, frame.splat, frame._back = n, forward, splat, back
        return frame

    @functools.cached_property
    def inverse(self) -> sp.csr_matrix:
        """T^-1: board pixel p samples the push-frame image at R^T (p - c)."""
        return _bilinear(self._back, self.n)

    @functools.cached_property
    def mask(self) -> np.ndarray:
        """The paper's blend mask ``M = T^-1 T 1`` (N^2,)."""
        return self.inverse @ (self.forward @ np.ones(self.n * self.n))

    def to_push_frame(self, image: np.ndarray) -> np.ndarray:
        return (self.forward @ np.asarray(image, dtype=float).ravel()).reshape(self.n, self.n)

    def from_push_frame(self, image: np.ndarray) -> np.ndarray:
        return (self.inverse @ np.asarray(image, dtype=float).ravel()).reshape(self.n, self.n)


def _frames(actions: np.ndarray, board: Board, n: int) -> list[PushFrame]:
    """The operators of every action of ``actions`` (A, 4), built together."""
    x, y = board.pixel_centers(n)
    grid = np.stack([x.ravel(), y.ravel()], axis=1)
    samples, back = np.empty((len(actions), n * n, 2)), np.empty((len(actions), n * n, 2))
    for k, action in enumerate(actions):
        c, theta = push_frame_origin(action)
        R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
        samples[k] = grid @ R.T + c  # T: push-frame pixel q samples the board image at c + R q
        back[k] = (grid - c) @ R  # T^-1: board pixel p samples the push-frame image at R^T (p - c)
    sources = board.to_pixel(samples, n).reshape(-1, 2)
    forward = _blocks(*_sampling_entries(sources, n), n * n, n * n)
    # The way back for mass: push-frame pixel q splats onto the board around c + R q.
    splat = _blocks(*_splat_entries(sources, n), n * n, n * n)
    back = board.to_pixel(back, n)
    return [PushFrame._of(n, f, s.T.tocsr(), b) for f, s, b in zip(forward, splat, back)]


def push_frame_batch(images: np.ndarray, actions: np.ndarray, board: Board) -> np.ndarray:
    """T(I) for aligned batches of images (B, N, N) and actions (B, 4)."""
    images = np.asarray(images, dtype=float)
    n = images.shape[-1]
    out = np.empty((len(images), n * n))
    for i, (img, a) in enumerate(zip(images, np.asarray(actions, dtype=float))):
        out[i] = PushFrame(a, board, n).forward @ img.ravel()
    return out


#: actions whose operators are built at once (their temporaries: ~40 MB at 32 x 32)
_CHUNK = 128
_FRAMES: OrderedDict = OrderedDict()


def push_frames(actions, board: Board, resolution: int, keep: bool = True) -> list[PushFrame]:
    """Operators of every action of a grid, memoised for the last few grids (a pure
    function of its arguments, so the memo is safe to share between models). With
    ``keep=False`` operators not memoised already are built and not kept: one pass over
    a grid need not hold them after (about 85 kB an action at 32 x 32)."""
    actions = np.ascontiguousarray(actions, dtype=float).reshape(-1, 4)
    key = (hashlib.sha1(actions.tobytes()).hexdigest(), board.side, int(resolution))
    if key in _FRAMES:
        return _FRAMES[key]
    n = check_resolution(resolution)
    frames = [f for lo in range(0, len(actions), _CHUNK) for f in _frames(actions[lo : lo + _CHUNK], board, n)]
    if keep:
        _FRAMES[key] = frames
        while len(_FRAMES) > 4:
            _FRAMES.popitem(last=False)
    return frames

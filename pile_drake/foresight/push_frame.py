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
    clamped = np.clip(colrow, 0.5, n - 0.5)
    src = np.arange(len(colrow))
    rows, cols, vals = [], [], []
    for rr, cc, w in _bilinear_weights(clamped, n):
        ok = w > 0
        rows.append(np.clip(rr[ok], 0, n - 1) * n + np.clip(cc[ok], 0, n - 1))
        cols.append(src[ok])
        vals.append(w[ok])
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n * n, len(colrow))
    )


def _bilinear(colrow: np.ndarray, n: int) -> sp.csr_matrix:
    """Rows: output pixels; columns: source pixels; bilinear weights at continuous pixel
    coordinates ``colrow`` (P, 2) (pixel (r, c) has its centre at (c + 0.5, r + 0.5))."""
    rows, cols, vals = [], [], []
    out = np.arange(len(colrow))
    for rr, cc, w in _bilinear_weights(colrow, n):
        ok = (rr >= 0) & (rr < n) & (cc >= 0) & (cc < n) & (w > 0)
        rows.append(out[ok])
        cols.append(rr[ok] * n + cc[ok])
        vals.append(w[ok])
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(len(colrow), n * n)
    )


class PushFrame:
    """T, T^-1 and M for one action at one resolution."""

    def __init__(self, action, board: Board, resolution: int):
        n = check_resolution(resolution)
        self.n = n
        c, theta = push_frame_origin(action)
        R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
        x, y = board.pixel_centers(n)
        grid = np.stack([x.ravel(), y.ravel()], axis=1)
        # T: push-frame pixel q samples the board image at c + R q.
        sources = board.to_pixel(grid @ R.T + c, n)
        self.forward = _bilinear(sources, n)
        # The way back for mass: push-frame pixel q splats onto the board around c + R q.
        self.splat = bilinear_splat(sources, n)
        # T^-1: board pixel p samples the push-frame image at R^T (p - c).
        self.inverse = _bilinear(board.to_pixel((grid - c) @ R, n), n)
        ones = np.ones(n * n)
        self.mask = self.inverse @ (self.forward @ ones)

    def to_push_frame(self, image: np.ndarray) -> np.ndarray:
        return (self.forward @ np.asarray(image, dtype=float).ravel()).reshape(self.n, self.n)

    def from_push_frame(self, image: np.ndarray) -> np.ndarray:
        return (self.inverse @ np.asarray(image, dtype=float).ravel()).reshape(self.n, self.n)


def push_frame_batch(images: np.ndarray, actions: np.ndarray, board: Board) -> np.ndarray:
    """T(I) for aligned batches of images (B, N, N) and actions (B, 4)."""
    images = np.asarray(images, dtype=float)
    n = images.shape[-1]
    out = np.empty((len(images), n * n))
    for i, (img, a) in enumerate(zip(images, np.asarray(actions, dtype=float))):
        out[i] = PushFrame(a, board, n).forward @ img.ravel()
    return out


_FRAMES: OrderedDict = OrderedDict()


def push_frames(actions, board: Board, resolution: int) -> list[PushFrame]:
    """Operators of every action of a grid, memoised for the last few grids (a pure
    function of its arguments, so the memo is safe to share between models)."""
    actions = np.ascontiguousarray(actions, dtype=float).reshape(-1, 4)
    key = (hashlib.sha1(actions.tobytes()).hexdigest(), board.side, int(resolution))
    if key not in _FRAMES:
        _FRAMES[key] = [PushFrame(a, board, resolution) for a in actions]
        while len(_FRAMES) > 4:
            _FRAMES.popitem(last=False)
    return _FRAMES[key]

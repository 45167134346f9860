import cv2
import numpy as np
import pytest
import scipy.sparse as sp

from pile_drake.foresight import push_frame
from pile_drake.foresight.push_frame import PushFrame, bilinear_splat, push_frame_origin, push_frames
from pile_drake.pile.actions import ActionGridSpec
from pile_drake.pile.board import Board

BOARD = Board(0.5)
N = 32


def smooth_blob(n=N, cx=0.0, cy=0.0, sigma=0.04):
    x, y = BOARD.pixel_centers(n)
    return np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * sigma**2))


def test_push_frame_puts_the_push_in_the_middle_heading_plus_x():
    # A blob at the push rectangle's centre lands on the image centre.
    action = [0.1, -0.05, np.pi / 2, 0.1]
    c, _ = push_frame_origin(action)
    assert np.allclose(c, [0.1, 0.0])
    img = smooth_blob(cx=c[0], cy=c[1], sigma=0.02)
    z = PushFrame(action, BOARD, N).to_push_frame(img)
    r, col = np.unravel_index(np.argmax(z), z.shape)
    assert abs(r - 15.5) <= 1 and abs(col - 15.5) <= 1
    # A blob ahead of the push (+y in B for theta = pi/2) appears at +column.
    ahead = smooth_blob(cx=c[0], cy=c[1] + 0.1, sigma=0.02)
    z = PushFrame(action, BOARD, N).to_push_frame(ahead)
    r, col = np.unravel_index(np.argmax(z), z.shape)
    assert abs(r - 15.5) <= 1 and col >= 21


def test_round_trip_away_from_the_border():
    action = [0.03, 0.02, 0.7, 0.08]
    f = PushFrame(action, BOARD, N)
    img = smooth_blob(cx=0.04, cy=0.03, sigma=0.06)
    back = f.from_push_frame(f.to_push_frame(img))
    interior = f.mask.reshape(N, N) > 0.999
    assert interior.sum() > 400
    assert np.max(np.abs(back - img)[interior]) < 0.05  # bilinear twice: a small blur


def test_mass_is_conserved_by_a_rotation_about_the_centre():
    f = PushFrame([0.0, 0.0, 1.1, 1e-9], BOARD, N)  # rectangle centre at the board centre
    img = smooth_blob(sigma=0.05)
    assert f.to_push_frame(img).sum() == pytest.approx(img.sum(), rel=2e-3)


def test_agrees_with_cv2_warp_affine():
    action = [-0.06, 0.04, 0.9, 0.12]
    f = PushFrame(action, BOARD, N)
    img = smooth_blob(cx=-0.02, cy=0.05, sigma=0.05).astype(np.float32)
    # The same map in cv2's index coordinates (pixel centres at integers), found from
    # three push-frame pixel centres and where the operator samples them.
    c, theta = push_frame_origin(action)
    R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    q_idx = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])
    q_board = BOARD.to_board(q_idx + 0.5, N)
    p_idx = BOARD.to_pixel(q_board @ R.T + c, N) - 0.5
    M = cv2.getAffineTransform(q_idx.astype(np.float32), p_idx.astype(np.float32))
    ref = cv2.warpAffine(
        img, M, (N, N), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_CONSTANT, borderValue=0
    )
    ours = f.to_push_frame(img)
    assert np.max(np.abs(ours - ref)) < 0.02  # cv2 quantises its weights to 1/32


def test_operators_are_sparse_and_mask_is_one_inside():
    f = PushFrame([0.0, 0.0, 0.3, 0.1], BOARD, N)
    assert f.forward.nnz <= 4 * N * N and f.inverse.nnz <= 4 * N * N
    assert f.mask.max() <= 1 + 1e-9 and np.isclose(f.mask.reshape(N, N)[16, 16], 1.0)


def coo_bilinear(colrow, n, splat):
    """The operators as they were first built: every kept neighbour entry through scipy's
    COO conversion (which sorts and sums duplicates), the reference for the direct CSR."""
    if splat:
        colrow = np.clip(colrow, 0.5, n - 0.5)
    u, v = colrow[:, 0] - 0.5, colrow[:, 1] - 0.5
    c0, r0 = np.floor(u).astype(int), np.floor(v).astype(int)
    fu, fv = u - c0, v - r0
    points, pixels, vals = [], [], []
    for dr, dc, w in ((0, 0, (1 - fu) * (1 - fv)), (0, 1, fu * (1 - fv)), (1, 0, (1 - fu) * fv), (1, 1, fu * fv)):
        rr, cc = r0 + dr, c0 + dc
        ok = w > 0 if splat else (w > 0) & (rr >= 0) & (rr < n) & (cc >= 0) & (cc < n)
        points.append(np.flatnonzero(ok))
        pixels.append(np.clip(rr[ok], 0, n - 1) * n + np.clip(cc[ok], 0, n - 1))
        vals.append(w[ok])
    points, pixels, vals = np.concatenate(points), np.concatenate(pixels), np.concatenate(vals)
    if splat:
        return sp.csr_matrix((vals, (pixels, points)), shape=(n * n, len(colrow)))
    return sp.csr_matrix((vals, (points, pixels)), shape=(len(colrow), n * n))


def same_arrays(a, b):
    return all(
        x.dtype == y.dtype and np.array_equal(x, y)
        for x, y in ((a.data, b.data), (a.indices, b.indices), (a.indptr, b.indptr))
    )


def test_a_grid_built_at_once_has_the_operators_of_its_actions_bit_for_bit():
    """push_frames builds many actions' operators together, straight into CSR arrays:
    they are those of each action alone, and those scipy's COO conversion makes."""
    rng = np.random.default_rng(4)
    grid = ActionGridSpec(positions=5, headings=6, lengths=[0.02, 0.1, 0.3]).build(BOARD)  # 450 > one chunk
    odd = np.column_stack([rng.uniform(-0.4, 0.4, (40, 2)), rng.uniform(-7, 7, 40), rng.uniform(0.001, 0.6, 40)])
    on_pixel_edges = np.array([[0.0, 0.0, 0.0, 0.04], [0.25, 0.25, 0.0, 0.2], [-0.25, -0.25, np.pi / 2, 0.0]])
    actions = np.vstack([grid, odd, on_pixel_edges])
    assert len(actions) > push_frame._CHUNK
    frames = push_frames(actions, BOARD, N)
    x, y = BOARD.pixel_centers(N)
    centres = np.stack([x.ravel(), y.ravel()], axis=1)
    for k in rng.choice(len(actions), 60, replace=False).tolist() + list(range(len(actions) - 3, len(actions))):
        alone, frame = PushFrame(actions[k], BOARD, N), frames[k]
        for name in ("forward", "splat", "inverse"):
            assert same_arrays(getattr(frame, name), getattr(alone, name)), (name, actions[k])
        np.testing.assert_array_equal(frame.mask, alone.mask)
        c, theta = push_frame_origin(actions[k])
        R = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
        sources = BOARD.to_pixel(centres @ R.T + c, N)
        assert same_arrays(frame.forward, coo_bilinear(sources, N, splat=False))
        assert same_arrays(frame.splat, coo_bilinear(sources, N, splat=True))
        assert same_arrays(frame.inverse, coo_bilinear(BOARD.to_pixel((centres - c) @ R, N), N, splat=False))
    points = rng.uniform(-3, N + 3, (500, 2))  # past the rim too: clamped
    assert same_arrays(bilinear_splat(points, N), coo_bilinear(points, N, splat=True))


def test_operators_built_without_keeping_are_not_memoised(monkeypatch):
    monkeypatch.setattr(push_frame, "_FRAMES", type(push_frame._FRAMES)())
    actions = ActionGridSpec(positions=2, headings=2, lengths=[0.1]).build(BOARD)
    once = push_frames(actions, BOARD, N, keep=False)
    assert len(once) == len(actions) and len(push_frame._FRAMES) == 0
    kept = push_frames(actions, BOARD, N)
    assert len(push_frame._FRAMES) == 1 and kept is not once
    assert push_frames(actions, BOARD, N, keep=False) is kept  # memoised already: no second build

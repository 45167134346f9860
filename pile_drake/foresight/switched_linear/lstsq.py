"""Least-squares fits of a transition matrix: min_A ||Y - X A^T||_F over four families.

Samples are rows: ``X`` (M, P) images before, ``Y`` (M, P) images after, so that the
paper's ``Y_{k+1} = A Y_k`` reads ``Y = X A^T`` here and row ``i`` of ``A`` predicts pixel
``i``. The families (the paper's Section 3.1.2):

- ``ols``: unconstrained, minimum-norm solution (``numpy.linalg.lstsq``);
- ``nnls``: ``A >= 0``; rows decouple, each solved exactly by scipy's active-set NNLS,
  rows spread over worker processes;
- ``rowsum``: ``A >= 0``, every row sums to 1; rows decouple too;
- ``colsum``: ``A >= 0``, every column sums to 1 (a Markov matrix: mass is conserved).
  Columns do not decouple in the objective, which is why the paper left it to ADMM.

``rowsum`` and ``colsum`` are solved by one accelerated projected-gradient method (FISTA
with adaptive restart) on the Gram form ``f(A) = 1/2 tr(A Q A^T) - tr(A B^T)``,
``Q = X^T X``, ``B = Y^T X``: each iteration is one P x P x P product plus a projection that
*does* decouple (onto a simplex per row, or per column), so all P^2 unknowns move at once.
Optimality is measured by the KKT (natural) residual ``||A - proj(A - grad f(A))||``, which
is zero exactly at a solution; :func:`kkt_residual` computes it for every family.
"""

from __future__ import annotations

import logging

import numpy as np
from tqdm import tqdm

from ...util.executor import map_unordered

METHODS = ("ols", "nnls", "rowsum", "colsum")
log = logging.getLogger(__name__)


def project_simplex_rows(V: np.ndarray) -> np.ndarray:
    """Euclidean projection of every row of ``V`` onto {a >= 0, sum(a) = 1}."""
    V = np.asarray(V, dtype=float)
    U = -np.sort(-V, axis=1)
    css = np.cumsum(U, axis=1) - 1.0
    k = np.arange(1, V.shape[1] + 1)
    cond = U - css / k > 0
    rho = V.shape[1] - 1 - np.argmax(cond[:, ::-1], axis=1)
    tau = css[np.arange(len(V)), rho] / (rho + 1)
    return np.maximum(V - tau[:, None], 0.0)


PROJECTIONS = {
    "nnls": lambda A: np.maximum(A, 0.0),
    "rowsum": project_simplex_rows,
    "colsum": lambda A: project_simplex_rows(A.T).T,
}


def gram(X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    X = np.asarray(X, dtype=float)
    Y = np.asarray(Y, dtype=float)
    return X.T @ X, Y.T @ X


def kkt_residual(A: np.ndarray, X: np.ndarray, Y: np.ndarray, method: str) -> float:
    """Max-abs natural residual of the optimality conditions, relative to ``max|B|``:
    ``A - proj(A - grad)`` for the constrained families, the gradient itself for OLS."""
    Q, B = gram(X, Y)
    G = A @ Q - B
    scale = max(np.abs(B).max(), 1e-12)
    if method == "ols":
        # Minimum-norm OLS: the gradient vanishes on the row space of X.
        return float(np.abs(G).max() / scale)
    return float(np.abs(A - PROJECTIONS[method](A - G)).max() / scale)


def fit_ols(X, Y) -> np.ndarray:
    sol, *_ = np.linalg.lstsq(np.asarray(X, float), np.asarray(Y, float), rcond=None)
    return sol.T


def _nnls_rows(job):
    """NNLS of rows ``rows``, each over its own support (all columns when ``supports`` is
    None); returns the rows' non-zeros as (row, column, value) triplets."""
    X, Y, rows, maxiter, supports = job
    ri, ci, vals = [], [], []
    for k, i in enumerate(rows):
        if not np.any(Y[:, i]):
            continue  # never occupied after the push: the zero row is optimal
        cols = np.arange(X.shape[1]) if supports is None else supports[k]
        a = _nnls_row(X[:, cols], Y[:, i], maxiter or 10 * len(cols), i)
        nz = a > 0
        ri.append(np.full(int(nz.sum()), i))
        ci.append(cols[nz])
        vals.append(a[nz])

    def cat(parts, dtype):
        return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype)

    return cat(ri, np.int64), cat(ci, np.int64), cat(vals, float)


def _nnls_row(X, y, maxiter: int, row: int) -> np.ndarray:
    """scipy's active-set NNLS of one row; at its iteration cap, once more with ten times
    the cap (said in the log), then a ValueError naming the row rather than a traceback."""
    # Imported here, not with the module: the CLI's parser reads METHODS, and scipy.optimize
    # is a quarter of a second that every command but fit would pay.
    from scipy.optimize import nnls as scipy_nnls

    for cap in (maxiter, 10 * maxiter):
        try:
            return scipy_nnls(X, y, maxiter=cap)[0]
        except RuntimeError:  # scipy: "Maximum number of iterations reached."
            log.warning(
                "nnls: row %d stopped at the iteration cap (%d)%s",
                row,
                cap,
                "; retrying with ten times the cap" if cap == maxiter else "",
            )
    raise ValueError(
        f"nnls: row {row} did not converge in {10 * maxiter} iterations; the pairs are too few or too "
        "alike for this fit (collect more, or use a local support)"
    )


def fit_nnls(
    X,
    Y,
    workers: int = 1,
    progress: bool = False,
    maxiter: int | None = None,
    support=None,
    executor=None,
    sparse: bool = False,
):
    """Row-decomposed exact NNLS; a row whose pixel is never occupied after the push
    is all zero (its least-squares optimum under A >= 0).

    ``support(i)`` may restrict row ``i`` to the columns it returns (the kernels are local:
    :func:`push_frame_support`); the problem is then far smaller at high resolution.
    Rows go to ``executor`` (default: a local pool of ``workers``) in blocks. Returns a
    dense array, or a CSR matrix with ``sparse``."""
    import scipy.sparse as sp

    X = np.ascontiguousarray(X, dtype=float)
    Y = np.ascontiguousarray(Y, dtype=float)
    P = X.shape[1]
    n_workers = getattr(executor, "workers", workers) if executor is not None else workers
    blocks = np.array_split(np.arange(P), max(1, 8 * n_workers))
    jobs = [(X, Y, b, maxiter, None if support is None else [support(i) for i in b]) for b in blocks]
    triplets = []
    with tqdm(total=P, desc="nnls rows", unit="row", leave=False, disable=not progress) as bar:
        for job, result in map_unordered(_nnls_rows, jobs, workers, executor):
            triplets.append(result)
            bar.update(len(job[2]))
    r, c, v = (np.concatenate(parts) for parts in zip(*triplets))
    A = sp.csr_matrix((v, (r, c)), shape=(P, P))
    return A if sparse else A.toarray()


def push_frame_support(n: int, length_px: float, lateral_px: float, margin_px: int = 2):
    """Columns a push-frame pixel's kernel can draw from: mass arriving at (r, c) comes
    from at most the push length (plus ``margin_px``) behind it along +column and at most
    ``lateral_px`` (plus the margin) to either side. Returns ``support(i) -> columns``."""
    back = int(np.ceil(length_px)) + margin_px
    side = int(np.ceil(lateral_px)) + margin_px

    def support(i: int) -> np.ndarray:
        r, c = divmod(int(i), n)
        rows = np.arange(max(0, r - side), min(n, r + side + 1))
        cols = np.arange(max(0, c - back), min(n, c + margin_px + 1))
        return (rows[:, None] * n + cols[None, :]).ravel()

    return support


def fit_projected_gradient(
    X, Y, method: str, max_iter: int = 3000, tol: float = 1e-7, A0=None, progress: bool = False
) -> tuple[np.ndarray, dict]:
    """FISTA with adaptive (gradient) restart for ``nnls``, ``rowsum`` or ``colsum``.

    Stops when the relative KKT residual falls below ``tol`` or after ``max_iter``
    iterations; returns ``(A, info)`` with the iterations run and the final residual."""
    project = PROJECTIONS[method]
    Q, B = gram(X, Y)
    P = Q.shape[0]
    if len(X) < P:
        log.warning(
            "%s: %d pairs for %d unknowns per row: the fit is underdetermined, so FISTA converges slowly "
            "and may stop at its cap of %d iterations (more pairs, or a lower resolution, help)",
            method,
            len(X),
            P,
            max_iter,
        )
    L = float(np.linalg.eigvalsh(Q)[-1]) or 1.0
    scale = max(np.abs(B).max(), 1e-12)
    A = project(np.zeros((P, P)) if A0 is None else np.asarray(A0, dtype=float))
    Z, t = A.copy(), 1.0
    residual = np.inf
    bar = tqdm(total=max_iter, desc=f"{method} FISTA", unit="it", leave=False, disable=not progress)
    it = 0
    for it in range(1, max_iter + 1):
        G = Z @ Q - B
        A_new = project(Z - G / L)
        if it % 10 == 0 or it == max_iter:
            GA = A_new @ Q - B
            residual = float(np.abs(A_new - project(A_new - GA)).max() / scale)
            bar.update(10)
            bar.set_postfix(kkt=f"{residual:.1e}")
            if residual < tol:
                A = A_new
                break
        # Restart the momentum when it points uphill (O'Donoghue and Candes, 2015).
        if np.vdot(G, A_new - A) > 0:
            t = 1.0
        t_new = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
        Z = A_new + ((t - 1.0) / t_new) * (A_new - A)
        A, t = A_new, t_new
    bar.close()
    if not residual < tol:
        log.warning(
            "%s: stopped at the iteration cap (%d) with a KKT residual of %.1e, above the tolerance %.0e: "
            "the fit has not converged",
            method,
            max_iter,
            residual,
            tol,
        )
    return A, {"iterations": it, "kkt_residual": residual, "lipschitz": L, "converged": bool(residual < tol)}


def fit(X, Y, method: str, workers: int = 1, progress: bool = False, **kwargs) -> np.ndarray:
    """Fit ``A`` by one of :data:`METHODS` (``nnls`` takes ``support``, ``executor``,
    ``sparse``; see :func:`fit_nnls`)."""
    if method not in METHODS:
        raise ValueError(f"unknown least-squares method {method!r}; choose from {', '.join(METHODS)}")
    X = np.asarray(X, dtype=float)
    Y = np.asarray(Y, dtype=float)
    if X.shape != Y.shape or X.ndim != 2:
        raise ValueError(f"X and Y must be (samples, pixels) arrays of one shape, got {X.shape} and {Y.shape}")
    if method == "ols":
        return fit_ols(X, Y)
    if method == "nnls":
        return fit_nnls(X, Y, workers=workers, progress=progress, **kwargs)
    return fit_projected_gradient(X, Y, method, progress=progress, **kwargs)[0]

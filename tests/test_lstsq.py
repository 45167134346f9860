import numpy as np
import pytest
from pydrake.solvers import ClarabelSolver, MathematicalProgram

from pile_drake.foresight.switched_linear import lstsq


@pytest.fixture(scope="module")
def problem():
    """A small push-like problem: 60 samples of 12 non-negative 'pixels', mass moved by a
    column-stochastic matrix plus noise."""
    rng = np.random.default_rng(0)
    P, M = 12, 60
    A_true = np.abs(rng.normal(size=(P, P))) * (rng.uniform(size=(P, P)) < 0.3) + np.eye(P)
    A_true /= A_true.sum(axis=0, keepdims=True)
    X = rng.uniform(0, 1, (M, P)) * (rng.uniform(size=(M, P)) < 0.6)
    Y = X @ A_true.T + 0.01 * rng.normal(size=(M, P))
    return X, Y


def clarabel_reference(X, Y, method):
    """The same problem as one QP through Drake's Clarabel."""
    P = X.shape[1]
    prog = MathematicalProgram()
    a = prog.NewContinuousVariables(P, P, "A")
    Q, B = lstsq.gram(X, Y)
    for i in range(P):
        prog.AddQuadraticCost(Q, -B[i], a[i], is_convex=True)
    prog.AddBoundingBoxConstraint(0.0, np.inf, a.reshape(-1))
    if method == "rowsum":
        for i in range(P):
            prog.AddLinearEqualityConstraint(np.ones((1, P)), [1.0], a[i])
    if method == "colsum":
        for j in range(P):
            prog.AddLinearEqualityConstraint(np.ones((1, P)), [1.0], a[:, j])
    result = ClarabelSolver().Solve(prog)
    assert result.is_success()
    return result.GetSolution(a)


def objective(A, X, Y):
    return 0.5 * np.sum((Y - X @ A.T) ** 2)


def test_ols_matches_numpy(problem):
    X, Y = problem
    A = lstsq.fit(X, Y, "ols")
    assert lstsq.kkt_residual(A, X, Y, "ols") < 1e-10
    assert np.allclose(X @ A.T, X @ np.linalg.pinv(X) @ Y, atol=1e-8)


@pytest.mark.parametrize("method", ["nnls", "rowsum", "colsum"])
def test_constrained_fits_are_optimal(problem, method):
    X, Y = problem
    if method == "nnls":
        A = lstsq.fit(X, Y, method)
        A_pg, info = lstsq.fit_projected_gradient(X, Y, method, max_iter=20000, tol=1e-10)
        assert np.allclose(A, A_pg, atol=1e-5)
    else:
        A, info = lstsq.fit_projected_gradient(X, Y, method, max_iter=20000, tol=1e-10)
        assert info["kkt_residual"] < 1e-10
    assert A.min() >= 0
    if method == "rowsum":
        assert np.allclose(A.sum(axis=1), 1)
    if method == "colsum":
        assert np.allclose(A.sum(axis=0), 1)
    assert lstsq.kkt_residual(A, X, Y, method) < 1e-8
    ref = clarabel_reference(X, Y, method)
    assert objective(A, X, Y) <= objective(ref, X, Y) + 1e-6
    assert np.allclose(A, ref, atol=2e-4)


def test_simplex_projection():
    rng = np.random.default_rng(1)
    V = rng.normal(size=(50, 7)) * 3
    W = lstsq.project_simplex_rows(V)
    assert np.all(W >= 0) and np.allclose(W.sum(axis=1), 1)
    # projecting a point already on the simplex leaves it there; it is the nearest point
    assert np.allclose(lstsq.project_simplex_rows(W), W)
    for v, w in zip(V[:5], W[:5]):
        for _ in range(20):
            other = lstsq.project_simplex_rows(rng.uniform(0, 1, (1, 7)))[0]
            assert np.sum((v - w) ** 2) <= np.sum((v - other) ** 2) + 1e-12


def test_nnls_rows_in_parallel_match_serial(problem):
    X, Y = problem
    assert np.array_equal(lstsq.fit_nnls(X, Y, workers=1), lstsq.fit_nnls(X, Y, workers=2))


def test_bad_arguments(problem):
    X, Y = problem
    with pytest.raises(ValueError, match="unknown least-squares method 'ridge'"):
        lstsq.fit(X, Y, "ridge")
    with pytest.raises(ValueError, match="one shape"):
        lstsq.fit(X, Y[:, :5], "ols")


def test_a_fit_stopped_at_its_cap_says_so(caplog):
    rng = np.random.default_rng(3)
    X = rng.uniform(0, 1, (6, 16))  # fewer pairs than unknowns per row
    Y = X @ rng.uniform(0, 0.2, (16, 16))
    with caplog.at_level("WARNING"):
        _, info = lstsq.fit_projected_gradient(X, Y, "rowsum", max_iter=20, tol=1e-12)
    assert not info["converged"] and info["iterations"] == 20
    assert "underdetermined" in caplog.text and "stopped at the iteration cap (20)" in caplog.text


def test_an_nnls_row_at_its_cap_is_retried_then_named(caplog):
    rng = np.random.default_rng(0)
    A, b = rng.normal(size=(30, 20)), rng.normal(size=30)
    with caplog.at_level("WARNING"):
        x = lstsq._nnls_row(A, b, 2, 7)  # this row needs 13 iterations: 2 are too few, 20 enough
    assert np.all(x >= 0) and "row 7 stopped at the iteration cap (2)" in caplog.text
    X = rng.normal(size=(200, 60))
    with pytest.raises(ValueError, match="row 3 did not converge in 20 iterations"):
        lstsq._nnls_row(X, X @ rng.uniform(-1, 1, 60), 2, 3)  # needs 28

"""Online adaptation of the switched-linear model: every executed push is one more
push-frame pair, and the rows of the bin's matrix that the push touched learn from it.

For a push ``u`` in bin ``b`` with push-frame images ``z = W y`` before and ``z' = W y'``
after, row ``i`` of ``A_b`` predicts ``z'_i = a_i . z``. Each row keeps its sparsity (the
kernel's support, fixed by the fit) and is updated by recursive least squares with a
forgetting factor ``lam``, started from the fitted row (the prior) with covariance
``prior * I``, then projected onto ``a_i >= 0`` (the fit's constraint):

    k = P x / (lam + x^T P x),   a <- max(a + k (t - a . x), 0),   P <- (P - k x^T P) / lam

with ``x = z`` on the row's support and ``t = z'_i``. The rows updated are those the push
touched: where the pile changed in the push frame, or the model predicted a change.
The compiled scorers of the model follow the change (``CompiledScorer.update_rows``), at
one sparse product per action of the bin instead of a recompile.

The adapted model is a copy: the file's model is never changed, and a run that adapts
owns its copy (a Drake Context does not hold it: cloning a Context mid-run does not
clone what the model has learned).
"""

from __future__ import annotations

import copy

import numpy as np
import scipy.sparse as sp

from ..push_frame import PushFrame

#: a push-frame pixel counts as changed above this (a raster pixel holds 0..1 of carrot)
CHANGED = 1e-4
#: the forgetting factor and prior covariance of ``--adapt`` (the scenario's
#: ``adapt_forgetting``, ``adapt_prior``) and of ``OnlineAdaptation``; the report's
#: adaptation study runs with them
FORGETTING, PRIOR = 0.99, 0.1


class OnlineAdaptation:
    """A copy of ``model`` (a :class:`~pile_drake.foresight.switched_linear.model.SwitchedLinearModel`)
    that learns from the pushes it sees: call :meth:`observe` with each executed push.
    ``model`` is the adapted model to score and predict with. Each observed push first
    records how far the adapted model's prediction of it was from the image after it,
    and the loaded model's (``errors``, ``fixed_errors``: ``||f(I, u) - I'||_F``, the
    next push's prediction error before the model learns from it). ``reference``, any
    model with ``predict``, is scored on the same pushes and learns nothing
    (``reference_errors``): the report passes the same fit made on thousands of pairs of
    the pile itself, what adaptation could at best reach."""

    def __init__(self, model, forgetting: float = FORGETTING, prior: float = PRIOR, reference=None):
        if not 0.0 < forgetting <= 1.0:
            raise ValueError(f"forgetting factor must be in (0, 1], got {forgetting!r}")
        if not prior > 0.0:
            raise ValueError(f"prior covariance must be positive, got {prior!r}")
        self.fixed = model
        self.model = copy.copy(model)
        self.model.matrices = [sp.csr_matrix(m, dtype=np.float64, copy=True) for m in model.matrices]
        for m in self.model.matrices:
            m.sort_indices()
        self.model.metadata = {**model.metadata, "adapted_online": True}
        self.model._scorers = type(model._scorers)()  # compiled anew, updatable
        self.model.adapting = True
        self.forgetting, self.prior = float(forgetting), float(prior)
        self._covariances: dict[tuple[int, int], np.ndarray] = {}
        self.pushes_seen = 0
        self.rows_updated = 0
        self.errors: list[float] = []
        self.fixed_errors: list[float] = []
        self.reference = reference
        self.reference_errors: list[float] = []

    def observe(self, before, action, after) -> int:
        """Learn from one executed push (images before and after it, (N, N)). Returns
        the number of rows updated."""
        m = self.model
        n = m.resolution
        for name, img in (("before", before), ("after", after)):
            if np.shape(img) != (n, n) or not np.all(np.isfinite(img)):
                raise ValueError(
                    f"the image {name} the push must be a finite ({n}, {n}) array, got shape {np.shape(img)}"
                )
        action = np.asarray(action, dtype=float)
        if action.shape != (4,) or not np.all(np.isfinite(action)):
            raise ValueError(f"the push must be a finite (x, y, theta, length), got {action!r}")
        scored = [(m, self.errors), (self.fixed, self.fixed_errors)]
        if self.reference is not None:
            scored.append((self.reference, self.reference_errors))
        for model, errors in scored:
            errors.append(float(np.linalg.norm(model.predict(before, action[None])[0] - np.asarray(after, float))))
        b = int(m.length_bin(action[3:4])[0])
        frame = PushFrame(action, m.board, n)
        z = frame.forward @ np.asarray(before, dtype=float).ravel()
        target = frame.forward @ np.asarray(after, dtype=float).ravel()
        A = m.matrices[b]
        predicted = A @ z
        rows = np.flatnonzero((np.abs(target - z) > CHANGED) | (np.abs(predicted - z) > CHANGED))
        lam = self.forgetting
        changed_rows, deltas = [], []
        for i in rows:
            lo, hi = A.indptr[i], A.indptr[i + 1]
            if lo == hi:
                continue
            support = A.indices[lo:hi]
            x = z[support]
            if not np.any(x):
                continue
            a = A.data[lo:hi]
            P = self._covariances.get((b, int(i)))
            if P is None:
                P = self.prior * np.eye(hi - lo)
            Px = P @ x
            k = Px / (lam + x @ Px)
            new = np.maximum(a + k * (target[i] - a @ x), 0.0)
            self._covariances[(b, int(i))] = (P - np.outer(k, Px)) / lam
            change = new - a
            if np.any(change):
                changed_rows.append(i)
                deltas.append((support, change))
                A.data[lo:hi] = new
        if changed_rows:
            P_ = A.shape[1]
            delta = sp.csr_matrix(
                (
                    np.concatenate([c for _, c in deltas]),
                    np.concatenate([s for s, _ in deltas]),
                    np.concatenate([[0], np.cumsum([len(s) for s, _ in deltas])]),
                ),
                shape=(len(changed_rows), P_),
            )
            for scorer in m._scorers.values():
                scorer.update_rows(b, np.asarray(changed_rows), delta)
        self.pushes_seen += 1
        self.rows_updated += len(changed_rows)
        return len(changed_rows)

    def history(self) -> dict:
        """What the run learned, JSON-ready: per observed push, the adapted and the loaded
        model's prediction error (and the reference's, when there is one), and the rows
        updated in all."""
        history = {
            "errors": list(self.errors),
            "fixed_errors": list(self.fixed_errors),
            "pushes_seen": self.pushes_seen,
            "rows_updated": self.rows_updated,
            "forgetting": self.forgetting,
            "prior": self.prior,
        }
        if self.reference is not None:
            history["reference_errors"] = list(self.reference_errors)
        return history

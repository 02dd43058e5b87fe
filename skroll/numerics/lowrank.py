"""Solves after a small contact-set change without refactorizing (Woodbury identity).

When the active set changes by k points, the penalty matrix changes by a low-rank term,

    A' = A + Xᵀ diag(Δw) X,

X the rows of the operators [C; T2; T3] at the changed points and Δw their weight changes
(+kn·w, +kt·w for a point that enters, − for one that leaves): rank r ≤ 3k.  With the
factorization of A kept, and Y = A⁻¹ Xᵀ (r solves, once per update),

    A'⁻¹ b = A⁻¹ b − Ỹ S⁻¹ X̃ A⁻¹ b,   X̃ = D X,  Ỹ = Y D,  D = diag(√|Δw|),
    S = diag(sign Δw) + D X Y D        (r × r, the scaled capacitance matrix),

which is the textbook form (diag(Δw)⁻¹ + X Y) scaled by D on both sides, so that its
condition means something: S = −I + (a matrix with eigenvalues in [0, 1)) when points
leave, singular exactly when A' is; its conditioning is judged relative to the two terms
that cancel (``rcond``).  S is symmetric but indefinite when points
leave, so it is factorized by dense LU (``scipy.linalg.lu_factor``).

:class:`UpdatedSolve` is a drop-in for the callable of ``linsolve.linear_solver``.  Every
solve is checked on its true residual |b − A' x| / |b| ≤ rtol against A' (the assembled A'
or a matvec when given, else A + Xᵀ diag(Δw) X from the base's own matrix), refined at most
``REFINEMENT_STEPS`` times, else :class:`LowRankError`; the inner solves with a direct
``linear_solver`` base skip that base's own check against A (the check against A' covers
them).  The update itself is refused with :class:`LowRankError` at construction when its
rank exceeds ``max_rank`` (before any solve), when S is ill-conditioned (``rcond`` below
``RCOND_MIN``) or when the sign of det S says A' is not positive definite: the caller then
refactorizes.  The dense products Y c use numpy's BLAS: run with OpenBLAS on one thread
(docs/numerics.md#low-rank-set-changes).

An update of an updated solve folds into one update of the same base: the rows are kept by
key (operator, point), the Δw of a row met again add up, a row whose net Δw is zero is
dropped, and the columns of Y of rows already present are reused (Y does not depend on Δw).

When an update pays: docs/numerics.md#low-rank-set-changes, :func:`break_even_rank`.
"""

import time
import warnings

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from .linsolve import REFINEMENT_STEPS, LinearSolveError, _relative_residual

#: smallest reciprocal condition number (1-norm, LAPACK gecon) of the scaled capacitance S
RCOND_MIN = 1e-14
#: a merged row whose |Δw| falls below this fraction of its largest contribution is dropped
DROP_TOL = 1e-12
#: methods whose solver callables are exact factorizations (a Woodbury update of CG pays nothing)
DIRECT_METHODS = ("pardiso", "cholmod", "superlu")
#: the rank r = 3k up to which an update is taken, against DOFs, for the rolling solve's workload (16-22
#: right-hand sides after a set change, then ~5 single ones).  Measured break-even r* (wall, medians;
#: benchmarks/lowrank_break_even.py, PARDISO on one thread below 30k DOFs as in the rolling solve,
#: OPENBLAS_NUM_THREADS=1): 9 at 2,940 DOFs, 36-43 at 15,309, 74-77 at 43,290.  Taken: none on the coarse
#: mesh (≤ 7 % to gain), and about 2/3 of r* above, since near r* there is nothing to gain and a further
#: set change soon after wastes the r solves of Y (docs/numerics.md#low-rank-set-changes)
BREAK_EVEN = ((2_940, 0), (15_309, 24), (43_290, 48))


class LowRankError(LinearSolveError):
    """A low-rank update was refused (ill-conditioned, indefinite, too large) or missed its tolerance.

    The caller refactorizes A'.  ``reason`` is one of "rank", "condition", "definite", "residual".
    """

    def __init__(self, message, reason):
        super().__init__(message)
        self.reason = reason


def break_even_rank(n_dofs):
    """The largest rank r = 3k worth an update instead of a refactorization, interpolated in log(DOFs) in
    ``BREAK_EVEN`` (0 below its smallest mesh, its largest r* above its largest: r* grows with the mesh)."""
    n, r = np.log([b[0] for b in BREAK_EVEN]), [b[1] for b in BREAK_EVEN]
    return int(np.interp(np.log(n_dofs), n, r, left=0))


def set_change(operators, old_weights, new_weights):
    """The low-rank change of Σ_k X_kᵀ diag(w_k) X_k from ``old_weights`` to ``new_weights``.

    ``operators``: sparse X_k (n_k × n), as given to ``assembly.weighted_gram``; the weights
    one vector per operator.  Returns (X, dw, keys): the rows of the X_k where w_k changed,
    stacked (CSR, r × n), their Δw (r,), and keys (r,) ``offset_k + i`` naming (operator,
    point) for :class:`UpdatedSolve` to merge later updates by.
    """
    rows, dws, keys, offset = [], [], [], 0
    for Xk, wo, wn in zip(operators, old_weights, new_weights):
        d = np.asarray(wn, dtype=float) - np.asarray(wo, dtype=float)
        i = np.flatnonzero(d)
        rows.append(sp.csr_matrix(Xk)[i])
        dws.append(d[i])
        keys.append(offset + i)
        offset += Xk.shape[0]
    X = sp.vstack(rows, format="csr") if rows else sp.csr_matrix((0, 0))
    return X, np.concatenate(dws), np.concatenate(keys)


def _raw(solve):
    """An unchecked A⁻¹ for the inner solves (the result is checked against A' instead), and A."""
    apply, A = getattr(solve, "_apply", None), getattr(solve, "_A", None)
    if apply is not None and getattr(solve, "method", None) in DIRECT_METHODS:
        return (lambda b: apply(b, None)[0]), A
    return solve, A


class UpdatedSolve:
    """x = A'⁻¹ b for A' = A + Xᵀ diag(dw) X, with the factorization of A (``base_solve``) kept.

    Parameters
    ----------
    base_solve
        The solver of A: a ``linsolve.linear_solver`` callable (a direct method), or an
        ``UpdatedSolve`` (the update is then folded into one against its base), or any
        callable b ↦ A⁻¹ b for b of shape (n,) or (n, m).
    X, dw
        The change: sparse (r × n) rows and their weight changes (r,).
    keys
        Hashable names of the rows (``set_change`` gives (operator, point) numbers); rows of
        one key merge.  Default: the row's sparse content.
    A
        A' to check every solve against: the assembled sparse matrix or a callable x ↦ A' x.
        Default: A + Xᵀ diag(dw) X from the base's matrix (``linear_solver`` callables keep it);
        a base without one and no ``A`` leaves the solves unchecked (``checked`` is False).
    rtol
        Largest accepted |b − A' x| / |b| per column.
    max_rank
        Refuse (``LowRankError``, reason "rank") an update whose folded rank exceeds it, before
        any solve.

    Attributes: ``base`` (the factorized solver), ``rank``, ``keys``, ``method``
    (e.g. "pardiso+woodbury"), ``rcond`` (of the scaled capacitance), ``setup_time_s``,
    ``solves``, ``solve_time_s``, ``base_columns`` (right-hand sides through the base,
    Y's included), ``iterations`` (always empty: direct), ``checked``.
    """

    def __init__(self, base_solve, X, dw, *, keys=None, A=None, rtol=1e-10, max_rank=None):
        start = time.perf_counter()
        X, dw, keys = _checked_change(X, dw, keys)
        rows, w0, Y_prior, base_solve = _prior_update(base_solve)
        self.base, self.rtol = base_solve, rtol
        self._inverse, A_base = _raw(base_solve)
        self.method = f"{getattr(base_solve, 'method', 'solve')}+woodbury"
        self.keys, self._rows, self._dw = _fold(rows, w0, X, dw, keys)
        self.rank = len(self.keys)
        if max_rank is not None and self.rank > max_rank:
            raise LowRankError(f"low-rank update of rank {self.rank} > max_rank = {max_rank}", "rank")
        n = _size(base_solve, A_base, A, X)
        self._X = sp.vstack(self._rows, format="csr") if self.rank else sp.csr_matrix((0, n))
        self._d = np.sqrt(np.abs(self._dw))
        self._solve_rows(Y_prior, n)
        self._factor_capacitance()
        self._matvec = _updated_matvec(A, A_base, self._X, self._dw)
        self.checked = self._matvec is not None
        self.iterations = []
        self.solves = 0
        self.solve_time_s = 0.0
        self.setup_time_s = time.perf_counter() - start

    def _solve_rows(self, Y_prior, n):
        """Y = A⁻¹ Xᵀ: new solves only for the rows not met before."""
        self.base_columns = 0
        self._Y = np.empty((n, self.rank))
        new = [j for j, k in enumerate(self.keys) if k not in Y_prior]
        for j, k in enumerate(self.keys):
            if k in Y_prior:
                self._Y[:, j] = Y_prior[k]
        if new:
            self._Y[:, new] = self._inverse(self._X[new].T.toarray())
            self.base_columns += len(new)

    def _factor_capacitance(self):
        """LU of S = diag(sign Δw) + D X Y D, its conditioning and what it says of A'."""
        if not self.rank:
            self._lu, self.rcond = None, 1.0
            return
        d = self._d
        M = (self._X @ self._Y) * d[:, None] * d[None, :]
        M = 0.5 * (M + M.T)
        S = M + np.diag(np.sign(self._dw))
        if not np.all(np.isfinite(S)):
            raise LowRankError("low-rank update: the capacitance matrix is not finite", "condition")
        with warnings.catch_warnings():  # an exactly zero pivot is reported below
            warnings.simplefilter("ignore", sla.LinAlgWarning)
            lu, piv = sla.lu_factor(S, check_finite=False)
        diag = np.diag(lu)
        # 1 / (‖S⁻¹‖ ‖|diag(sign Δw)| + |D X Y D|‖), 1-norms: the distance to singularity relative to
        # the two terms, which cancel when a stiff point leaves (and exactly when A' is singular);
        # gecon with S's own norm would call any 1 × 1 S well-conditioned
        parts = float((np.abs(M).sum(axis=0) + 1.0).max())
        self.rcond = 0.0 if np.any(diag == 0.0) else float(sla.lapack.dgecon(lu, parts)[0])
        if not self.rcond >= RCOND_MIN:
            raise LowRankError(
                f"low-rank update of rank {self.rank}: capacitance matrix ill-conditioned "
                f"(rcond {self.rcond:.1e} < {RCOND_MIN:.0e}); refactorize",
                "condition",
            )
        # det A'/det A = det S · Π sign Δw: A' is positive definite only if that is > 0 (a
        # necessary condition; the residual check catches the rest)
        swaps = int(np.sum(piv != np.arange(piv.size)))
        sign = (-1) ** swaps * np.prod(np.sign(diag)) * np.prod(np.sign(self._dw))
        if sign <= 0:
            raise LowRankError(
                f"low-rank update of rank {self.rank}: A + Xᵀ diag(dw) X is not positive definite", "definite"
            )
        self._lu = (lu, piv)

    def _apply(self, b):
        """A'⁻¹ b by Woodbury, unchecked."""
        z = self._inverse(b)
        self.base_columns += 1 if b.ndim == 1 else b.shape[1]
        if not self.rank:
            return z
        d = self._d.reshape((-1,) + (1,) * (b.ndim - 1))
        c = sla.lu_solve(self._lu, d * (self._X @ z), check_finite=False)
        return z - self._Y @ (d * c)

    def __call__(self, b, x0=None):
        """Solve A' x = b for b of shape (n,) or (n, m); x0 is ignored (direct)."""
        start = time.perf_counter()
        b = np.asarray(b, dtype=np.float64)
        x = self._apply(b)
        if self._matvec is not None:
            for step in range(REFINEMENT_STEPS + 1):
                r = b - self._matvec(x)
                res = _relative_residual(r, b)
                if res <= self.rtol or step == REFINEMENT_STEPS:
                    break
                x = x + self._apply(r)
            if not res <= self.rtol:  # also catches NaN
                raise LowRankError(
                    f"{self.method}: residual {res:.2e} > rtol={self.rtol:.1e} after {REFINEMENT_STEPS} "
                    "refinement steps; refactorize",
                    "residual",
                )
        self.solves += 1
        self.solve_time_s += time.perf_counter() - start
        return x

    def update(self, X, dw, **kwargs):
        """A further change on top of this one, folded into one update of the same base."""
        return UpdatedSolve(self, X, dw, **kwargs)


def _checked_change(X, dw, keys):
    """(X as sorted CSR, dw as a flat float vector, keys as a list), their sizes checked."""
    X = sp.csr_matrix(X, dtype=float)
    X.sort_indices()
    dw = np.asarray(dw, dtype=float).ravel()
    if X.shape[0] != dw.size:
        raise ValueError(f"X has {X.shape[0]} rows but dw has {dw.size} entries")
    keys = [_row_key(X, i) for i in range(X.shape[0])] if keys is None else list(keys)
    if len(keys) != dw.size:
        raise ValueError(f"{len(keys)} keys for {dw.size} rows")
    return X, dw, keys


def _prior_update(base_solve):
    """(rows, Δw, Y columns by key, factorized base) of the update ``base_solve`` is, or empty ones."""
    if not isinstance(base_solve, UpdatedSolve):
        return {}, {}, {}, base_solve
    prior = base_solve
    rows, w0 = dict(zip(prior.keys, prior._rows)), dict(zip(prior.keys, prior._dw))
    Y_prior = dict(zip(prior.keys, prior._Y.T))
    return rows, w0, Y_prior, prior.base


def _fold(rows, w0, X, dw, keys):
    """The kept keys, their rows and net Δw after adding the change to the earlier ``rows``, ``w0``.

    Δw of one key add up; the row must be the same; a net Δw below ``DROP_TOL`` of its
    largest contribution drops the row.
    """
    scale = {k: abs(v) for k, v in w0.items()}
    merged = dict(w0)
    for i, k in enumerate(keys):
        row = X.getrow(i)
        if k in rows and not _same_row(rows[k], row):
            raise ValueError(f"row {k!r} differs from the row of that key in the earlier update")
        rows.setdefault(k, row)
        merged[k] = merged.get(k, 0.0) + dw[i]
        scale[k] = max(scale.get(k, 0.0), abs(dw[i]))
    kept = [k for k in merged if abs(merged[k]) > DROP_TOL * scale[k]]
    return kept, [rows[k] for k in kept], np.array([merged[k] for k in kept], dtype=float)


def _updated_matvec(A, A_base, X, dw):
    """x ↦ A' x for the solves to be checked against: ``A``'s, else A + Xᵀ diag(dw) X, else None."""
    if A is not None:
        return A if callable(A) and not sp.issparse(A) else sp.csr_matrix(A).dot
    if A_base is None:
        return None

    def matvec(x):
        return A_base @ x + X.T @ (dw.reshape((-1,) + (1,) * (x.ndim - 1)) * (X @ x))

    return matvec


def _row_key(X, i):
    s = slice(X.indptr[i], X.indptr[i + 1])
    return (X.indices[s].tobytes(), X.data[s].tobytes())


def _same_row(a, b):
    return a.nnz == b.nnz and np.array_equal(a.indices, b.indices) and np.array_equal(a.data, b.data)


def _size(base, A_base, A, X):
    for M in (A_base, A):
        if M is not None and hasattr(M, "shape"):
            return M.shape[0]
    if X.shape[1]:
        return X.shape[1]
    raise ValueError("cannot tell the size of the system: pass A or a non-empty X")

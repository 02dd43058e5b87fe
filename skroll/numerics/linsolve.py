"""Solvers for the symmetric positive definite systems of skroll.

The stiffness matrices are SciPy CSR matrices with the DOFs interleaved per
node (``dof = 3*node + c``).  The caller applies Dirichlet conditions by
zeroing rows and columns and putting 1 on the diagonal, so the matrix keeps
its 3x3 nodal block structure, and passes the constrained DOFs as a mask
``fixed`` to :func:`rigid_body_modes`.

:func:`linear_solver` does the expensive setup (a factorization or an AMG
hierarchy) once per matrix and returns a callable that solves for any number
of right-hand sides::

    solve = linear_solver(A, "amg", near_nullspace=rigid_body_modes(X, fixed))
    x = solve(b)
    x = solve(b2, x0=x)   # warm start, same hierarchy

Every solve is checked against the true residual ``|b - A x| / |b|``; a direct
solve that misses ``rtol`` is refined (x += A⁻¹ r, at most ``REFINEMENT_STEPS``
times) and a :class:`LinearSolveError` is raised when it still exceeds
``rtol``: a stiff contact penalty makes the systems ill-conditioned, and a
wrong displacement must not pass silently into the Newton iteration.

Methods:

- ``"cholmod"``: sparse Cholesky of CHOLMOD (simplicial) through the optional package
  cholespy.  cholespy runs CHOLMOD's simplicial (single-threaded, no BLAS)
  factorization: fast solves, but the setup grows steeply with the mesh.
- ``"pardiso"``: MKL PARDISO in its symmetric positive definite mode through
  the optional package pypardiso (which brings MKL, some 700 MB); a later
  matrix of the same pattern (``reuse=``) costs only the numerical
  factorization.
- ``"amg"``: conjugate gradients preconditioned by pyamg smoothed
  aggregation; cheap setup, some 30-50 iterations per solve.
- ``"superlu"``: SciPy's SuperLU, as a reference; far slower and far more
  memory on 3D meshes.
- ``"auto"``: ``"pardiso"`` if pypardiso imports (``"cholmod"`` first below
  ``AUTO_PARDISO_MIN_DOFS``), else ``"cholmod"`` if cholespy imports, else
  ``"amg"``.

Timings of each method and why PARDISO is the default: docs/numerics.md#linear-solver.

"""

import time
import weakref

import numpy as np
import scipy.sparse as sp

from .backends import (
    AMG_OPTIONS,
    AUTO_PARDISO_MIN_DOFS,
    REFINEMENT_STEPS,
    LinearSolveError,
    _relative_residual,
    _setup_amg,
    _setup_direct,
    _setup_pardiso,
    _setup_superlu,
    available_methods,
    pardiso_threads,
)

__all__ = [
    "AMG_OPTIONS",
    "AUTO_PARDISO_MIN_DOFS",
    "REFINEMENT_STEPS",
    "LinearSolveError",
    "available_methods",
    "linear_solver",
    "pardiso_threads",
    "rigid_body_modes",
]


def rigid_body_modes(coords, fixed=None):
    """The six rigid-body modes of a 3D body as near-null-space vectors.

    Parameters
    ----------
    coords
        Nodal coordinates, shape (n, 3).
    fixed
        Optional boolean mask over the 3n DOFs (``dof = 3*node + c``); the
        modes are zeroed there, as the Dirichlet rows of the matrix are.

    Returns
    -------
    ndarray of shape (3n, 6)
        Columns: translations in x, y, z, then rotations about the z, x and
        y axes through the centroid.

    """
    coords = np.asarray(coords, dtype=np.float64)
    n = coords.shape[0]
    # Rotations about the centroid rather than the origin: the tire sits
    # ~300 mm off the axis, and far-off rotation centres make the rotational
    # columns nearly translations, which spoils the aggregate bases.
    x, y, z = (coords - coords.mean(axis=0)).T
    B = np.zeros((3 * n, 6))
    for c in range(3):
        B[c::3, c] = 1.0
    B[0::3, 3], B[1::3, 3] = -y, x
    B[1::3, 4], B[2::3, 4] = -z, y
    B[0::3, 5], B[2::3, 5] = z, -x
    if fixed is not None:
        B[np.asarray(fixed, dtype=bool)] = 0.0
    return B


class _Solve:
    """The callable returned by :func:`linear_solver`.

    A class rather than a closure with attributes: a function that updates
    its own attributes references itself, and that cycle would keep a
    factorization alive until the cyclic garbage collector happens to run.
    """

    def __init__(self, A, method, apply, rtol, setup_time_s):
        self._A, self._apply, self._rtol = A, apply, rtol
        self.method = method
        self.setup_time_s = setup_time_s
        self.solves = 0
        self.iterations = []
        self.solve_time_s = 0.0
        self._finalizer = None

    def _supersede(self):
        """Give up the backend state to a successor (``linear_solver(..., reuse=self)``)."""
        if self._finalizer is not None:
            self._finalizer.detach()

        def superseded(b, x0):
            raise LinearSolveError(
                f"{self.method}: this factorization was replaced by a later linear_solver(..., reuse=...)"
            )

        self._apply = superseded

    def __call__(self, b, x0=None):
        """Solve ``A x = b`` for b of shape (n,) or (n, k); x0 warm-starts CG."""
        start = time.perf_counter()
        b = np.asarray(b, dtype=np.float64)
        x, iterations = self._apply(b, x0)
        if iterations is None:
            # a direct solve: check it, and refine it while that helps (a penalty this stiff
            # can leave a Cholesky solve just short of rtol)
            for step in range(REFINEMENT_STEPS + 1):
                r = b - self._A @ x
                res = _relative_residual(r, b)
                if res <= self._rtol or step == REFINEMENT_STEPS:
                    break
                x = x + self._apply(r, None)[0]
            if not res <= self._rtol:  # also catches NaN
                raise LinearSolveError(
                    f"{self.method}: residual {res:.2e} > "
                    f"rtol={self._rtol:.1e} after {REFINEMENT_STEPS} refinement steps; "
                    "the matrix is singular or too ill-conditioned"
                )
        else:
            self.iterations.append(iterations)
        self.solves += 1
        self.solve_time_s += time.perf_counter() - start
        return x


def linear_solver(A, method="auto", *, rtol=1e-10, maxiter=2000, near_nullspace=None, reuse=None):
    """Set up the solution of ``A x = b`` for a sparse SPD matrix.

    Parameters
    ----------
    A
        Symmetric positive definite sparse matrix, (n, n), DOFs interleaved
        per node (n divisible by 3 for ``"amg"``).
    method
        ``"cholmod"``, ``"pardiso"``, ``"amg"``, ``"superlu"`` or ``"auto"``
        (``"pardiso"``, else ``"cholmod"``, else ``"amg"``, by what imports).
    rtol
        Largest accepted relative residual ``|b - A x| / |b|`` (per column of
        b).  The CG tolerance for ``"amg"``; a check for the direct methods.
    maxiter
        Most CG iterations per right-hand side (``"amg"`` only).
    near_nullspace
        Near-null-space vectors for the AMG aggregation, (n, m), normally
        :func:`rigid_body_modes`; None uses pyamg's constant vectors.
    reuse
        A solver returned earlier that is no longer needed.  If both are
        PARDISO and the matrices have the same sparsity pattern, its handle
        is taken over and only the numerical factorization is redone; the
        earlier solver then raises ``LinearSolveError`` when called.
        Otherwise it is left alone.

    Returns
    -------
    callable
        ``solve(b, x0=None) -> x`` with b of shape (n,) or (n, k); x0 is the
        CG starting guess (ignored by the direct methods).  Attributes:
        ``method``, ``setup_time_s``, ``solves`` (number of calls),
        ``iterations`` (CG iterations per call, summed over the columns of
        b; empty for the direct methods) and ``solve_time_s`` (cumulative).

    Raises
    ------
    LinearSolveError
        When the setup fails or a solve does not reach ``rtol``.

    """
    if method == "auto":
        # the threshold measured: docs/numerics.md#the-auto-order
        order = ("pardiso", "cholmod") if A.shape[0] >= AUTO_PARDISO_MIN_DOFS else ("cholmod", "pardiso")
        method = next(m for m in order + ("amg",) if m in available_methods())
    A = sp.csr_matrix(A, dtype=np.float64)
    start = time.perf_counter()
    apply = _setup(A, method, rtol, maxiter, near_nullspace, reuse)
    solve = _Solve(A, method, apply, rtol, time.perf_counter() - start)
    if hasattr(apply, "finalize"):
        solve._finalizer = weakref.finalize(solve, apply.finalize)
    return solve


def _setup(A, method, rtol, maxiter, near_nullspace, reuse):
    """The backend's ``apply(b, x0)`` for A (a PARDISO ``reuse`` of the same pattern is superseded)."""
    if method == "cholmod":
        return _setup_direct(A)
    if method == "pardiso":
        previous = reuse._apply if reuse is not None and reuse.method == "pardiso" else None
        apply = _setup_pardiso(A, previous)
        if previous is not None and apply.handle is previous.handle:
            reuse._supersede()
        return apply
    if method == "superlu":
        return _setup_superlu(A)
    if method == "amg":
        return _setup_amg(A, rtol, maxiter, near_nullspace)
    raise ValueError(f"unknown method {method!r}; expected 'auto' or one of {available_methods()}")

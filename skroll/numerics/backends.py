"""The backends of ``linsolve.linear_solver``: CHOLMOD (cholespy), MKL PARDISO (pypardiso), SuperLU and
AMG-preconditioned CG (pyamg), each set up once per matrix as ``apply(b, x0) -> x``; the checked
residual and the refinement of a direct solve; PARDISO's thread count.
"""

import contextlib
import ctypes
import glob
import importlib
import os
import sys

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from pyamg import smoothed_aggregation_solver

# AUTO_PARDISO_MIN_DOFS: docs/numerics.md#the-auto-order; AMG_OPTIONS: docs/numerics.md#amg-options
AUTO_PARDISO_MIN_DOFS = 4_000
REFINEMENT_STEPS = 2  # iterative refinement of a direct solve whose residual misses rtol

AMG_OPTIONS = {
    "presmoother": ("block_gauss_seidel", {"sweep": "forward"}),
    "postsmoother": ("block_gauss_seidel", {"sweep": "backward"}),
    "improve_candidates": None,
}


class LinearSolveError(RuntimeError):
    """A linear solve failed or did not reach its tolerance."""


def _import(name):
    """Import an optional backend, None if it is not installed."""
    if name == "pypardiso":
        _name_mkl_library()
    try:
        return importlib.import_module(name)
    except ImportError:
        return None


def available_methods():
    """The methods of :func:`linear_solver` whose backends import here."""
    methods = []
    if _import("cholespy") is not None:
        methods.append("cholmod")
    if _import("pypardiso") is not None:
        methods.append("pardiso")
    return methods + ["amg", "superlu"]


def _relative_residual(r, b):
    """Largest |r| / |b| over the columns of the residual r = b - A x."""
    rn = np.linalg.norm(r.reshape(b.shape[0], -1), axis=0)
    bn = np.linalg.norm(b.reshape(b.shape[0], -1), axis=0)
    # A zero right-hand side has the solution 0: judge it absolutely.
    return float(np.max(rn / np.where(bn > 0, bn, 1.0)))


def _setup_direct(A):
    cholespy = _import("cholespy")
    if cholespy is None:
        raise LinearSolveError("method 'cholmod' needs cholespy, which is not installed")
    # CHOLMOD reads only the lower triangle (cholespy calls it with stype=-1),
    # so passing it alone halves the copy.  CSR input, which cholespy copies
    # into CSC arrays of its own; CSC input it would sort and resize in place.
    L = sp.tril(A, format="csr")
    L.sort_indices()
    try:
        factor = cholespy.CholeskySolverD(
            A.shape[0],
            L.indptr.astype(np.int32),
            L.indices.astype(np.int32),
            L.data.astype(np.float64),
            cholespy.MatrixType.CSR,
        )
    except ValueError as err:  # CHOLMOD's "not positive definite"
        raise LinearSolveError(f"cholmod: factorization failed: {err}") from err

    def apply(b, x0):
        # cholespy writes into a preallocated C-contiguous array and takes an
        # (n, k) block in one call.
        b = np.ascontiguousarray(b, dtype=np.float64)
        x = np.zeros_like(b)
        factor.solve(b, x)
        return x, None

    return apply


@contextlib.contextmanager
def pardiso_threads(n):
    """Run MKL (PARDISO) on ``n`` threads in this thread inside the block, if PARDISO is used.

    For a caller that alternates factorizations and solves with single-threaded
    numpy work: MKL's OpenMP workers keep spinning on the second core between
    calls and slow that work, which on small systems costs more than the second
    thread gains (the rolling solve uses it below ``rolling.SINGLE_THREAD_MAX_DOFS``).
    Every phase of a factorization must see the same thread count (solves with a
    factor made on another count gave residuals of 1e-3), so create, use and
    free the solvers inside.
    """
    path = os.environ.get("PYPARDISO_MKL_RT")
    if path is None and _import("pypardiso") is not None:
        _pardiso_solver(_import("pypardiso"))  # finds the library once
        path = os.environ.get("PYPARDISO_MKL_RT")
    if path is None:
        yield
        return
    mkl = ctypes.CDLL(path)
    previous = mkl.MKL_Set_Num_Threads_Local(n)
    try:
        yield
    finally:
        mkl.MKL_Set_Num_Threads_Local(previous)


def _pardiso_solver(pypardiso):
    """A fresh PARDISO handle (mtype=2: real symmetric positive definite).

    pypardiso looks for MKL's ``mkl_rt`` on every construction, with
    ``ctypes.util.find_library`` and then a recursive glob over ``sys.prefix``
    (its cost: docs/numerics.md#the-auto-order); it skips the search when the
    environment variable ``PYPARDISO_MKL_RT`` names the library.  So the
    library is looked up once, first where the MKL wheel puts it
    (``sys.prefix/lib``, named before pypardiso's import by ``_import``), else
    by pypardiso's own search, and the path is put there for every later handle.
    """
    solver = pypardiso.PyPardisoSolver(mtype=2)
    os.environ.setdefault("PYPARDISO_MKL_RT", solver.libmkl._name)
    return solver


def _name_mkl_library():
    """Name the MKL wheel's ``mkl_rt`` to pypardiso before it searches for it.

    Importing pypardiso constructs a solver, so its search runs at the import too: the variable
    is set before the first import (docs/numerics.md#the-auto-order).
    """
    if "PYPARDISO_MKL_RT" not in os.environ:
        wheel = sorted(glob.glob(os.path.join(sys.prefix, "lib", "libmkl_rt.so*")), key=len)
        if wheel:
            os.environ["PYPARDISO_MKL_RT"] = wheel[0]


def _setup_pardiso(A, previous=None):
    pypardiso = _import("pypardiso")
    if pypardiso is None:
        raise LinearSolveError("method 'pardiso' needs pypardiso, which is not installed")
    # mtype=2 is real symmetric positive definite: PARDISO takes the upper
    # triangle and computes a Cholesky factor, about half the work of the LU
    # (mtype=11) that pypardiso uses by default.
    if not A.has_sorted_indices:
        A = A.sorted_indices()
    same = previous is not None and _same_pattern(previous.full, A)
    upper = previous.upper if same else _upper_entries(A)
    U = sp.csr_matrix((A.data[upper], A.indices[upper], np.searchsorted(upper, A.indptr)), shape=A.shape)
    try:
        if same:
            # Same sparsity: keep the fill-reducing ordering and symbolic factor (phase 11)
            # and redo only the numerical factorization (phase 22) in the previous handle
            # (docs/numerics.md#direct-solves-pattern-reuse-and-refinement).
            solver = previous.handle
            solver.set_phase(22)
            solver._call_pardiso(U, np.zeros((U.shape[0], 1)))
        else:
            solver = _pardiso_solver(pypardiso)
            solver.factorize(U)
            # PARDISO's default (iparm[7] = 2 after the first call fills in the defaults) refines
            # every solve twice, tripling its cost; a Cholesky factor rarely needs it, and _Solve
            # refines on its checked residual when one does
            # (docs/numerics.md#direct-solves-pattern-reuse-and-refinement).
            solver.iparm[7] = 0
    except pypardiso.pardiso_wrapper.PyPardisoError as err:
        raise LinearSolveError(f"pardiso: factorization failed: {err}") from err

    def apply(b, x0):
        # phase 33 directly: pypardiso's solve() first compares U with its stored copy entry by entry
        solver.set_phase(33)
        return solver._call_pardiso(U, np.asfortranarray(b, dtype=np.float64)), None

    apply.handle, apply.full, apply.upper = solver, A, upper
    # PARDISO keeps its factor in MKL's memory until told to free it; tie
    # that to the lifetime of the solver so that rebuilding per Newton step
    # does not leak a factorization each time.  Phase -1 (everything=True)
    # frees all of this handle's memory: phase 0 alone still leaks about a
    # third of the factor size per solver.
    apply.finalize = lambda: solver.free_memory(everything=True)
    return apply


def _upper_entries(A):
    """Positions in A.data of the upper triangle (column ≥ row), in order (A has sorted indices)."""
    row = np.repeat(np.arange(A.shape[0]), np.diff(A.indptr))
    return np.flatnonzero(A.indices >= row)


def _same_pattern(a, b):
    return a.shape == b.shape and np.array_equal(a.indptr, b.indptr) and np.array_equal(a.indices, b.indices)


def _setup_superlu(A):
    try:
        lu = spla.splu(sp.csc_matrix(A))
    except RuntimeError as err:  # "Factor is exactly singular"
        raise LinearSolveError(f"superlu: factorization failed: {err}") from err

    def apply(b, x0):
        return lu.solve(np.asarray(b, dtype=np.float64)), None

    return apply


def _setup_amg(A, rtol, maxiter, near_nullspace):
    # BSR with the nodal 3x3 blocks lets the aggregation treat a node as a
    # unit; the Dirichlet rows keep the blocks intact.
    ml = smoothed_aggregation_solver(A.tobsr(blocksize=(3, 3)), B=near_nullspace, **AMG_OPTIONS)
    M = ml.aspreconditioner()

    def cg1(b, x0):
        """CG for one right-hand side, checked on the true residual."""
        count = [0]

        def callback(xk):
            count[0] += 1

        bn = np.linalg.norm(b)
        x = x0
        # CG stops on its recursively updated residual, which drifts from the
        # true one in ill-conditioned systems; restarting from the current x
        # recomputes it, so a solve that only just missed rtol is finished
        # instead of rejected.
        while True:
            before = count[0]
            x, info = spla.cg(A, b, x0=x, rtol=rtol, maxiter=maxiter - count[0], M=M, callback=callback)
            res = np.linalg.norm(b - A @ x) / (bn if bn > 0 else 1.0)
            if res <= rtol or info != 0 or count[0] == before or count[0] >= maxiter:
                break
        if not res <= rtol:  # also catches NaN
            raise LinearSolveError(
                f"amg: CG did not converge in {count[0]} iterations "
                f"(maxiter={maxiter}): residual {res:.2e} > "
                f"rtol={rtol:.1e}"
            )
        return x, count[0]

    def apply(b, x0):
        b = np.asarray(b, dtype=np.float64)
        if x0 is None:
            x0 = np.zeros_like(b)
        x0 = np.asarray(x0, dtype=np.float64).reshape(b.shape)
        if b.ndim == 1:
            return cg1(b, x0)
        x = np.empty_like(b)
        iterations = 0
        for j in range(b.shape[1]):
            x[:, j], it = cg1(b[:, j], x0[:, j])
            iterations += it
        return x, iterations

    return apply

"""Tests of skroll.numerics.linsolve on a small clamped elastic box with a stiff penalty."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from skfem import Basis, ElementHex1, ElementVector, MeshHex, asm
from skfem.models.elasticity import lame_parameters, linear_elasticity

from skroll.numerics.linsolve import (
    REFINEMENT_STEPS,
    LinearSolveError,
    _Solve,
    available_methods,
    linear_solver,
    pardiso_threads,
    rigid_body_modes,
)

E = 10.0


@pytest.fixture(scope="module")
def problem():
    """Box 10x6x4 hexes, clamped at x=0, a penalty spring on u1 at x=10.

    The penalty (1e3 E per node, on the diagonal) mimics the contact penalty
    of the tire model; the Dirichlet condition zeroes rows and columns and
    puts 1 on the diagonal, as the callers of linsolve do.
    """
    m = MeshHex.init_tensor(np.linspace(0, 10, 11), np.linspace(0, 6, 7), np.linspace(0, 4, 5))
    basis = Basis(m, ElementVector(ElementHex1()), intorder=3)
    K = asm(linear_elasticity(*lame_parameters(E, 0.45)), basis).tocsr()
    d = basis.nodal_dofs
    n = K.shape[0]

    fixed = np.zeros(n, dtype=bool)
    fixed[d[:, m.p[0] == 0].ravel()] = True
    penalty = np.zeros(n)
    penalty[d[0, m.p[0] == 10]] = 1e3 * E
    free = sp.diags((~fixed).astype(float))
    A = (free @ (K + sp.diags(penalty)) @ free + sp.diags(fixed.astype(float))).tocsr()

    rng = np.random.default_rng(0)
    b = rng.standard_normal((n, 3))
    b[fixed] = 0.0
    x = spla.spsolve(A.tocsc(), b)
    return {"K": K, "A": A, "b": b, "x": x, "fixed": fixed, "B": rigid_body_modes(m.p.T, fixed), "coords": m.p.T}


def relerr(x, y):
    return np.linalg.norm(x - y) / np.linalg.norm(y)


@pytest.mark.parametrize("method", available_methods())
def test_every_method_matches_spsolve(problem, method):
    solve = linear_solver(problem["A"], method, near_nullspace=problem["B"])
    x = solve(problem["b"][:, 0])
    assert relerr(x, problem["x"][:, 0]) < 1e-8
    assert solve.method == method
    assert solve.solves == 1
    assert solve.setup_time_s > 0 and solve.solve_time_s > 0
    assert len(solve.iterations) == (1 if method == "amg" else 0)


@pytest.mark.parametrize("method", available_methods())
def test_several_right_hand_sides(problem, method):
    solve = linear_solver(problem["A"], method, near_nullspace=problem["B"])
    x = solve(problem["b"])
    assert x.shape == problem["b"].shape
    assert relerr(x, problem["x"]) < 1e-8
    # The setup is reused: a second call does not rebuild anything.
    setup = solve.setup_time_s
    solve(problem["b"][:, 1])
    assert solve.solves == 2 and solve.setup_time_s == setup


def test_auto_prefers_a_direct_solver(problem, monkeypatch):
    import sys

    pytest.importorskip("cholespy")
    monkeypatch.setitem(sys.modules, "pypardiso", None)
    assert linear_solver(problem["A"]).method == "cholmod"


def test_direct_rejects_singular_matrix(problem):
    pytest.importorskip("cholespy")
    # The unconstrained stiffness has the six rigid-body modes as null space.
    with pytest.raises(LinearSolveError, match="cholmod"):
        linear_solver(problem["K"], "cholmod")(problem["b"][:, 0])


def test_superlu_rejects_singular_matrix(problem):
    with pytest.raises(LinearSolveError, match="superlu"):
        linear_solver(problem["K"], "superlu")(problem["b"][:, 0])


def test_rigid_body_modes_reduce_cg_iterations(problem):
    with_modes = linear_solver(problem["A"], "amg", near_nullspace=problem["B"])
    without = linear_solver(problem["A"], "amg")
    x = with_modes(problem["b"][:, 0])
    y = without(problem["b"][:, 0])
    assert relerr(x, problem["x"][:, 0]) < 1e-8
    assert relerr(y, problem["x"][:, 0]) < 1e-8
    assert with_modes.iterations[0] < without.iterations[0]


def test_warm_start_from_solution(problem):
    solve = linear_solver(problem["A"], "amg", near_nullspace=problem["B"])
    x = solve(problem["b"][:, 0], x0=problem["x"][:, 0])
    assert solve.iterations[0] <= 1
    assert relerr(x, problem["x"][:, 0]) < 1e-8
    x = solve(problem["b"], x0=problem["x"])
    assert solve.iterations[1] <= 3  # three right-hand sides
    assert relerr(x, problem["x"]) < 1e-8


def test_cg_failure_raises(problem):
    solve = linear_solver(problem["A"], "amg", maxiter=2, near_nullspace=problem["B"])
    with pytest.raises(LinearSolveError, match=r"amg.*2 iterations.*residual"):
        solve(problem["b"][:, 0])


def test_zero_right_hand_side(problem):
    for method in available_methods():
        x = linear_solver(problem["A"], method)(np.zeros(problem["A"].shape[0]))
        assert not np.any(x)


def test_rigid_body_modes_span_null_space(problem):
    K, coords = problem["K"], problem["coords"]
    B = rigid_body_modes(coords)
    assert B.shape == (3 * coords.shape[0], 6)
    assert np.linalg.matrix_rank(B) == 6
    KB = np.linalg.norm(K @ B)
    assert KB < 1e-12 * spla.norm(K) * np.linalg.norm(B)
    # Rows are zeroed at the fixed DOFs only.
    Bf = problem["B"]
    assert not np.any(Bf[problem["fixed"]])
    np.testing.assert_array_equal(Bf[~problem["fixed"]], B[~problem["fixed"]])


def test_unknown_method(problem):
    with pytest.raises(ValueError, match="unknown method"):
        linear_solver(problem["A"], "umfpack")


def test_auto_falls_back_to_amg_without_cholespy(problem, monkeypatch):
    import sys

    # A None entry in sys.modules makes `import cholespy` raise ImportError.
    monkeypatch.setitem(sys.modules, "cholespy", None)
    monkeypatch.setitem(sys.modules, "pypardiso", None)
    assert "cholmod" not in available_methods()
    solve = linear_solver(problem["A"], near_nullspace=problem["B"])
    assert solve.method == "amg"
    assert relerr(solve(problem["b"][:, 0]), problem["x"][:, 0]) < 1e-8
    with pytest.raises(LinearSolveError, match="cholespy"):
        linear_solver(problem["A"], "cholmod")


@pytest.mark.skipif("pardiso" not in available_methods(), reason="pypardiso not installed")
def test_pardiso_reuse_refactors_a_new_matrix_of_the_same_pattern(problem):
    A = problem["A"]
    first = linear_solver(A, "pardiso")
    x_first = first(problem["b"])
    # a changed penalty on the same pattern: the factor must be the new matrix's, not the old one's
    B = A.copy()
    B.data = B.data * (1.0 + 0.5 * (B.indices == np.repeat(np.arange(A.shape[0]), np.diff(A.indptr))))
    second = linear_solver(B, "pardiso", reuse=first)
    assert relerr(second(problem["b"]), spla.spsolve(B.tocsc(), problem["b"])) < 1e-10
    assert relerr(x_first, problem["x"]) < 1e-10
    with pytest.raises(LinearSolveError, match="replaced"):
        first(problem["b"])
    # a different pattern: a fresh factorization, the earlier solver stays usable
    C = (B + sp.diags(np.ones(A.shape[0] - 1), 1) * 1e-3 + sp.diags(np.ones(A.shape[0] - 1), -1) * 1e-3).tocsr()
    third = linear_solver(C, "pardiso", reuse=second)
    assert relerr(third(problem["b"]), spla.spsolve(C.tocsc(), problem["b"])) < 1e-10
    assert relerr(second(problem["b"]), spla.spsolve(B.tocsc(), problem["b"])) < 1e-10


@pytest.mark.parametrize("perturbation, refined", [(1e-4, True), (1e-1, False)])
def test_a_direct_solve_short_of_rtol_is_refined_or_rejected(problem, perturbation, refined):
    """A factor of (1 + δ) A leaves the relative error δ/(1 + δ), and each refinement step
    multiplies it by δ/(1 + δ) again: 1e-12 after two steps for δ = 1e-4 (accepted), 7.5e-4
    for δ = 0.1 (rejected)."""
    A, b = problem["A"], problem["b"][:, 0]
    lu = spla.splu(((1.0 + perturbation) * A).tocsc())
    solve = _Solve(A, "perturbed", lambda r, x0: (lu.solve(r), None), 1e-10, 0.0)
    assert REFINEMENT_STEPS == 2
    if refined:
        assert relerr(solve(b), problem["x"][:, 0]) < 1e-10
    else:
        with pytest.raises(LinearSolveError, match="refinement"):
            solve(b)


@pytest.mark.skipif("pardiso" not in available_methods(), reason="pypardiso not installed")
def test_pardiso_threads_sets_and_restores_the_mkl_thread_count(problem):
    import ctypes
    import os

    linear_solver(problem["A"], "pardiso")  # finds MKL (PYPARDISO_MKL_RT)
    mkl = ctypes.CDLL(os.environ["PYPARDISO_MKL_RT"])
    before = mkl.MKL_Get_Max_Threads()
    with pardiso_threads(1):
        assert mkl.MKL_Get_Max_Threads() == 1
        x = linear_solver(problem["A"], "pardiso")(problem["b"][:, 0])
    assert mkl.MKL_Get_Max_Threads() == before
    assert relerr(x, problem["x"][:, 0]) < 1e-8

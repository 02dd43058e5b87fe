"""skroll.numerics.lowrank: Woodbury solves after a contact-set change, against fresh factorizations of A'."""

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import MESH_12, MESH_36

from skroll.model import resolve
from skroll.numerics.assembly import weighted_gram
from skroll.numerics.discretize import discretize
from skroll.numerics.linsolve import LinearSolveError, available_methods, linear_solver
from skroll.numerics.lowrank import LowRankError, UpdatedSolve, break_even_rank, set_change
from skroll.scene import load_scene

# 1,305 DOFs, 145 tread points; the rigid approach below closes 43 of them
COARSE = MESH_12 + ["mesh.n_axial=4"]
APPROACH = 3.5  # mm
DIRECT = [m for m in available_methods() if m in ("pardiso", "cholmod", "superlu")]


@pytest.fixture(scope="module")
def tire():
    scene = load_scene(overrides=COARSE)
    disc = discretize(resolve(scene).geometry)
    rubber = resolve(scene).rubber
    K = disc.stiffness(rubber.shear_modulus + rubber.viscous_shear_modulus, rubber.bulk_modulus)
    tread = disc.tread
    ops = [disc.normal, tread.T2, tread.T3]
    kn, kt = scene["contact"]["normal_penalty"], scene["contact"]["tangential_penalty"]
    gap = tread.gap_shape + APPROACH

    def weights(active):
        return kn * tread.w * active, kt * tread.w * active, kt * tread.w * active

    return {
        "ops": ops,
        "assemble": weighted_gram(K, ops),
        "weights": weights,
        "active": gap > 0,
        "edge": np.argsort(np.abs(gap)),  # the points nearest the edge of the patch first
        "n": disc.n_dofs,
    }


def flipped(active, points):
    out = active.copy()
    out[points] = ~out[points]
    return out


def relerr(x, y):
    return np.linalg.norm(x - y) / np.linalg.norm(y)


def change(tire, before, after):
    return set_change(tire["ops"], tire["weights"](before), tire["weights"](after))


@pytest.mark.parametrize("method", DIRECT)
@pytest.mark.parametrize("case", ["1 leaves", "1 enters", 10, 100])
def test_updated_solve_equals_fresh_factorization(tire, method, case):
    active, edge = tire["active"], tire["edge"]
    inside, outside = edge[active[edge]], edge[~active[edge]]  # nearest the edge of the patch first
    if case == "1 leaves":
        points = inside[:1]
    elif case == "1 enters":
        points = outside[:1]
    else:  # both directions: half leave (all but 5 of the patch at most), the rest enter
        leave = min(case // 2, inside.size - 5)
        points = np.concatenate([inside[:leave], outside[: case - leave]])
    after = flipped(active, points)
    A, A2 = tire["assemble"](*tire["weights"](active)), tire["assemble"](*tire["weights"](after))
    X, dw, keys = change(tire, active, after)
    assert X.shape[0] == 3 * len(points)
    update = UpdatedSolve(linear_solver(A, method), X, dw, keys=keys, A=A2)
    assert update.rank == 3 * len(points) and update.checked
    fresh = linear_solver(A2, method)
    rng = np.random.default_rng(len(points))
    b = rng.standard_normal(tire["n"])
    B = rng.standard_normal((tire["n"], 4))
    assert relerr(update(b), fresh(b)) < 1e-10
    X_B = update(B)
    assert X_B.shape == B.shape
    assert relerr(X_B, fresh(B)) < 1e-10
    for j in range(B.shape[1]):  # a block solve is the solves of its columns
        assert relerr(X_B[:, j], fresh(B[:, j])) < 1e-10


def test_residual_checked_against_base_matrix_plus_update_by_default(tire):
    active = tire["active"]
    after = flipped(active, tire["edge"][:10])
    A, A2 = tire["assemble"](*tire["weights"](active)), tire["assemble"](*tire["weights"](after))
    X, dw, keys = change(tire, active, after)
    update = UpdatedSolve(linear_solver(A, DIRECT[0]), X, dw, keys=keys)  # A' = A + Xᵀ diag(dw) X implicitly
    b = np.random.default_rng(3).standard_normal(tire["n"])
    x = update(b)
    assert update.checked
    assert np.linalg.norm(b - A2 @ x) / np.linalg.norm(b) < 1e-10
    # a matvec works as A' too
    assert relerr(UpdatedSolve(linear_solver(A, DIRECT[0]), X, dw, A=lambda v: A2 @ v)(b), x) < 1e-12


def test_two_updates_fold_into_one(tire):
    active, edge = tire["active"], tire["edge"]
    first = flipped(active, edge[:12])
    second = flipped(first, edge[6:20])  # flips 6..11 back: those rows cancel and drop
    A = tire["assemble"](*tire["weights"](active))
    A2 = tire["assemble"](*tire["weights"](second))
    base = linear_solver(A, DIRECT[0])
    X1, dw1, k1 = change(tire, active, first)
    X2, dw2, k2 = change(tire, first, second)
    one = UpdatedSolve(base, X1, dw1, keys=k1, A=tire["assemble"](*tire["weights"](first)))
    two = one.update(X2, dw2, keys=k2, A=A2)
    Xd, dwd, kd = change(tire, active, second)
    direct = UpdatedSolve(base, Xd, dwd, keys=kd, A=A2)
    assert two.base is base  # against the same factorization, not stacked
    assert two.rank == direct.rank == 3 * (6 + 8)
    assert sorted(two.keys) == sorted(kd.tolist())
    assert np.allclose(dict(zip(two.keys, two._dw))[kd[0]], dwd[0])
    # Y reused for the rows met before: only the 3 × 8 new rows cost solves
    assert two.base_columns == 3 * 8
    B = np.random.default_rng(4).standard_normal((tire["n"], 3))
    assert relerr(two(B), direct(B)) < 1e-10
    assert relerr(two(B), linear_solver(A2, DIRECT[0])(B)) < 1e-10


def test_content_keys_fold_without_explicit_keys(tire):
    active, edge = tire["active"], tire["edge"]
    first = flipped(active, edge[:5])
    A = tire["assemble"](*tire["weights"](active))
    X1, dw1, _ = change(tire, active, first)
    X2, dw2, _ = change(tire, first, active)  # back to the factorized set
    back = UpdatedSolve(UpdatedSolve(linear_solver(A, DIRECT[0]), X1, dw1), X2, dw2)
    assert back.rank == 0
    b = np.random.default_rng(5).standard_normal(tire["n"])
    assert relerr(back(b), linear_solver(A, DIRECT[0])(b)) < 1e-12


def test_singular_capacitance_is_detected(tire):
    A = tire["assemble"](*tire["weights"](tire["active"]))
    base = linear_solver(A, DIRECT[0])
    x = tire["ops"][0][tire["edge"][:1]]  # one normal row
    # the rank-one downdate A − xᵀx / (x A⁻¹ xᵀ) is exactly singular: S = −1 + 1 = 0
    s = (x @ base(x.toarray().ravel())).item()
    with pytest.raises(LowRankError) as err:
        UpdatedSolve(base, x, [-1.0 / s])
    assert err.value.reason == "condition"
    assert isinstance(err.value, LinearSolveError)  # callers that catch linsolve's error catch this one
    # a little past it A' is indefinite: S > 0 with one negative weight
    with pytest.raises(LowRankError) as err:
        UpdatedSolve(base, x, [-1.01 / s])
    assert err.value.reason == "definite"
    # short of it the update is fine, if ill-conditioned
    UpdatedSolve(base, x, [-0.5 / s])(np.ones(tire["n"]))


def test_wrong_matrix_fails_the_residual_check(tire):
    active = tire["active"]
    after = flipped(active, tire["edge"][:4])
    A = tire["assemble"](*tire["weights"](active))
    X, dw, keys = change(tire, active, after)
    update = UpdatedSolve(linear_solver(A, DIRECT[0]), X, dw, keys=keys, A=A)  # A, not A'
    with pytest.raises(LowRankError) as err:
        update(np.random.default_rng(6).standard_normal(tire["n"]))
    assert err.value.reason == "residual"


def test_rank_limit_refuses_before_solving(tire):
    active = tire["active"]
    A = tire["assemble"](*tire["weights"](active))
    calls = []
    base = linear_solver(A, DIRECT[0])

    def counting(b):
        calls.append(b)
        return base(b)

    after = flipped(active, tire["edge"][:10])
    X, dw, keys = change(tire, active, after)
    with pytest.raises(LowRankError) as err:
        UpdatedSolve(counting, X, dw, keys=keys, max_rank=29)
    assert err.value.reason == "rank" and not calls
    update = UpdatedSolve(counting, X, dw, keys=keys, max_rank=30, A=tire["assemble"](*tire["weights"](after)))
    assert len(calls) == 1 and calls[0].shape == (tire["n"], 30)  # Y in one block solve
    assert update.checked  # a plain callable base: checked against the A' given


def test_mismatched_rows_of_one_key_are_refused(tire):
    A = tire["assemble"](*tire["weights"](tire["active"]))
    C = tire["ops"][0]
    one = UpdatedSolve(linear_solver(A, DIRECT[0]), C[[0]], [1.0], keys=["p"])
    with pytest.raises(ValueError, match="differs"):
        one.update(C[[1]], [1.0], keys=["p"])
    with pytest.raises(ValueError):
        UpdatedSolve(one.base, sp.csr_matrix(C[:2]), [1.0])


def test_break_even_rank_grows_with_the_mesh():
    assert break_even_rank(2_940) <= break_even_rank(15_309) <= break_even_rank(43_290)


def test_rolling_solve_with_updates_equals_the_refactorized_one(monkeypatch):
    """The rolling solve takes the update for its small set changes; the answer is the refactorized one."""
    import skroll.numerics.active_set as active_set
    from skroll import load_scene, solve_rolling

    scene = load_scene(overrides=MESH_36)
    monkeypatch.setattr(active_set, "break_even_rank", lambda n: 60)  # take every small change
    updated = solve_rolling(scene)
    monkeypatch.setattr(active_set, "break_even_rank", lambda n: 0)  # refactorize every change
    refactorized = solve_rolling(scene)
    assert updated["solver"]["lowrank_updates"] >= 1 and refactorized["solver"]["lowrank_updates"] == 0
    for key in ("rolling_resistance_N", "rolling_resistance_drum_N", "slip_mm_per_rad"):
        assert updated["rolling"][key] == pytest.approx(refactorized["rolling"][key], rel=1e-9)
    assert updated["approach_mm"] == pytest.approx(refactorized["approach_mm"], rel=1e-9)

"""The parts of the rolling solve, each against an independent computation.

closure (bordered system, entry points), accelerate (Anderson, stop rule), energy
terms on prescribed fields, active set helpers and the non-convergence policy,
material functions, tensor means.  Every expected value is computed here, by hand
(numpy.linalg, explicit Voigt weights, explicit sums), never copied from the code.
"""

import dataclasses
import math

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import MESH_12, PAPER_RUBBER

from skroll.checks.scope import ScopeError
from skroll.model import resolve
from skroll.numerics import energy, material
from skroll.numerics.accelerate import Anderson, estimated_error, small_enough
from skroll.numerics.active_set import ContactNotConverged, NotConverged, SetHistory, initial_active_set, load_row
from skroll.numerics.closure import bordered_solve, entry_points
from skroll.numerics.discretize import discretize
from skroll.numerics.tensor import element_mean
from skroll.scene import load_scene

# an asymmetric sector: the first and the last element differ in angle
COARSE = MESH_12 + ["mesh.phi_minus=-1.2", "mesh.phi_plus=0.9"]
W6 = np.array([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])  # the Voigt weights of A:B, written here once
RUBBER = dataclasses.replace(PAPER_RUBBER, flow_exponent_m=1.3, flow_exponent_n=0.7)


def ddot(a, b):
    """A:B of Voigt (6, ...) arrays, by hand."""
    return sum(W6[c] * a[c] * b[c] for c in range(6))


def traceless(v):
    v = np.array(v, dtype=float)
    v[:3] -= v[:3].sum(axis=0) / 3.0
    return v


@pytest.fixture(scope="module")
def disc():
    return discretize(resolve(load_scene(overrides=COARSE)).geometry)


# ---------------------------------------------------------------- closure


def test_bordered_solve_is_the_dense_bordered_system():
    rng = np.random.default_rng(1)
    n, k = 30, 3
    nz = 2 + k
    Q = rng.standard_normal((n, n))
    A = Q @ Q.T + n * np.eye(n)
    r_a, R = rng.standard_normal(n), rng.standard_normal((n, nz))
    a_dense, b_dense, c_dense = rng.standard_normal(n), rng.standard_normal(nz), 0.7
    a2, b2 = rng.standard_normal(n), rng.standard_normal(nz)  # a second dense row, scalar c
    a_sparse = sp.random(k, n, density=0.2, random_state=3, format="csr") + sp.eye(k, n)
    b_sparse, c_sparse = rng.standard_normal((k, nz)), rng.standard_normal(k)
    ua, U = np.linalg.solve(A, r_a), np.linalg.solve(A, R)
    z = bordered_solve(ua, U, [(a_dense, b_dense, c_dense), (a2, b2, -1.3), (a_sparse, b_sparse, c_sparse)])
    big = np.block([[A, -R], [np.vstack([a_dense, a2, a_sparse.toarray()]), np.vstack([b_dense, b2, b_sparse])]])
    ref = np.linalg.solve(big, np.concatenate([r_a, [c_dense, -1.3], c_sparse]))
    np.testing.assert_allclose(z, ref[n:], rtol=0, atol=1e-10 * np.abs(ref[n:]).max())
    np.testing.assert_allclose(ua + U @ z, ref[:n], rtol=0, atol=1e-10 * np.abs(ref[:n]).max())


def test_entry_points_linear_and_quadratic_overlap():
    rng = np.random.default_rng(2)
    n_along = 15
    phi = np.sort(rng.uniform(-1.0, 1.0, (4, n_along)), axis=1)  # non-uniform, increasing
    phi[:, 0] = -1.0
    true0 = np.array([-0.31, 0.2, 0.0, 0.0])
    d = np.empty((4, n_along))
    d[0] = 3.0 * (phi[0] - true0[0])  # linear: closed after φ0 (to the end)
    d[1] = 2.5 * (phi[1] - true0[1])
    a, b = -0.4, 0.5  # quadratic: closed on (a, b)
    d[2] = -(phi[2] - a) * (phi[2] - b)
    d[3] = -1.0 - phi[3] ** 2  # never closed
    phi0, E = entry_points(d.ravel(), phi)
    assert E.shape == (4, 4 * n_along)
    np.testing.assert_allclose(phi0[:2], true0[:2], rtol=0, atol=1e-14)
    # the quadratic: φ0 between the last open and the first closed point, near a (linear interpolation)
    k = np.argmax(d[2] > 0)
    assert phi[2, k - 1] <= phi0[2] <= phi[2, k]
    h = phi[2, k] - phi[2, k - 1]
    assert abs(phi0[2] - a) <= h**2 / (b - a) + 1e-14
    # the crossing of the quadratic's chord, by hand
    chord0 = phi[2, k - 1] - d[2, k - 1] * h / (d[2, k] - d[2, k - 1])
    assert phi0[2] == pytest.approx(chord0, abs=1e-14)
    assert math.isnan(phi0[3]) and E[3].nnz == 0
    # E interpolates at φ0: it reproduces a linear field of φ on every line in contact
    p, q = 0.37, -1.9
    v = (p + q * phi).ravel()
    np.testing.assert_allclose((E @ v)[:3], p + q * phi0[:3], rtol=0, atol=1e-13)
    np.testing.assert_allclose(E.sum(axis=1).A1[:3], 1.0, atol=1e-14)
    # each row touches exactly the last open and the first closed point of its line
    for line in range(3):
        kk = np.argmax(d[line] > 0)
        assert sorted(E[line].indices) == [line * n_along + kk - 1, line * n_along + kk]


def test_entry_point_outside_the_sector_is_a_scope_error():
    phi = np.tile(np.linspace(-1, 1, 6), (2, 1))
    d = np.vstack([phi[0] - 0.3, np.ones(6)])  # line 1 closed at its first point
    with pytest.raises(ScopeError):
        entry_points(d.ravel(), phi)


# ---------------------------------------------------------------- accelerate


def linear_contraction(n, rho, seed=0):
    rng = np.random.default_rng(seed)
    Q = np.linalg.qr(rng.standard_normal((n, n)))[0]
    lam = np.r_[np.linspace(0.0, 0.5 * rho, n - 1), rho]
    M = Q @ np.diag(lam) @ Q.T
    b = rng.standard_normal(n)
    return M, b, np.linalg.solve(np.eye(n) - M, b)


def iterate(acc, M, b, x0, steps):
    x, errors = x0, []
    for _ in range(steps):
        x = acc.update(x, M @ x + b)
        errors.append(x)
    return errors


def test_plain_iteration_converges_at_the_spectral_radius():
    M, b, xs = linear_contraction(8, 0.8)
    xs_list = iterate(Anderson(0), M, b, np.zeros(8), 60)
    err = [np.linalg.norm(x - xs) for x in xs_list]
    assert err[-1] / err[-2] == pytest.approx(0.8, rel=1e-6)
    # the plain iterate is g(x) itself
    x = np.arange(8.0)
    np.testing.assert_array_equal(Anderson(0).update(x, M @ x + b), M @ x + b)


@pytest.mark.parametrize("depth", [8, 12])
def test_anderson_solves_a_linear_map_in_n_plus_2_iterations(depth):
    n = 8
    M, b, xs = linear_contraction(n, 0.95, seed=4)
    xs_list = iterate(Anderson(depth), M, b, np.zeros(n), n + 2)
    assert np.linalg.norm(xs_list[-1] - xs) < 1e-10 * np.linalg.norm(xs)
    # and far faster than the plain iteration (0.95^10 ≈ 0.6)
    plain = iterate(Anderson(0), M, b, np.zeros(n), n + 2)
    assert np.linalg.norm(plain[-1] - xs) > 0.1 * np.linalg.norm(xs)


def test_anderson_reset_forgets_the_differences():
    M, b, _ = linear_contraction(5, 0.9)
    acc = Anderson(3)
    iterate(acc, M, b, np.ones(5), 3)
    acc.reset()
    x = np.arange(5.0)
    np.testing.assert_array_equal(acc.update(x, M @ x + b), M @ x + b)  # no differences: the plain step


def test_estimated_error_of_a_geometric_sequence():
    rho, xstar, scale = 0.6, 1.0, 2.0
    x = [xstar + rho**k for k in range(40)]
    for k in (5, 12, 20):
        # changes relative to a fixed scale: the estimate is exactly the error left
        change, previous = abs(x[k] - x[k - 1]) / scale, abs(x[k - 1] - x[k - 2]) / scale
        rate, left = estimated_error(change, previous, True)
        assert rate == pytest.approx(rho, rel=1e-9)  # (the differences of x lose digits of x* = 1)
        assert left == pytest.approx(abs(x[k] - xstar) / scale, rel=1e-8)
        # normalised as in the code (by the new iterate): the same to O(ρ^k)
        change, previous = abs(x[k] - x[k - 1]) / abs(x[k]), abs(x[k - 1] - x[k - 2]) / abs(x[k - 1])
        rate, left = estimated_error(change, previous, True)
        assert left == pytest.approx(abs(x[k] - xstar) / abs(x[k]), rel=3 * rho ** (k - 1))
    assert estimated_error(1e-3, 2e-3, False) == (1.0, math.inf)
    assert estimated_error(2e-3, 1e-3, True) == (2.0, math.inf)  # growing changes: nothing is bounded


def test_small_enough():
    assert small_enough(1e-3, 0.9e-6, 1e-6)
    assert not small_enough(1e-3, 1.1e-6, 1e-6)
    assert small_enough(0.9e-8, math.inf, 1e-6)  # change far below the tolerance, at ρ ≈ 1
    assert not small_enough(1.1e-8, math.inf, 1e-6)


# ---------------------------------------------------------------- energy on prescribed fields


def prescribed(phi):
    """Θ, e, e^v (smooth in φ, e and e^v traceless) at the angles phi."""
    theta = 1e-3 * (2.0 + np.sin(3 * phi))
    A = traceless([[0.01], [-0.004], [0.002], [0.003], [-0.006], [0.005]])
    B = traceless([[0.002], [0.006], [-0.001], [0.001], [0.002], [-0.004]])
    e = A * np.cos(phi) + B * phi
    ev = 0.5 * A * np.sin(2 * phi) + B * phi**2
    return theta, e, ev


def test_stored_energy_out_by_hand(disc):
    pts = disc.points
    theta, e, ev = prescribed(pts.phi)
    rb = resolve(load_scene(overrides=COARSE)).rubber
    W = (
        0.5 * rb.bulk_modulus * theta**2
        + rb.shear_modulus * ddot(e, e)
        + rb.viscous_shear_modulus * ddot(e - ev, e - ev)
    )
    phi_nodes = disc.sector.phi
    last = pts.phi > phi_nodes[-2]  # the points of the last element layer, found from their angles
    assert last.sum() == pts.outlet.size
    expected = 2.0 * (W[last] @ pts.dx[last]) / (phi_nodes[-1] - phi_nodes[-2])  # half model: ×2
    assert disc.mirror == 2.0
    assert energy.stored_energy_out(disc, rb, theta, e, ev) == pytest.approx(expected, rel=1e-12)
    assert expected > 0


def test_stored_energy_out_is_zero_on_a_ring():
    ring = discretize(resolve(load_scene(overrides=COARSE[:3] + ["mesh.full_revolution=true"])).geometry)
    theta, e, ev = prescribed(ring.points.phi)
    assert energy.stored_energy_out(ring, RUBBER, theta, e, ev) == 0.0


def test_stress_power_of_fields_linear_in_phi(disc):
    pts = disc.points
    phi = pts.phi
    th0, th1 = 2e-3, -1.5e-3
    A0 = traceless([0.01, -0.004, 0.002, 0.003, -0.006, 0.005])[:, None]
    A1 = traceless([0.002, 0.006, -0.001, 0.001, 0.002, -0.004])[:, None]
    theta, e = th0 + th1 * phi, A0 + A1 * phi
    ev = 0.3 * A0 * np.sin(phi) + A1 * phi**2
    K, G, Gs = RUBBER.bulk_modulus, RUBBER.shear_modulus, RUBBER.viscous_shear_modulus
    # ∂Θ/∂φ = θ1, ∂e/∂φ = A1 exactly; quadrature over all points
    density = K * theta * th1 + ddot(2 * G * e + 2 * Gs * (e - ev), A1)
    expected = disc.mirror * float(density @ pts.dx)
    assert energy.stress_power(disc, RUBBER, theta, e, ev) == pytest.approx(expected, rel=1e-10)


def test_dissipated_power_sums_the_rows(disc):
    pts = disc.points
    density_pts = 1.0 + pts.phi**2 + 0.1 * np.arange(pts.dx.size) / pts.dx.size  # at every point
    density_rows = density_pts[pts.rows]
    expected = disc.mirror * float(density_pts @ pts.dx)
    assert energy.dissipated_power(disc, density_rows) == pytest.approx(expected, rel=1e-12)


def test_heat_source_by_hand(disc):
    pts = disc.points
    _, e, ev = prescribed(pts.phi)
    omega = 53.3
    S = 2 * RUBBER.viscous_shear_modulus * (e - ev)
    sigma_v = np.sqrt(1.5 * ddot(S, S))
    lam = np.sqrt(1.0 + ddot(ev, ev) / 3.0)
    f = RUBBER.b_over_omega * sigma_v**RUBBER.flow_exponent_m / (lam - 1 + RUBBER.epsilon0) ** RUBBER.flow_exponent_n
    point_density = (omega * f * ddot(S, S)).reshape(disc.basis.dx.shape)
    dx = disc.basis.dx
    expected = np.array([np.dot(point_density[i], dx[i]) / dx[i].sum() for i in range(dx.shape[0])]) * 1e6
    np.testing.assert_allclose(energy.heat_source(disc, RUBBER, e, ev, omega), expected, rtol=1e-8)


def test_row_derivative_exact_for_quadratics_first_order_at_ends():
    rng = np.random.default_rng(5)
    phi = np.sort(rng.uniform(0, 1, (3, 12)), axis=1)
    c0, c1, c2 = 0.3, -1.2, 2.5
    f = c0 + c1 * phi + c2 * phi**2
    d = energy.row_derivative(f, phi)
    np.testing.assert_allclose(d[:, 1:-1], c1 + 2 * c2 * phi[:, 1:-1], rtol=0, atol=1e-10)
    # the ends: one-sided differences, = the derivative at the midpoint of the end interval
    np.testing.assert_allclose(d[:, 0], c1 + c2 * (phi[:, 0] + phi[:, 1]), rtol=0, atol=1e-10)
    np.testing.assert_allclose(d[:, -1], c1 + c2 * (phi[:, -1] + phi[:, -2]), rtol=0, atol=1e-10)
    # (6, rows, n) arrays: along the last axis, per component
    g = np.stack([f, 2 * f])
    np.testing.assert_allclose(energy.row_derivative(g, phi)[1], 2 * d, rtol=1e-14)


def test_contact_forces_by_hand(disc):
    t = disc.tread
    rng = np.random.default_rng(6)
    p_n, p_t2 = rng.uniform(0, 2, t.w.size), rng.uniform(-0.3, 0.3, t.w.size)
    u = 0.5 * rng.standard_normal(disc.n_dofs)
    Rd = disc.geometry.drum.radius
    y = (disc.interpolation @ u).reshape(3, -1)
    y1, y2 = t.x1 + y[0], t.x2 + y[1]
    out = energy.contact_forces(disc, p_n, p_t2, u)
    m = 2.0
    assert out["load"] == pytest.approx(m * sum(t.w * p_n), rel=1e-12)
    assert out["drum_force"] == pytest.approx(m * sum(t.w * p_t2), rel=1e-12)
    assert out["torque"] == pytest.approx(m * sum(t.w * (p_n * y2 * (1 + y1 / Rd) + p_t2 * y1)), rel=1e-10)
    assert out["axle_force_x2"] == pytest.approx(m * sum(t.w * (p_n * t.x2 / Rd + p_t2)), rel=1e-10)


# ---------------------------------------------------------------- active set


def test_initial_active_set_by_hand(disc):
    t, tire = disc.tread, disc.geometry.tire
    R0, Rd = tire.outer_radius, disc.geometry.drum.radius
    assert np.all(t.x1 > 0)  # a sector: no far-side points
    g = -(t.x2**2) / (2 * R0) - t.x2**2 / (2 * Rd)
    expected = g + 0.01 * (R0 - tire.inner_radius) > 0
    assert 0 < expected.sum() < expected.size
    np.testing.assert_array_equal(initial_active_set(disc), expected)


def test_set_history_repeats():
    h = SetHistory()
    a, b = np.array([True, False, True]), np.array([True, True, False])
    assert not h.repeats(a)
    assert not h.repeats(b)
    assert h.repeats(a.copy())
    assert h.repeats(b)
    assert not h.repeats(np.array([False, False, False]))


def test_load_row_is_the_load_condition(disc):
    rng = np.random.default_rng(7)
    t = disc.tread
    R0, Rd = disc.geometry.tire.outer_radius, disc.geometry.drum.radius
    g = -(t.x2**2) / (2 * R0) - t.x2**2 / (2 * Rd)
    Wn = 2000.0 * t.w * (rng.uniform(size=t.w.size) > 0.4)
    target = 11500.0
    a, b, c = load_row(disc, Wn, target)
    for _ in range(3):
        u, u0 = rng.standard_normal(disc.n_dofs), rng.uniform(0, 2)
        load = 2.0 * np.sum(Wn * (g + u0 - disc.normal @ u))
        assert a @ u + b * u0 - c == pytest.approx(load - target, abs=1e-9 * target)


def test_static_not_converged_raises_or_is_marked():
    from skroll.static import solve_static

    with pytest.raises(ContactNotConverged, match="max_iterations") as err:
        solve_static(load_scene(overrides=COARSE + ["solver.max_iterations=1"]))
    assert isinstance(err.value, NotConverged) and len(err.value.history) == 1
    # kept: after 2 iterations (after 1 the approach is still beyond the small-strain scope check)
    kept = solve_static(load_scene(overrides=COARSE + ["solver.max_iterations=2", "static.keep_unconverged=true"]))
    assert kept["converged"] is False and "max_iterations" in kept["reason"]


def test_rolling_not_converged_raises_or_is_marked():
    from skroll.rolling import RollingNotConverged, solve_rolling

    sc = COARSE + ["rolling.max_iterations=2"]
    with pytest.raises(RollingNotConverged) as err:
        solve_rolling(load_scene(overrides=sc))
    assert isinstance(err.value, NotConverged) and len(err.value.history) == 2
    kept = solve_rolling(load_scene(overrides=sc + ["rolling.keep_unconverged=true"]))
    assert kept["converged"] is False and "max_iterations" in kept["reason"]


# ---------------------------------------------------------------- material


def test_rubber_from_scene():
    values = {
        "bulk_modulus": 101.0,
        "shear_modulus": 2.1,
        "viscous_shear_modulus": 1.7,
        "flow_exponent_m": 1.2,
        "flow_exponent_n": 0.8,
        "b_over_omega": 0.2,
        "epsilon0": 0.03,
    }
    rb = resolve(load_scene(overrides={f"rubber.{k}": v for k, v in values.items()})).rubber
    for k, v in values.items():
        assert getattr(rb, k) == v
    default = resolve(load_scene()).rubber
    assert (default.bulk_modulus, default.shear_modulus, default.viscous_shear_modulus) == (108.0, 3.9, 3.2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        rb.shear_modulus = 1.0  # frozen


def test_material_functions_by_hand():
    rng = np.random.default_rng(8)
    eps = 0.01 * rng.standard_normal((6, 5))
    ev = traceless(0.01 * rng.standard_normal((6, 5)))
    K, G, Gs = RUBBER.bulk_modulus, RUBBER.shear_modulus, RUBBER.viscous_shear_modulus
    theta = eps[0] + eps[1] + eps[2]
    one = np.array([1.0, 1, 1, 0, 0, 0])[:, None]
    e = eps - theta / 3 * one
    W = 0.5 * K * theta**2 + G * ddot(e, e) + Gs * ddot(e - ev, e - ev)
    np.testing.assert_allclose(material.strain_energy(theta, e, ev, RUBBER), W, rtol=1e-13)
    np.testing.assert_allclose(material.deviatoric_stress(e, ev, RUBBER), 2 * G * e + 2 * Gs * (e - ev), rtol=1e-13)
    np.testing.assert_allclose(material.stress(eps, e, RUBBER), K * theta * one + 2 * G * e, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(
        material.stress(eps, np.zeros_like(eps), RUBBER), K * theta * one + 2 * (G + Gs) * e, rtol=1e-12, atol=1e-14
    )
    # a given volumetric strain replaces tr ε
    np.testing.assert_allclose(
        material.stress(eps, e, RUBBER, volumetric_strain=0.5 * theta),
        0.5 * K * theta * one + 2 * G * e,
        rtol=1e-12,
        atol=1e-14,
    )


# ---------------------------------------------------------------- tensor


def test_element_mean_by_hand():
    rng = np.random.default_rng(9)
    values, dx = rng.standard_normal((6, 4, 3)), rng.uniform(0.1, 1.0, (4, 3))
    expected = np.empty((6, 4))
    for c in range(6):
        for i in range(4):
            expected[c, i] = sum(values[c, i, q] * dx[i, q] for q in range(3)) / sum(dx[i])
    np.testing.assert_allclose(element_mean(values, dx), expected, rtol=1e-13)

"""Row march of the viscous strain: exact and reference solutions, order, stiffness, objectivity.

Timing (not a test): ``python tests/test_rows.py`` marches 50 000 rows × 200
steps of the default scene with both integrators and prints the times.
"""

import logging
import time
from dataclasses import replace

import numpy as np
import pytest
from conftest import PAPER_RUBBER
from scipy.integrate import solve_ivp

from skroll.numerics import material, rows
from skroll.numerics.tensor import to_cartesian, to_cylindrical, to_tensor, to_voigt

# a deviatoric strain amplitude of norm 0.03 (shear and normal components)
A1 = np.array([0.0068, -0.0161, 0.0093, 0.0039, 0.0023, 0.0116])
A1 = 0.03 * A1 / np.sqrt(material.double_dot(A1, A1))
A2 = np.array([0.0, 0.0, 0.0, 0.02, -0.01, 0.0])


def bump(phi, amplitude=A1, centre=0.0):
    """e(φ) = A exp(−((φ − φc)/0.1)²), (6, len(phi))."""
    return amplitude[:, None] * np.exp(-(((np.asarray(phi) - centre) / 0.1) ** 2))


def sector(h):
    """Angles from −π/3 to π/3 at steps ≈ h."""
    return np.linspace(-np.pi / 3, np.pi / 3, int(round(2 * np.pi / 3 / h)) + 1)


def reference(phi, e, rubber, rtol=1e-10):
    """e^v of one row by solve_ivp(Radau) on each linear piece, from the fictitious first point."""
    ph = np.r_[2 * phi[0] - phi[1], phi]
    ee = np.c_[np.zeros(6), e]
    ev, out = np.zeros(6), []
    for k in range(1, len(ph)):
        a, h, e0, de = ph[k - 1], ph[k] - ph[k - 1], ee[:, k - 1], ee[:, k] - ee[:, k - 1]
        sol = solve_ivp(
            lambda t, y, a=a, h=h, e0=e0, de=de: material.viscous_rate(e0 + (t - a) / h * de, y, rubber),
            (a, a + h),
            ev,
            method="Radau",
            rtol=rtol,
            atol=1e-16,
        )
        ev = sol.y[:, -1]
        out.append(ev)
    return np.array(out).T


def march_row(e, phi, rubber, integrator, **kw):
    """rows.march on a single row: (6, n_phi)."""
    ev, info = rows.march(e[:, None], phi[None], rubber, integrator, **kw)
    return ev[:, 0], info


def relative_error(ev, ref):
    return np.sqrt(material.double_dot(ev - ref, ev - ref)).max() / np.sqrt(material.double_dot(ref, ref)).max()


def refine(phi, e, r):
    """The same piecewise-linear strain on points with r − 1 extra points inside each step."""
    t = np.arange(r) / r
    fine = np.r_[(phi[:-1, None] + t * np.diff(phi)[:, None]).ravel(), phi[-1]]
    return fine, np.stack([np.interp(fine, phi, c) for c in e])


def observed_order(h, err):
    return np.polyfit(np.log(h), np.log(err), 1)[0]


def test_esdirk4_table_order_stage_order_and_l_stability():
    A, c = rows.ESDIRK4_A, rows.ESDIRK4_C
    b = A[-1]
    assert np.allclose(A.sum(axis=1), c, atol=1e-15)
    conditions = [
        b.sum() - 1,
        b @ c - 1 / 2,
        b @ c**2 - 1 / 3,
        b @ A @ c - 1 / 6,
        b @ c**3 - 1 / 4,
        b @ (c * (A @ c)) - 1 / 8,
        b @ A @ c**2 - 1 / 12,
        b @ A @ A @ c - 1 / 24,
    ]
    assert np.allclose(conditions, 0.0, atol=1e-14)
    assert np.allclose((A @ c)[1:], c[1:] ** 2 / 2, atol=1e-15)  # stage order 2
    # L-stability: the stability function R(z) = 1 + z bᵀ(I − zA)⁻¹1 decays like 1/|z|
    for z in (-1e3, -1e5, -1e7):
        R = 1 + z * b @ np.linalg.solve(np.eye(6) - z * A, np.ones(6))
        assert abs(R) < 10 / abs(z)


def test_rk4_limit_is_the_real_stability_boundary():
    z = -rows.RK4_STABILITY_LIMIT
    assert abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24 - 1) < 1e-4


def rk4_six_components(e, phi, rubber):
    """The paper's scheme written literally on the six components (docs/model.md §4)."""
    ph = np.r_[2 * phi[0] - phi[1], phi]
    ee = np.c_[np.zeros(6), e]
    ev, out = np.zeros(6), []

    def F(v, strain):
        return material.viscous_rate(strain, v, rubber)

    for k in range(1, len(ph)):
        h, e0, e1 = ph[k] - ph[k - 1], ee[:, k - 1], ee[:, k]
        em = 0.5 * (e0 + e1)
        k1 = F(ev, e0)
        k2 = F(ev + h / 2 * k1, em)
        k3 = F(ev + h / 2 * k2, em)
        k4 = F(ev + h * k3, e1)
        ev = ev + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(ev)
    return np.array(out).T


def test_rk4_is_the_paper_scheme_on_six_components():
    rng = np.random.default_rng(0)
    phi = np.cumsum(rng.uniform(0.005, 0.02, 80)) - 0.6
    e = bump(phi) + bump(phi, A2, 0.08)
    for rubber in (
        PAPER_RUBBER,
        replace(PAPER_RUBBER, epsilon0=1e-4),
        replace(PAPER_RUBBER, flow_exponent_m=2.0, flow_exponent_n=0.5),
    ):
        ev, _ = march_row(e, phi, rubber, "rk4")
        assert np.abs(ev - rk4_six_components(e, phi, rubber)).max() < 1e-15


# --- linear Maxwell flow: m = n = 0, de^v/dφ = λ (e − e^v), λ = 2 G* B/ω ---------------------------

MAXWELL = replace(PAPER_RUBBER, flow_exponent_m=0.0, flow_exponent_n=0.0, b_over_omega=5.0)  # λ = 32 rad⁻¹


def maxwell_exact(phi, e, lam):
    """Exact e^v for e linear on each step: D = e − e^v, D' = Δ/h − λ D."""
    ph = np.r_[2 * phi[0] - phi[1], phi]
    ee = np.c_[np.zeros(6), e]
    D, out = np.zeros(6), []
    for k in range(1, len(ph)):
        h, decay = ph[k] - ph[k - 1], np.exp(-lam * (ph[k] - ph[k - 1]))
        D = D * decay + (ee[:, k] - ee[:, k - 1]) / h * (1 - decay) / lam
        out.append(ee[:, k] - D)
    return np.array(out).T


def test_maxwell_rk4_small_steps_exact():
    lam = 2 * 3.2 * 5.0
    rng = np.random.default_rng(1)
    phi = np.r_[-np.pi / 3, -np.pi / 3 + np.cumsum(rng.uniform(0.0005, 0.0015, 2200))]
    phi = phi[phi < np.pi / 3]
    e = bump(phi)
    ev, info = march_row(e, phi, MAXWELL, "rk4")
    assert relative_error(ev, maxwell_exact(phi, e, lam)) < 1e-8
    assert not info["rk4_stability_exceeded"]
    assert np.isclose(info["max_step_stiffness"], 0.0015 * lam, rtol=0.01)


@pytest.mark.parametrize("integrator", ["rk4", "implicit"])
def test_maxwell_order_four(integrator):
    lam = 2 * 3.2 * 5.0
    hs = np.array([0.02, 0.01, 0.005, 0.0025])
    errors = []
    for h in hs:
        phi = sector(h)
        e = bump(phi)
        errors.append(relative_error(march_row(e, phi, MAXWELL, integrator)[0], maxwell_exact(phi, e, lam)))
    assert 3.8 < observed_order(hs, errors) < 4.5
    assert errors[1] < (1e-5 if integrator == "implicit" else 2e-5)


# --- smooth nonlinear flow (m = n = 1) against Radau on the same piecewise-linear strain ---------------


@pytest.fixture(scope="module")
def smooth_case():
    """Coarse points 0.02 rad apart; a strain path in two directions keeps S^v away from 0,
    where σ_v^m S^v has a kink that would blur the observed order."""
    phi = np.arange(-np.pi / 3, np.pi / 3 + 1e-9, 0.02)
    e = bump(phi) + bump(phi, A2, 0.08)
    e[:, 0] = 0.0  # the fictitious first step then carries no strain under refinement
    return phi, e, reference(phi, e, PAPER_RUBBER)


def test_smooth_nonlinear_convergence_order_four(smooth_case):
    phi, e, ref = smooth_case
    factors = np.array([1, 2, 4, 8])
    errors = {"rk4": [], "implicit": []}
    marched = {}
    for r in factors:
        fine_phi, fine_e = refine(phi, e, r)
        for integrator in errors:
            ev, _ = march_row(fine_e, fine_phi, PAPER_RUBBER, integrator, newton_tol=1e-10)
            errors[integrator].append(relative_error(ev[:, ::r], ref))
            marched[integrator, r] = ev[:, ::r]
    h = 0.02 / factors
    assert 3.9 < observed_order(h, errors["rk4"]) < 4.3
    assert 3.6 < observed_order(h, errors["implicit"]) < 4.3
    # at element-sized steps (0.02 and 0.01) both are within 1e-4 of the reference and of each other
    for i, r in enumerate(factors[:2]):
        assert max(errors["rk4"][i], errors["implicit"][i]) < 1e-4
        assert relative_error(marched["implicit", r], marched["rk4", r]) < 1e-4


@pytest.mark.parametrize("h, tolerance", [(0.02, 2e-4), (0.01, 1e-5)])
def test_default_bump_implicit_agrees_with_rk4_and_reference(h, tolerance):
    """The representative history of docs/model.md §4 at element steps; S^v crosses 0 once here."""
    phi = sector(h)
    e = bump(phi)
    ref = reference(phi, e, PAPER_RUBBER)
    ev_rk4, info_rk4 = march_row(e, phi, PAPER_RUBBER, "rk4")
    ev_imp, info_imp = march_row(e, phi, PAPER_RUBBER, "implicit")
    assert not info_rk4["rk4_stability_exceeded"]
    assert relative_error(ev_imp, ev_rk4) < tolerance
    assert relative_error(ev_imp, ref) < tolerance / 2
    assert info_imp["newton_converged"] and info_imp["max_newton_sweeps"] <= 3


# --- stiff flow --------------------------------------------------------------------------------


def test_stiff_implicit_accurate_and_rk4_flagged(caplog):
    stiff = replace(PAPER_RUBBER, epsilon0=1e-4)
    phi = sector(0.02)
    e = bump(phi)
    ref = reference(phi, e, stiff)
    ev, info = march_row(e, phi, stiff, "implicit")
    assert info["max_step_stiffness"] > 4.0  # h λ well past RK4's 2.785
    assert relative_error(ev, ref) < 1e-3
    with caplog.at_level(logging.WARNING, logger="skroll"):
        _, info_rk4 = march_row(e, phi, stiff, "rk4")
    assert info_rk4["rk4_stability_exceeded"] and info_rk4["rows_beyond_rk4_limit"] == 1
    assert any("stability limit" in r.getMessage() for r in caplog.records)


def test_very_stiff_implicit_stays_bounded():
    """h λ in the hundreds: L-stability keeps e^v on the strain and the Newton iteration converges."""
    stiff = replace(PAPER_RUBBER, epsilon0=1e-6, b_over_omega=5.0)
    phi = sector(0.03)
    e = bump(phi, 3 * A1)
    ev, info = march_row(e, phi, stiff, "implicit")
    assert info["max_step_stiffness"] > 100 and info["newton_converged"]
    assert np.all(np.isfinite(ev))
    assert np.abs(ev - e).max() < 0.05 * np.abs(e).max()


def test_rk4_overflow_is_flagged():
    """B/ω = 1e4 on element-sized steps: rk4 overflows to NaN, and that counts as past the limit."""
    with np.errstate(all="ignore"):
        ev, info = march_row(bump(sector(0.02)), sector(0.02), replace(PAPER_RUBBER, b_over_omega=1e4), "rk4")
    assert not np.all(np.isfinite(ev))
    assert info["rk4_stability_exceeded"] and info["rows_beyond_rk4_limit"] == 1


# --- objectivity and frames --------------------------------------------------------------------


@pytest.mark.parametrize("integrator", ["rk4", "implicit"])
def test_zero_strain_gives_zero_viscous_strain(integrator):
    phi = np.tile(sector(0.01), (3, 1))
    for rubber in (PAPER_RUBBER, MAXWELL):
        ev, _ = rows.march(np.zeros((6,) + phi.shape), phi, rubber, integrator)
        assert np.all(ev == 0.0)


def test_to_cylindrical_is_q_transpose_t_q_and_inverts():
    rng = np.random.default_rng(2)
    v, phi = rng.normal(size=(6, 4, 5)), rng.uniform(-np.pi, np.pi, (4, 5))
    c, s = np.cos(phi), np.sin(phi)
    Q = np.array([[c, -s, 0 * c], [s, c, 0 * c], [0 * c, 0 * c, 1 + 0 * c]])  # columns e_r, e_φ, e_3
    QtTQ = np.einsum("ki...,kl...,lj...->ij...", Q, to_tensor(v), Q)
    assert np.allclose(to_cylindrical(v, phi), to_voigt(QtTQ))
    assert np.allclose(to_cartesian(to_cylindrical(v, phi), phi), v)
    # a radial unit stretch at φ = π/2 is ε22 in Cartesian components
    assert np.allclose(to_cartesian(np.array([1.0, 0, 0, 0, 0, 0]), np.pi / 2), [0, 1, 0, 0, 0, 0])


@pytest.mark.parametrize("integrator", ["rk4", "implicit"])
def test_axisymmetric_history_is_independent_of_the_row_offset(integrator):
    """Cylindrical components that follow the row (Cartesian ones turning with φ) give one e^v history."""
    offsets = np.array([0.0, 0.7, -2.1, 3.0])
    base = sector(0.01)
    phi = base[None] + offsets[:, None]
    e_cyl = bump(base) + bump(base, A2, 0.08)
    cartesian = to_cartesian(e_cyl[:, None, :], phi)
    ev, _ = rows.march(to_cylindrical(cartesian, phi), phi, PAPER_RUBBER, integrator)
    assert np.abs(ev - ev[:, :1]).max() < 1e-13 * np.abs(ev).max()
    # the Cartesian components of the same field would not be objective
    ev_cart, _ = rows.march(cartesian, phi, PAPER_RUBBER, integrator)
    assert np.abs(ev_cart - ev_cart[:, :1]).max() > 0.1 * np.abs(ev).max()


@pytest.mark.parametrize("integrator", ["rk4", "implicit"])
def test_many_rows_equal_each_row_alone(integrator):
    rng = np.random.default_rng(3)
    n_rows, n_phi = 7, 90
    phi = np.cumsum(rng.uniform(0.006, 0.02, (n_rows, n_phi)), axis=1) - 0.8
    e = np.stack(
        [rng.uniform(0.3, 1.5) * bump(p, A1 if i % 2 else A2, rng.uniform(-0.1, 0.1)) for i, p in enumerate(phi)],
        axis=1,
    )
    rubber = replace(PAPER_RUBBER, epsilon0=1e-3)
    ev, info = rows.march(e, phi, rubber, integrator, newton_tol=1e-10)
    for i in range(n_rows):
        alone, _ = rows.march(e[:, i : i + 1], phi[i : i + 1], rubber, integrator, newton_tol=1e-10)
        assert np.abs(ev[:, i] - alone[:, 0]).max() <= 1e-14 * np.abs(e).max()
    first = ev.copy()
    again, _ = rows.march(e, phi, rubber, integrator, out=ev, newton_tol=1e-10)
    assert again is ev and np.array_equal(again, first)


@pytest.mark.parametrize("integrator", ["rk4", "implicit"])
def test_march_dissipation_equals_the_flow_law_at_the_points(integrator):
    """The dissipation the march returns, from its own recurrences, against material's from e and e^v."""
    phi = np.tile(sector(0.01), (2, 1))
    e = np.stack([bump(phi[0]), 0.5 * bump(phi[1], A2, 0.05)], axis=1)
    for rubber in (PAPER_RUBBER, replace(PAPER_RUBBER, flow_exponent_m=2.0, flow_exponent_n=2.0, epsilon0=1e-3)):
        density = np.empty(phi.shape)
        ev, _ = rows.march(e, phi, rubber, integrator, dissipation=density)
        expected = material.dissipation_per_radian(e, ev, rubber)
        assert np.abs(density - expected).max() <= 1e-10 * expected.max()
        assert expected.max() > 0


def test_bad_input_is_refused():
    phi = sector(0.1)[None]
    with pytest.raises(ValueError):
        rows.march(np.zeros((6, 1, phi.shape[1])), phi[:, ::-1], PAPER_RUBBER)
    with pytest.raises(ValueError):
        rows.march(np.zeros((6, 1, 3)), phi, PAPER_RUBBER)
    with pytest.raises(ValueError):
        rows.march(np.zeros((6, 1, phi.shape[1])), phi, PAPER_RUBBER, integrator="euler")


def benchmark(n_rows=50_000, n_phi=200):
    """Time one march of each integrator on n_rows rows of the default scene."""
    rng = np.random.default_rng(0)
    phi = np.broadcast_to(np.linspace(-np.pi / 3, np.pi / 3, n_phi), (n_rows, n_phi))
    amplitude = rng.normal(size=(6, n_rows))
    amplitude[:3] -= amplitude[:3].mean(axis=0)
    amplitude *= 0.03 * rng.uniform(0.3, 1.5, n_rows) / np.sqrt(material.double_dot(amplitude, amplitude))
    shift = rng.uniform(-0.05, 0.05, (n_rows, 1))
    # φ-major storage, as the returned e^v: each step reads a contiguous slice
    e = np.empty((n_phi, 6, n_rows))
    for k in range(n_phi):
        e[k] = amplitude * np.exp(-(((phi[:, k] - shift[:, 0]) / 0.1) ** 2))
    e = np.moveaxis(e, 0, 2)
    results = {}
    for integrator in ("rk4", "implicit"):
        ev, _ = rows.march(e, phi, PAPER_RUBBER, integrator)
        wall, cpu = time.perf_counter(), time.process_time()
        ev, info = rows.march(e, phi, PAPER_RUBBER, integrator, out=ev)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        results[integrator] = ev.copy()
        print(
            f"{integrator}: {wall:.2f} s ({cpu:.2f} s CPU), max h·λ {info['max_step_stiffness']:.3f}, "
            f"Newton sweeps {info['newton_sweeps']} (worst stage {info['max_newton_sweeps']})"
        )
    print(
        f"max |implicit − rk4| / max |e^v| = "
        f"{np.abs(results['implicit'] - results['rk4']).max() / np.abs(results['rk4']).max():.1e}"
    )


if __name__ == "__main__":
    benchmark()


@pytest.mark.slow
def test_periodic_start_gives_the_long_time_limit():
    """A closed ring marched from its own end state equals many revolutions marched from rest."""
    from skroll.numerics.rows import march

    rubber = replace(PAPER_RUBBER, epsilon0=0.1)
    n = 120
    phi = np.linspace(-np.pi, np.pi, n, endpoint=False) + np.pi / n
    bump = np.exp(-((phi / 0.15) ** 2))
    e = np.array([0.02, -0.01, -0.01, 0.0, 0.0, 0.015])[:, None, None] * bump[None, None, :]
    revolutions = 12
    long_phi = (phi[None, :] + 2 * np.pi * np.arange(revolutions)[:, None]).reshape(1, -1)
    long_e = np.tile(e, (1, 1, revolutions))
    reference = march(long_e, long_phi, rubber)[0][:, :, -n:]
    ev_last = np.zeros((6, 1))
    for _ in range(40):
        ev = march(e, phi[None, :], rubber, start=(e[:, :, -1], ev_last))[0]
        ev_last = np.array(ev[:, :, -1])
    assert np.abs(ev - reference).max() < 1e-6 * np.abs(reference).max()

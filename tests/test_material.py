"""Bergström–Boyce rubber: invariants by hand, flow law, dissipation, stiffness, stress."""

from dataclasses import replace

import numpy as np
import pytest

from skroll.numerics import material
from skroll.numerics.tensor import to_tensor


def random_deviators(rng, n, size):
    v = rng.normal(size=(6, n))
    v[:3] -= v[:3].mean(axis=0)
    return size * v / np.sqrt(material.double_dot(v, v))


def test_double_dot_trace_deviator_against_full_tensors():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 6, 5))
    assert np.allclose(material.double_dot(a, b), np.einsum("ijp,ijp->p", to_tensor(a), to_tensor(b)))
    assert np.allclose(material.trace(a), np.einsum("iip->p", to_tensor(a)))
    dev = material.deviator(a)
    assert np.allclose(material.trace(dev), 0.0)
    assert np.allclose(to_tensor(dev), to_tensor(a) - np.einsum("p,ij->ijp", material.trace(a), np.eye(3)) / 3)


def test_stress_intensity_by_hand():
    # uniaxial deviator s·diag(2/3, −1/3, −1/3): von Mises stress |s|
    assert np.isclose(material.stress_intensity(np.array([2.0, -1.0, -1.0, 0, 0, 0]) / 3 * -5.0), 5.0)
    # pure shear S12 = τ: σ_v = √3 τ
    assert np.isclose(material.stress_intensity(np.array([0, 0, 0, 0, 0, 2.0])), 2.0 * np.sqrt(3.0))


def test_chain_stretch_by_hand():
    # shear e^v_12 = γ: e^v:e^v = 2γ², λ_ch = sqrt(1 + 2γ²/3)
    g = 0.03
    ev = np.array([0, 0, 0, 0, 0, g])
    assert np.isclose(material.chain_stretch(ev), np.sqrt(1 + 2 * g**2 / 3))
    # tr[(I + e^v)²]/3 for traceless diag(a, −a, 0): (1 + a)² + (1 − a)² + 1 = 3 + 2a²
    a = 0.05
    assert np.isclose(material.chain_stretch(np.array([a, -a, 0, 0, 0, 0])), np.sqrt((3 + 2 * a**2) / 3))
    # the excess λ_ch − 1 keeps its digits where the difference would not
    evev = 2e-12
    assert np.isclose(material.stretch_excess(evev), evev / 6, rtol=1e-9)


def test_flow_coefficient_by_hand(paper_rubber):
    S = np.array([0, 0, 0, 0, 0, 0.1])  # σ_v = 0.1 √3
    ev = np.array([0, 0, 0, 0.02, 0, 0])  # λ_ch − 1 = sqrt(1 + 2·0.02²/3) − 1
    excess = np.sqrt(1 + 2 * 0.02**2 / 3) - 1
    expected = 0.147 * (0.1 * np.sqrt(3)) ** 1.5 / (excess + 0.01) ** 2
    assert np.isclose(
        material.flow_coefficient(S, ev, replace(paper_rubber, flow_exponent_m=1.5, flow_exponent_n=2.0)), expected
    )


@pytest.mark.parametrize("m", [0.0, 0.5, 1.0, 2.0])
def test_flow_at_zero_stress_is_finite_and_zero(m, paper_rubber):
    rubber = replace(paper_rubber, flow_exponent_m=m)
    e = random_deviators(np.random.default_rng(1), 4, 0.03)
    with np.errstate(all="raise"):
        rate = material.viscous_rate(e, e, rubber)
        f = material.flow_coefficient(np.zeros((6, 4)), e, rubber)
        lam = material.relaxation_rate(e, e, rubber)
    assert np.all(rate == 0.0)
    if m > 0:
        assert np.all(f == 0.0)
    else:  # 0^0 = 1: the linear Maxwell flow keeps its coefficient at S = 0
        assert np.all(f > 0)
    assert np.all(np.isfinite(lam))


def test_dissipation_nonnegative_and_equal_to_stress_power(paper_rubber):
    rng = np.random.default_rng(2)
    e, ev = random_deviators(rng, 200, 0.05), random_deviators(rng, 200, 0.05) * rng.random(200)
    for rubber in (
        paper_rubber,
        replace(paper_rubber, flow_exponent_m=0.0, flow_exponent_n=0.0),
        replace(paper_rubber, epsilon0=1e-4),
    ):
        w = material.dissipation_per_radian(e, ev, rubber)
        S = material.viscous_stress(e, ev, rubber)
        assert np.all(w >= 0)
        assert np.allclose(w, material.double_dot(S, material.viscous_rate(e, ev, rubber)))


def jacobian_fd(e, ev, rubber, delta=1e-7):
    """∂(de^v/dφ)/∂e^v by central differences on the six components, (6, 6)."""
    J = np.empty((6, 6))
    for j in range(6):
        step = np.zeros(6)
        step[j] = delta
        J[:, j] = (material.viscous_rate(e, ev + step, rubber) - material.viscous_rate(e, ev - step, rubber)) / (
            2 * delta
        )
    return J


@pytest.mark.parametrize("epsilon0", [0.01, 1e-4])
def test_relaxation_rate_is_the_spectral_radius_of_the_flow_jacobian(epsilon0, paper_rubber):
    rubber = replace(paper_rubber, epsilon0=epsilon0)
    rng = np.random.default_rng(3)
    for _ in range(20):
        e = random_deviators(rng, 1, rng.uniform(0.01, 0.05))[:, 0]
        ev = random_deviators(rng, 1, rng.uniform(0.0, 0.04))[:, 0]
        radius = np.abs(np.linalg.eigvals(jacobian_fd(e, ev, rubber))).max()
        assert np.isclose(material.relaxation_rate(e, ev, rubber), radius, rtol=1e-5)


@pytest.mark.parametrize("m, n", [(1.0, 1.0), (0.0, 0.0), (2.0, 1.0)])
def test_relaxation_rate_along_S_and_the_m_plus_1_factor(m, n, paper_rubber):
    """The rate's derivative along S is −λ S; at e^v = 0 λ = (m + 1) 2G* f̃ (docs/model.md §3)."""
    rubber = replace(paper_rubber, flow_exponent_m=m, flow_exponent_n=n, epsilon0=1e-3)
    e = np.array([0.01, -0.02, 0.01, 0.005, -0.004, 0.012])
    G2 = 2 * rubber.viscous_shear_modulus
    for ev in (np.zeros(6), 0.4 * e):  # loading: e^v:S ≥ 0, the λ_ch term adds to λ
        S = G2 * (e - ev)
        delta = 1e-6
        along = (
            material.viscous_rate(e, ev + delta * S, rubber) - material.viscous_rate(e, ev - delta * S, rubber)
        ) / (2 * delta)
        lam = material.relaxation_rate(e, ev, rubber)
        assert np.allclose(along, -lam * S, rtol=1e-6, atol=1e-12)
    f0 = material.flow_coefficient(G2 * e, np.zeros(6), rubber)
    assert np.isclose(material.relaxation_rate(e, np.zeros(6), rubber), (m + 1) * G2 * f0)


def test_chain_stretch_term_of_the_stiffness_grows_as_epsilon0_shrinks(paper_rubber):
    e = np.array([0.01, -0.02, 0.01, 0.005, -0.004, 0.012])
    ev = 0.7 * e
    ratios = []
    for eps0 in (0.01, 1e-4):
        rubber = replace(paper_rubber, epsilon0=eps0)
        S = material.viscous_stress(e, ev, rubber)
        f = material.flow_coefficient(S, ev, rubber)
        ratios.append(material.relaxation_rate(e, ev, rubber) / (2 * 2 * 3.2 * f))
    assert 1.0 < ratios[0] < 1.05
    assert ratios[1] > 1.15


def test_stress_branches(paper_rubber):
    rng = np.random.default_rng(4)
    eps, ev = rng.normal(size=(6, 7)) * 0.01, random_deviators(rng, 7, 0.02)
    sigma = material.stress(eps, ev, paper_rubber)
    theta, e = material.trace(eps), material.deviator(eps)
    assert np.allclose(material.trace(sigma), 3 * 108.0 * theta)
    assert np.allclose(material.deviator(sigma), 2 * 3.9 * e + 2 * 3.2 * (e - ev))
    mean = np.full(7, 0.003)
    sigma_bbar = material.stress(eps, ev, paper_rubber, volumetric_strain=mean)
    assert np.allclose(material.trace(sigma_bbar), 3 * 108.0 * mean)
    # fully relaxed viscous branch (e^v = e): the equilibrium branch alone
    identity = np.array([1, 1, 1, 0, 0, 0])[:, None]
    assert np.allclose(material.stress(eps, e, paper_rubber), 108.0 * theta * identity + 2 * 3.9 * e)

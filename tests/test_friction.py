"""Coulomb return mapping along the tread lines (skroll/numerics/friction.py, docs/model.md §9):
closed forms and invariants.

Everything here is a line march on small arrays (no mesh, no solve): the whole file runs in well under a second.
"""

import numpy as np
import pytest

from skroll.numerics.friction import CYCLE_REPEATS, SlipState, friction_power, march_slip, slip_zones, tangent_weights
from skroll.numerics.traction import upstream_coupling

KT = 2000.0  # MPa/mm, the default tangential penalty


def one_line(g2, g3=None):
    """(2, 1, n) stick gap of one line from its components."""
    g3 = np.zeros_like(g2) if g3 is None else g3
    return np.stack([g2, g3])[:, None, :]


def test_linear_creep_constant_pressure_slides_where_the_trial_reaches_the_bound():
    """Constant p_n, trial creep g = c (φ − φ0), c a 2-vector.

    Sticking, p_t = kt c (φ − φ0) while kt |c| (φ − φ0) ≤ μ p_n: the slip starts at
    φ_s = φ0 + μ p_n/(kt |c|).  After it |p_t| = μ p_n along c, q = c (φ − φ0) − μ p_n ĉ/kt,
    each step slides |c| h and does the work μ p_n |c| h; the total work is μ p_n |q_exit|.
    """
    mu, p, c = 0.8, 0.5, np.array([0.00132, -0.00176])  # |c| = 0.0022 mm/rad: φ_s − φ0 = 0.0909…, between points
    phi0, phi = -0.1, np.linspace(-0.1, 0.1, 201)
    g = c[:, None, None] * (phi - phi0)[None, None, :]
    p_n = np.full((1, phi.size), p)
    out, _ = march_slip(g, p_n, mu, KT)
    phi_s = phi0 + mu * p / (KT * np.linalg.norm(c))
    stick = phi <= phi_s
    assert np.array_equal(out.sliding[0], ~stick)
    np.testing.assert_allclose(out.p_t[:, 0, stick], KT * g[:, 0, stick], rtol=1e-14)
    assert np.all(out.q[:, 0, stick] == 0)
    s = ~stick
    chat = c / np.linalg.norm(c)
    np.testing.assert_allclose(out.p_t[:, 0, s], mu * p * chat[:, None] * np.ones(s.sum()), rtol=1e-12)
    np.testing.assert_allclose(out.q[:, 0, s], g[:, 0, s] - (mu * p / KT) * chat[:, None], rtol=1e-9, atol=1e-15)
    h = phi[1] - phi[0]
    np.testing.assert_allclose(out.work[0, s][1:], mu * p * np.linalg.norm(c) * h, rtol=1e-9)
    np.testing.assert_allclose(out.work.sum(), mu * p * np.linalg.norm(out.q[:, 0, -1]), rtol=1e-12)
    zones = slip_zones(phi[None], p_n > 0, out.sliding, utilization=out.utilization)
    np.testing.assert_allclose(zones.transition, [phi_s], rtol=0, atol=1e-12)
    assert (zones.entry[0], zones.exit[0]) == (phi[0], phi[-1])
    np.testing.assert_allclose(zones.fraction, [s.mean()])


@pytest.mark.parametrize("psi", [0.2, 0.6, 1.5])
def test_brush_model_parabolic_pressure_transition_and_force(psi):
    """Brush model: rigid carcass, bristles of stiffness kt per unit area, creep σ, p_n = p0 (1 − (x/a)²).

    With ξ = a − x the distance from the leading edge (ξ ∈ [0, 2a], the flow direction),
    p_n = p0 ξ (2a − ξ)/a² and the adhesion deflection is σ ξ.  The bristle sticks while
    kt σ ξ ≤ μ p_n, i.e. kt σ ≤ μ p0 (2a − ξ)/a², up to

        ξ_s = 2a (1 − ψ),   ψ = kt σ a/(2 μ p0)        (x_s = a (2ψ − 1))

    and slides after it (μ p_n falls, the trial would grow): |p_t| = μ p_n.  ψ ≥ 1 slides
    from the leading edge on.  The force per unit width, F = ∫ p_t dx,

        F = kt σ ξ_s²/2 + (μ p0/a²) (4a³/3 − a ξ_s² + ξ_s³/3) = μ F_z (1 − (1 − ψ)³),

    F_z = 4 p0 a/3 (the classical brush formula, F = μ F_z for ψ ≥ 1).
    """
    a, p0, mu, kt = 50.0, 1.0, 1.0, 2.0
    sigma = 2 * mu * p0 * psi / (kt * a)
    xi = np.linspace(0.0, 2 * a, 2001)
    p_n = (p0 * xi * (2 * a - xi) / a**2)[None]
    out, _ = march_slip(one_line(sigma * xi), p_n, mu, kt)
    xs = 2 * a * max(1 - psi, 0.0)
    zones = slip_zones(xi[None], p_n > 0, out.sliding, utilization=out.utilization)
    np.testing.assert_allclose(zones.transition[0], max(xs, xi[1]), atol=1e-6)
    slide = out.sliding[0]
    np.testing.assert_allclose(np.abs(out.p_t[0, 0, slide]), mu * p_n[0, slide], rtol=1e-12)
    F = np.trapezoid(out.p_t[0, 0], xi)
    Fz = 4 * p0 * a / 3
    F_closed = kt * sigma * xs**2 / 2 + (mu * p0 / a**2) * (4 * a**3 / 3 - a * xs**2 + xs**3 / 3)
    np.testing.assert_allclose(F_closed, mu * Fz * (1 - (1 - min(psi, 1.0)) ** 3), rtol=1e-12)
    np.testing.assert_allclose(F, F_closed, rtol=1e-5)
    assert np.trapezoid(out.p_t[1, 0], xi) == 0.0


def random_case(seed, n_lines=7, n_along=60):
    rng = np.random.default_rng(seed)
    g = np.cumsum(rng.normal(0, 2e-4, (2, n_lines, n_along)), axis=2)
    p_n = np.maximum(rng.normal(0.3, 0.4, (n_lines, n_along)), 0.0)
    lo, hi = rng.integers(1, 20, n_lines), rng.integers(35, n_along, n_lines)
    k = np.arange(n_along)
    active = (k >= lo[:, None]) & (k < hi[:, None])  # one run per line, p_n = 0 points inside it
    return g, p_n, active


@pytest.mark.parametrize("seed", range(5))
def test_dissipation_nonnegative_and_coulomb_bound_on_random_data(seed):
    g, p_n, active = random_case(seed)
    out, _ = march_slip(g, p_n, 0.6, KT, active)
    assert out.sliding.any() and (~out.sliding & active).any()
    assert np.all(out.work >= 0.0)
    assert np.all(np.hypot(*out.p_t) <= 0.6 * p_n * (1 + 1e-12))  # stick: |p*| ≤ μ p_n; slip: = μ p_n
    # W = p_t · (q_k − q_(k−1)), q_(k−1) = 0 at an entry; sticking points keep q
    dq = np.diff(np.concatenate([np.zeros((2, g.shape[1], 1)), out.q * active], axis=2), axis=2)
    np.testing.assert_allclose(out.work, np.sum(out.p_t * dq, axis=0) * active, rtol=1e-7, atol=1e-16)
    stick = active & ~out.sliding
    assert np.all(dq[:, stick] == 0)
    assert np.all(out.p_t[:, ~active] == 0) and np.all(out.q[:, ~active] == 0)


def test_mu_inf_is_adhesion_bitwise():
    g, p_n, active = random_case(11)
    assert (active & (p_n == 0)).any()  # unloaded active points: inf·0 must not spoil them
    out, _ = march_slip(g, p_n, np.inf, KT, active)
    assert np.array_equal(out.p_t, KT * active * g)  # the rolling solve's own product (docs/model.md §5.3)
    assert np.all(out.q == 0) and np.all(out.work == 0) and not out.sliding.any()
    mixed, _ = march_slip(g, p_n, np.full(p_n.shape, np.inf), KT, active)
    assert np.array_equal(mixed.p_t, out.p_t)


def test_mu_to_zero_gives_zero_traction():
    g, p_n, active = random_case(12)
    out, _ = march_slip(g, p_n, 0.0, KT, active)
    assert np.all(out.p_t == 0) and np.all(out.work == 0)
    tiny, _ = march_slip(1e-14 * g, p_n, 0.0, KT, active)  # trials of 1e-11 MPa and less slide too
    assert np.all(tiny.p_t == 0) and tiny.sliding[np.hypot(*tiny.trial) > 0].all()
    np.testing.assert_allclose(out.q, g * active, rtol=0, atol=1e-18)  # everything slides with the drum
    small, _ = march_slip(g, p_n, 1e-9, KT, active)
    assert np.all(np.hypot(*small.p_t) <= 1e-9 * p_n * (1 + 1e-12))


def test_slip_reversal_passes_through_stick():
    """A trial that turns: g = c (φ − φ0) up to φ_p, then falling at the same rate, p_n constant.

    Forward slide up to φ_p (q = g_p − μ p_n/kt there); then q stays while the traction
    kt (g − q) falls from μ p_n to −μ p_n: a stick interval of 2 μ p_n/(kt c) in φ; then
    sliding backward with p_t = −μ p_n.
    """
    mu, p, c, h = 1.0, 0.4, 0.01, 1e-3
    phi = np.arange(0, 301) * h
    g = c * np.minimum(phi, 0.1) - c * np.maximum(phi - 0.1, 0.0)
    out, _ = march_slip(one_line(g), np.full((1, phi.size), p), mu, KT)
    pt, slide = out.p_t[0, 0], out.sliding[0]
    forward = np.flatnonzero(slide & (pt > 0))
    backward = np.flatnonzero(slide & (pt < 0))
    stick = np.flatnonzero(~slide & (phi > 0.1))
    assert forward.size and backward.size and stick.size
    assert forward.max() < stick.min() and stick.max() < backward.min()
    assert stick.max() - stick.min() + 1 == pytest.approx(2 * mu * p / (KT * c * h), abs=1)
    np.testing.assert_allclose(pt[stick], mu * p - KT * c * (phi[stick] - 0.1), rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(pt[backward], -mu * p, rtol=1e-12)


def test_tangent_is_the_derivative_of_the_local_return_map():
    g, p_n, active = random_case(3)
    out, _ = march_slip(g, p_n, 0.6, KT, active)
    tw = tangent_weights(out, g, KT)
    np.testing.assert_allclose(np.einsum("ij...,j...->i...", tw.D, g) + tw.p0, out.p_t, rtol=1e-12, atol=1e-14)
    loaded = active & (p_n > 0.05)
    for kind in (out.sliding & loaded, ~out.sliding & loaded):
        line, k = np.argwhere(kind)[0]
        eps = 1e-9
        for j in range(2):
            gp = g.copy()
            gp[j, line, k] += eps
            fd = (march_slip(gp, p_n, 0.6, KT, active)[0].p_t[:, line, k] - out.p_t[:, line, k]) / eps
            np.testing.assert_allclose(fd, tw.D[:, j, line, k], rtol=1e-4, atol=1e-3)
    line, k = np.argwhere(out.sliding & loaded)[0]
    n = out.trial[:, line, k] / np.hypot(*out.trial[:, line, k])
    D = tw.D[:, :, line, k]
    np.testing.assert_allclose(D @ n, 0, atol=1e-9 * KT)
    across = np.array([-n[1], n[0]])
    np.testing.assert_allclose(across @ D @ across, KT * 0.6 * p_n[line, k] / np.hypot(*out.trial[:, line, k]))
    assert np.all(tw.D[:, :, ~active] == 0)
    np.testing.assert_allclose(tw.diagonal[:, ~out.sliding & active], KT)
    w = np.random.default_rng(0).uniform(1, 2, p_n.shape)
    np.testing.assert_allclose(tangent_weights(out, g, KT, w).diagonal, tw.diagonal * w)


def test_a_partition_that_cycles_pins_its_flipping_points_and_reports_the_excess():
    g, p_n, active = random_case(4)
    a, state = march_slip(g, p_n, 0.6, KT, active)
    b, _ = march_slip(1.5 * g, p_n, 0.6, KT, active)
    flips = a.sliding != b.sliding
    assert flips.any() and (~flips & active).any()
    settled, state = march_slip(g, p_n, 0.6, KT, active, state)  # the same partition again: settled
    assert state.frozen is None and not state.cycled
    for _ in range(CYCLE_REPEATS):  # A, B, A, B, …: a cycle once A has come back often enough
        assert state.frozen is None
        _, state = march_slip(1.5 * g, p_n, 0.6, KT, active, state)
        _, state = march_slip(g, p_n, 0.6, KT, active, state)
    assert state.cycled and np.array_equal(state.pinned, flips)
    pushed, state2 = march_slip(1.5 * g, p_n, 0.6, KT, active, state)
    # the flipping points keep A's decision, the others decide as B would
    np.testing.assert_array_equal(pushed.sliding, np.where(flips, a.sliding, b.sliding))
    stuck = flips & ~a.sliding & active & b.sliding  # pinned to stick where the march would slide
    assert stuck.any() and np.any(pushed.excess[stuck] > 0)  # the cost is reported
    assert np.all(b.excess[active & ~b.sliding] <= 0)


def test_slip_zones_by_weight_and_friction_power():
    phi = np.tile(np.linspace(-0.2, 0.2, 9), (3, 1))
    active = np.zeros(phi.shape, bool)
    active[0, 2:7] = active[1, 1:8] = True  # line 2: no contact
    sliding = np.zeros(phi.shape, bool)
    sliding[0, 5:7] = True
    w = np.tile([1.0, 2, 1, 2, 1, 2, 1, 2, 1], (3, 1))
    z = slip_zones(phi, active, sliding, w)
    np.testing.assert_allclose(z.entry[:2], [phi[0, 2], phi[1, 1]])
    np.testing.assert_allclose(z.exit[:2], [phi[0, 6], phi[1, 7]])
    np.testing.assert_allclose(z.transition[:2], [phi[0, 5], np.nan])
    np.testing.assert_allclose(z.fraction[:2], [3 / 7, 0.0])
    assert np.isnan(z.entry[2]) and np.isnan(z.fraction[2])
    np.testing.assert_allclose(z.patch_fraction, 3 / (7 + 11))
    # nodal (trapezoidal) weights of a line of width b on radius R: w = b R δφ, power = b R Σ W
    b, R, work = 4.0, 300.0, np.random.default_rng(1).uniform(0, 1, phi.shape)
    h = phi[0, 1] - phi[0, 0]
    wn = b * R * h * np.where((np.arange(9) == 0) | (np.arange(9) == 8), 0.5, 1.0)
    np.testing.assert_allclose(friction_power(work, np.tile(wn, (3, 1)), phi), b * R * work.sum(), rtol=1e-12)


def _line_case(seed, n_lines, axial):
    """Parabolic pressure on tread lines, a growing creep with noise (and an axial one): (g, p_n, active, rng)."""
    rng = np.random.default_rng(seed)
    x = np.linspace(-1, 1, 30)
    p_n = np.tile(1.0 - x**2 + 0.01, (n_lines, 1))
    active = np.ones(p_n.shape, bool)
    active[:, :2] = active[:, -2:] = False
    g = np.zeros((2,) + p_n.shape)
    g[0] = 0.05 * (x + 1) + 0.01 * np.sin(7 * x) + 0.002 * rng.standard_normal(p_n.shape)
    if axial:
        g[1] = 0.03 * (x + 1) * np.arange(1, n_lines + 1)[:, None] / n_lines + 0.01 * np.cos(5 * x)
    return g, p_n, active, rng


def _linearised_and_differenced(g, p_n, active, d, kt):
    """(D d + Q d, D d, central difference of the march at its partition held, march, Q)."""
    out, _ = march_slip(g, p_n, 1.0, kt, active)
    tw = tangent_weights(out, g, kt)
    Q = upstream_coupling(out, tw.D, kt, np.ones(p_n.shape))
    eps = 1e-7
    fixed = SlipState(frozen=out.sliding, pinned=np.ones_like(out.sliding))  # the partition held
    fd = (march_slip(g + eps * d, p_n, 1.0, kt, active, fixed)[0].p_t
          - march_slip(g - eps * d, p_n, 1.0, kt, active, fixed)[0].p_t) / (2 * eps)  # fmt: skip
    local = np.einsum("ij...,j...->i...", tw.D, d)
    lin = local + (0.0 if Q is None else (Q @ d.reshape(-1)).reshape(d.shape))
    return lin, local, fd, out, Q


def test_upstream_coupling_completes_the_tangent_along_a_line():
    # circumferential gaps only: the local tangent plus the coupling of the sticking points to the
    # last slide upstream is the exact derivative of the march at a fixed partition (finite differences)
    g, p_n, active, rng = _line_case(3, 3, axial=False)
    d = np.zeros_like(g)
    d[0] = rng.standard_normal(p_n.shape) * active
    lin, local, fd, _, Q = _linearised_and_differenced(g, p_n, active, d, 50.0)
    assert Q is not None  # the case has sticking points after slides
    np.testing.assert_allclose(lin[0], fd[0], atol=1e-5 * np.abs(fd[0]).max())
    assert np.abs(local[0] - fd[0]).max() > 0.1 * np.abs(fd[0]).max()  # the local tangent alone misses it


def test_upstream_coupling_is_the_exact_derivative_in_2d():
    # both gap components: through a run of sliding points q_(k−1) moves across their sliding
    # direction too, so the coupling needs the recursion over the run (finite differences)
    g, p_n, active, rng = _line_case(5, 4, axial=True)
    d = rng.standard_normal(g.shape) * active
    lin, _, fd, out, _ = _linearised_and_differenced(g, p_n, active, d, 50.0)
    assert (out.sliding[:, 1:] & out.sliding[:, :-1]).any()  # runs of sliding points
    np.testing.assert_allclose(lin, fd, atol=1e-6 * np.abs(fd).max())

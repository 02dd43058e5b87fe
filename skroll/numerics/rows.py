"""Upwind march of the viscous strain along point rows (docs/model.md §4).

Along a point row with angles φ_k (rad), deviatoric strains e_k (cylindrical
components) and steps h_k = φ_k − φ_(k−1), the viscous strain obeys

    de^v/dφ = f̃ S^v = a (e(φ) − e^v),   a = 2 G* f̃ (rad^-1),

with e linear between consecutive points and a fictitious first point one
step before φ_0 where e = e^v = 0.

Two-coordinate form.  The rate is parallel to e(φ) − e^v, and over step k
e(φ) − e^v_(k−1) lies in span{d = e_(k−1) − e^v_(k−1), Δ = e_k − e_(k−1)}.
Hence every Runge–Kutta stage of the step is e^v_(k−1) + α d + β Δ, and

    dα/dφ = a (1 − α),   dβ/dφ = a (c − β),   c = (φ − φ_(k−1))/h_k,

where a depends on (α, β, c) only through |e − e^v|² and |e^v|², quadratic
forms in the products d:d, d:Δ, Δ:Δ, e:e, e:d, e:Δ (e = e_(k−1)).  The step
ends on e_k − e^v_k = p d + q Δ, from which d:d, e:e and e:d of the next step
follow; each step thus costs three double-dot products and a few 6-vector
operations, and the stages work on per-point scalars.  The result is the
same Runge–Kutta step as on the six components (equal to rounding, see the
tests).

Integrators.

* ``"rk4"``: the paper's scheme, one classical RK4 step per point step.  Its
  stability interval on the negative real axis ends at h λ = 2.785, λ the
  stiffness of the flow (``material.flow_stiffness``).  Past it the march may
  settle on a wrong answer rather than overflow, so the march reports
  max h λ and warns when it exceeds the limit.
* ``"implicit"`` (default): one step of ESDIRK4(3)6L[2]SA (Kennedy & Carpenter,
  NASA/TM-2016-219173, Table 16) per point step: order 4, stage order 2,
  L-stable, stiffly accurate, explicit first stage.  Each implicit stage
  Y = B + γh F(Y) is a return map: with T = e(c) − B the residual stress
  direction is fixed, e(c) − Y = x T, and x ∈ (0, 1] solves the scalar
  equation x (1 + γ h a(x)) = 1, by a bracketed Newton iteration per point.

Why this integrator, its error table and its cost: docs/numerics.md#row-integrator.

Rows are independent: a caller may split them across processes.
"""

import logging

import numpy as np

from . import material
from .tensor import double_dot

log = logging.getLogger(__name__)

# Root of z + z²/2 + z³/6 + z⁴/24 = 0: RK4 amplifies e^(−h λ) modes past h λ ≈ 2.7853.
RK4_STABILITY_LIMIT = 2.7853
RK4_FLAG_FRACTION = 0.8


def _esdirk4_table():
    """(A, c) of ESDIRK4(3)6L[2]SA (Kennedy & Carpenter 2016, Table 16); b = last row of A."""
    r2 = np.sqrt(2.0)
    g = 0.25
    c = np.array([0.0, 2 * g, (2 - r2) / 4, 5 / 8, 26 / 25, 1.0])
    A = np.zeros((6, 6))
    A[1, :2] = g
    A[2, 1] = (1 - r2) / 8
    A[3, 1:3] = (5 - 7 * r2) / 64, 7 * (1 + r2) / 32
    A[4, 1:4] = (-13796 - 54539 * r2) / 125000, (506605 + 132109 * r2) / 437500, 166 * (-97 + 376 * r2) / 109375
    A[5, 1:5] = (
        (1181 - 987 * r2) / 13782,
        47 * (-267 + 1783 * r2) / 273343,
        -16 * (-22922 + 3525 * r2) / 571953,
        -15625 * (97 + 376 * r2) / 90749876,
    )
    for i in range(2, 6):
        A[i, i] = g
    # the first column makes each row sum to its node c_i
    A[1:, 0] = c[1:] - A[1:, 1:].sum(axis=1)
    return A, c


ESDIRK4_A, ESDIRK4_C = _esdirk4_table()


def _constants(rubber):
    """(2G*, B/ω, m, n, ε0) of the flow law."""
    return (
        2.0 * rubber.viscous_shear_modulus,
        rubber.b_over_omega,
        rubber.flow_exponent_m,
        rubber.flow_exponent_n,
        rubber.epsilon0,
    )


def _norm2(frame, p, q):
    """|p d + q Δ|², clipped at 0 against rounding."""
    dd, dD, DD = frame[:3]
    return np.maximum(p * (p * dd + 2.0 * q * dD) + q * q * DD, 0.0)


def _strain_products(frame, c):
    """(|E|², E:d, E:Δ) of the strain E = e(c) = e_(k−1) + c Δ."""
    dd, dD, DD, ee, ed, eD = frame
    return ee + c * (2.0 * eD + c * DD), ed + c * dD, eD + c * DD


def _rate_factor(frame, p, q, c, law):
    """a = 2 G* f̃ at strain e(c) and viscous strain e(c) − (p d + q Δ)."""
    g2, b, m, n, eps0 = law
    D2 = _norm2(frame, p, q)
    EE, Ed, ED = _strain_products(frame, c)
    excess = material.stretch_excess(EE - 2.0 * (p * Ed + q * ED) + D2)
    return g2 * material.flow_law(g2 * np.sqrt(1.5 * D2), excess, b, m, n, eps0)


def _rk4_step(frame, a0, h, law, newton):
    """Classical RK4 on (α, β): k1 at (e^v_(k−1), e_(k−1)), k2, k3 at e_mid, k4 at e_k.

    A stage e^v_(k−1) + α d + β Δ at node c has e(c) − e^v = (1 − α) d + (c − β) Δ,
    and the slope (dα/dφ, dβ/dφ) = a (1 − α, c − β).
    """
    k1a, k1b = a0, 0.0
    a2, b2 = 0.5 * h * k1a, 0.5 * h * k1b
    f2 = _rate_factor(frame, 1.0 - a2, 0.5 - b2, 0.5, law)
    k2a, k2b = f2 * (1.0 - a2), f2 * (0.5 - b2)
    a3, b3 = 0.5 * h * k2a, 0.5 * h * k2b
    f3 = _rate_factor(frame, 1.0 - a3, 0.5 - b3, 0.5, law)
    k3a, k3b = f3 * (1.0 - a3), f3 * (0.5 - b3)
    a4, b4 = h * k3a, h * k3b
    f4 = _rate_factor(frame, 1.0 - a4, 1.0 - b4, 1.0, law)
    k4a, k4b = f4 * (1.0 - a4), f4 * (1.0 - b4)
    alpha = h / 6.0 * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
    beta = h / 6.0 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
    return 1.0 - alpha, 1.0 - beta, [], True


def _implicit_stage(frame, t0, t1, c, kappa, a_guess, law, tol, max_iter):
    """Solve the stage Y = B + κ F(Y) as e(c) − Y = x T, T = e(c) − B = t0 d + t1 Δ.

    g(x) = x (1 + κ a(x)) − 1 = 0 with a(x) = 2 G* (B/ω) (x σ_T)^m / (λ_ch(x) − 1 + ε0)^n,
    σ_T = 2 G* sqrt(3/2 |T|²) and |Y(x)|² = |E|² − 2 x E:T + x² |T|² (E = e(c));
    g(0) = −1 and g(1) ≥ 0, so a root lies in (0, 1].  Newton steps that leave
    the bracket [lo, hi] are replaced by bisection, which keeps the iteration
    safe where λ_ch hardening makes g non-monotone.  Returns (x, a at the
    last iterate, sweeps, converged).
    """
    g2, b, m, n, eps0 = law
    T2 = _norm2(frame, t0, t1)
    EE, Ed, ED = _strain_products(frame, c)
    # |Y(x)|²/3 = q0 + x (x q2 − q1), so λ_ch = sqrt(1 + q) and λ_ch − 1 = q / (λ_ch + 1)
    q0, q1, q2 = EE / 3.0, (2.0 / 3.0) * (t0 * Ed + t1 * ED), T2 / 3.0
    linear = m == 1 and n == 1  # the paper's law: no powers in the sweeps
    # κ a(x) = kappa_law x^m / (λ_ch − 1 + ε0)^n
    kappa_law = kappa * g2 * b * (g2 * np.sqrt(1.5 * T2)) ** (1 if linear else m)
    x = 1.0 / (1.0 + kappa * a_guess)
    lo, hi = 0.0, 1.0
    for sweep in range(1, max_iter + 1):
        xq = x * q2 - q1
        q = x * xq + q0
        stretch = np.sqrt(1.0 + q)
        den = q / (stretch + 1.0) + eps0
        kappa_a = kappa_law * x / den if linear else kappa_law * x**m / den**n
        g = x + x * kappa_a - 1.0
        # bracket the root: g(x) < 0 puts it above x, else below
        below = g < 0.0
        lo, hi = np.where(below, x, lo), np.where(below, hi, x)
        # g' = 1 + κ a (1 + x dlog a/dx), x dlog a/dx = m − n x (dλ_ch/dx)/(λ_ch − 1 + ε0)
        # and x dλ_ch/dx = x (x q2 − q1/2) / λ_ch
        dx = g / (1.0 + kappa_a * (1.0 + m - n * x * (xq + 0.5 * q1) / (stretch * den)))
        x_new = x - dx
        outside = (x_new <= lo) | (x_new > hi)
        if outside.any():
            x_new = np.where(outside, 0.5 * (lo + hi), x_new)
        # quadratic convergence: a relative step below tol leaves an error of order tol²
        done = (np.abs(dx) <= tol * x).all()
        x = x_new
        if done:
            return x, kappa_a / kappa, sweep, True
    return x, kappa_a / kappa, max_iter, False


def _esdirk4_step(frame, a0, h, law, newton):
    """One ESDIRK4(3)6L[2]SA step; returns (p, q, Newton sweeps of each stage, converged)."""
    A, c = ESDIRK4_A, ESDIRK4_C
    kappa = A[1, 1] * h
    # stage slopes (dα/dφ, dβ/dφ) of the stages e^v_(k−1) + α d + β Δ
    slope_a, slope_b = np.empty((6,) + np.shape(a0)), np.empty((6,) + np.shape(a0))
    slope_a[0], slope_b[0] = a0, 0.0
    a, sweeps, converged = a0, [], True
    for i in range(1, 6):
        t0 = 1.0 - h * (A[i, :i] @ slope_a[:i])
        t1 = c[i] - h * (A[i, :i] @ slope_b[:i])
        x, a, n, ok = _implicit_stage(frame, t0, t1, c[i], kappa, a, law, *newton)
        sweeps.append(n)
        converged &= ok
        # the slope from the stage equation, (Y − B)/κ = (1 − x) T/κ: no product with a stiff a
        slope_a[i], slope_b[i] = (1.0 - x) / kappa * t0, (1.0 - x) / kappa * t1
    # stiffly accurate: the step ends on the last stage (c = 1), e_k − e^v_k = x T
    return x * t0, x * t1, sweeps, converged


_STEPS = {"rk4": _rk4_step, "implicit": _esdirk4_step}


def _point_flow(dd, ee, ed, law, rubber):
    """(a, λ) at a point from d:d, e:e, e:d with d = e − e^v."""
    g2, b, m, n, eps0 = law
    excess = material.stretch_excess(ee - 2.0 * ed + dd)
    f = material.flow_law(g2 * np.sqrt(1.5 * dd), excess, b, m, n, eps0)
    return g2 * f, material.flow_stiffness(f, excess, g2 * (ed - dd), rubber)


def _row_steps(phi, start):
    """Steps h_k as (n_phi, n_rows), the first from the fictitious point φ_0 − (φ_1 − φ_0)."""
    n_rows, n_phi = phi.shape
    steps = np.empty((n_phi, n_rows))
    steps[1:] = (phi[:, 1:] - phi[:, :-1]).T
    steps[0] = steps[1]
    if start is not None:  # a closed ring: the march enters from the row's last point, 2π back
        steps[0] = phi[:, 0] + 2.0 * np.pi - phi[:, -1]
    if not np.all(steps > 0):
        raise ValueError("phi must be strictly increasing along each row")
    return steps


def _entry_state(start, n_rows):
    """(d, e_(k−1)) before the first step: zero at the fictitious point, else ``start``'s."""
    if start is None:
        return np.zeros((6, n_rows)), np.zeros((6, n_rows))
    e_prev = np.ascontiguousarray(start[0], dtype=float)
    return e_prev - start[1], e_prev


def _march_points(e, steps, start, rubber, step, newton, out, dissipation):
    """The steps of the march, e^v into ``out``: (stiffness h·λ per row, sweeps, max sweeps, converged)."""
    n_phi, n_rows = steps.shape
    law = _constants(rubber)
    dot = double_dot
    # state: d = e_(k−1) − e^v_(k−1), e_(k−1), and their products d:d, e:e, e:d
    d, e_prev = _entry_state(start, n_rows)
    dd, ee, ed = dot(d, d), dot(e_prev, e_prev), dot(e_prev, d)
    stiffness = np.zeros(n_rows)
    sweeps, max_sweeps, converged = 0, 0, True
    for i in range(n_phi):
        h = steps[i]
        e_i = np.ascontiguousarray(e[:, :, i])
        delta = e_i - e_prev
        dD, DD, eD = dot(d, delta), dot(delta, delta), dot(e_prev, delta)
        a0, lam = _point_flow(dd, ee, ed, law, rubber)
        if dissipation is not None and i:
            dissipation[:, i - 1] = law[0] * a0 * dd
        stiffness = np.maximum(stiffness, h * lam)
        if i:
            stiffness = np.maximum(stiffness, steps[i - 1] * lam)
        p, q, n, ok = step((dd, dD, DD, ee, ed, eD), a0, h, law, newton)
        sweeps, max_sweeps, converged = sweeps + sum(n), max([max_sweeps] + n), converged and ok
        # carry d = e_k − e^v_k itself: in stiff flow it is small, and e_k − e^v_k would cancel
        d = p * d + q * delta
        np.subtract(e_i, d, out=out[:, :, i])
        # products for the next step from this one's (no new double-dot products needed)
        dd, ee, ed = _norm2((dd, dD, DD), p, q), ee + 2.0 * eD + DD, p * (ed + dD) + q * (eD + DD)
        e_prev = e_i
    a_last, lam = _point_flow(dd, ee, ed, law, rubber)
    stiffness = np.maximum(stiffness, steps[-1] * lam)
    if dissipation is not None:
        dissipation[:, -1] = law[0] * a_last * dd
    return stiffness, sweeps, max_sweeps, converged


def _march_info(integrator, stiffness, sweeps, max_sweeps, converged, max_newton, warn):
    """The ``info`` of ``march`` from the march's tallies, warned about through the "skroll" logger."""
    # Flag from 80 % of the limit: measured on rk4's own states, h·λ understates the stiffness of
    # an overshooting march (docs/numerics.md#in-the-rolling-solve); an overflowed march has NaN
    # stiffness and counts as beyond.
    beyond = ~(stiffness <= RK4_FLAG_FRACTION * RK4_STABILITY_LIMIT)
    info = {
        "integrator": integrator,
        "max_step_stiffness": float(stiffness.max()),
        "rk4_stability_exceeded": bool(beyond.any()),
        "rows_beyond_rk4_limit": int(beyond.sum()),
        "newton_sweeps": sweeps,
        "max_newton_sweeps": max_sweeps,
        "newton_converged": converged,
    }
    if not converged:
        log.warning("rows: implicit stage Newton iteration not converged in %d sweeps somewhere", max_newton)
    if warn and integrator == "rk4" and info["rk4_stability_exceeded"]:
        log.warning(
            "rows: RK4 step stiffness h·λ up to %.3g is past 80 %% of the stability limit %.4g on %d of %d "
            "rows; the viscous strain may be wrong (use integrator='implicit' or finer steps)",
            info["max_step_stiffness"],
            RK4_STABILITY_LIMIT,
            info["rows_beyond_rk4_limit"],
            stiffness.size,
        )
    return info


def march(
    e,
    phi,
    rubber,
    integrator="implicit",
    out=None,
    newton_tol=1e-5,
    max_newton=50,
    start=None,
    warn=True,
    dissipation=None,
):
    """Viscous strain e^v at the points of each row by an upwind march in φ.

    e: (6, n_rows, n_phi) deviatoric strain, cylindrical components; phi:
    (n_rows, n_phi) the points' angles (rad), strictly increasing along each
    row, n_phi ≥ 2; rubber: a ``material.Rubber``.  ``integrator`` is
    "implicit" (ESDIRK4, the default) or "rk4" (the paper's scheme).  ``out``
    is an optional (6, n_rows, n_phi) array to write e^v into, typically the
    ev of the previous call: a fresh result costs the page faults of
    48·n_rows·n_phi bytes.  The Newton iteration of the implicit stages stops
    at a relative step below ``newton_tol``.  ``start = (e, e^v)`` at the last
    point of every row (each (6, n_rows)) marches a closed ring: the first step
    comes from that point, 2π − (φ_last − φ_0) back, instead of from a fictitious
    zero point; iterating the march on its own end state makes it periodic.
    ``warn=False`` leaves the rk4 stability warning to the caller (the flag is
    set either way).  ``dissipation``, an optional (n_rows, n_phi) array, gets
    S^v : de^v/dφ = f̃ S^v:S^v = 2 G* a |e − e^v|² (MPa/rad) at every point, from
    the flow the march evaluates there anyway.

    The march reads e[:, :, k] and writes ev[:, :, k] once per step, so a
    φ-major memory layout (that of the returned ev) makes both contiguous.

    Returns (ev, info): ev (6, n_rows, n_phi) (``out`` if given, else a view
    of a φ-major array); info has

    * integrator;
    * max_step_stiffness: max over steps and rows of h_k max(λ_(k−1), λ_k),
      λ the flow stiffness (``material.flow_stiffness``) at the points;
    * rk4_stability_exceeded: max_step_stiffness > 0.8 · RK4_STABILITY_LIMIT, i.e.
      an RK4 march on these steps is (or would be) unstable or near it somewhere —
      warned about through the "skroll" logger when integrator is "rk4";
    * rows_beyond_rk4_limit: how many rows have such a step;
    * newton_sweeps, max_newton_sweeps, newton_converged: Newton sweeps
      in total and in the worst stage (0, 0, True for rk4).
    """
    if integrator not in _STEPS:
        raise ValueError(f"integrator must be one of {sorted(_STEPS)}, got {integrator!r}")
    e, phi = np.asarray(e, dtype=float), np.asarray(phi, dtype=float)
    n_rows, n_phi = phi.shape
    if e.shape != (6, n_rows, n_phi) or n_phi < 2:
        raise ValueError(f"e must be (6, n_rows, n_phi) with n_phi >= 2 matching phi {phi.shape}, got {e.shape}")
    steps = _row_steps(phi, start)
    if out is None:
        out = np.moveaxis(np.empty((n_phi, 6, n_rows)), 0, 2)
    flow = _march_points(e, steps, start, rubber, _STEPS[integrator], (newton_tol, max_newton), out, dissipation)
    return out, _march_info(integrator, *flow, max_newton, warn)


def march_ring(e, phi, rubber, integrator, ev_last, passes, warn=True, dissipation=None):
    """The march on closed rings: each row entered with the state it leaves with.

    ``ev_last`` (6, n_rows) is the guess of e^v at the rows' last points (the
    previous call's, or zeros).  Marches at most ``passes`` times, each entering
    from the previous pass's end state, and stops early once the end state
    repeats to 1e-10; the mismatch left is reported as info["periodicity_error"]
    for the caller to carry into its next iteration and check at convergence.
    Returns (ev, info, ev_last) with the new end state.
    """
    for _ in range(passes):
        ev, info = march(e, phi, rubber, integrator, start=(e[:, :, -1], ev_last), warn=warn, dissipation=dissipation)
        mismatch = np.abs(ev[:, :, -1] - ev_last).max() / max(np.abs(ev).max(), 1e-300)
        ev_last = np.array(ev[:, :, -1])
        if mismatch < 1e-10:
            break
    info["periodicity_error"] = float(mismatch)
    return ev, info, ev_last

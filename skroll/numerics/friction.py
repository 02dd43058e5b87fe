"""Coulomb friction on the tread lines: the return mapping marched in the flow direction (docs/model.md §9).

Pure functions on arrays, state in and state out.  The arrays of a discretization's
``TreadLines`` are flattened line-major; here they are taken reshaped to
(n_lines, n_along), points in flow order along each line (φ increasing), and
tangential vectors carry a leading axis of 2: (circumferential e2, axial e3).

Per tread line, with the adhesion gap g (the stick gap of §5.3, plus the slip-angle
drift on its axial component, §9.1) and the accumulated sliding displacement q,
q = 0 at the entry, point k is marched after point k − 1:

    p*_k = kt (g_k − q_(k−1))                         trial (stick) traction, MPa
    stick  if |p*_k| ≤ μ p_n,k:  q_k = q_(k−1),                          p_t,k = p*_k
    slip   otherwise:            q_k = q_(k−1) + (1 − μ p_n,k/|p*_k|) p*_k/kt,
                                 p_t,k = μ p_n,k p*_k/|p*_k|            (radial return)

the backward-Euler form of dq/dφ ∥ p_t, |p_t| ≤ μ p_n (the same upwind march as the
viscous strain, §4).  μ = inf is adhesion (p_t = kt g, q = 0, bitwise).  The friction
work per unit area of the step k − 1 → k is

    W_k = p_t,k · (q_k − q_(k−1)) = μ p_n,k (|p*_k| − μ p_n,k)/kt ≥ 0   (N/mm = MPa·mm),

zero at sticking points.  ``friction_power`` turns it into the power per radian of
rotation.  ``tangent_weights`` gives the derivative of p_t,k with respect to g_k at
fixed q_(k−1), the weights the outer iteration puts into its penalty matrix in place
of kt·w, with the affine offset that goes with them; ``slip_zones`` summarises the
stick/slip partition per line.
"""

from dataclasses import dataclass

import numpy as np

# a partition met again this many times (after others in between) is a cycle: the consistent
# tangent's first steps revisit partitions on their way, so one recurrence is not yet a cycle
CYCLE_REPEATS = 2


@dataclass(frozen=True)
class SlipMarch:
    """The march's outputs, arrays of shape (n_lines, n_along) and (2, n_lines, n_along).

    p_t: traction on the tire (MPa), (2, …); q: sliding displacement after the point
    (mm), (2, …); trial: the trial traction p* (MPa), (2, …); sliding: the points that
    slide (bool); work: friction work per unit area of the step into the point, ≥ 0
    for the points the return mapping decides (N/mm); excess: |p*| − μ p_n (MPa), > 0
    at a sticking point or < 0 at a sliding point only where the partition was
    prescribed (a frozen front, ``SlipState``); bound: μ p_n (MPa; inf for μ = inf);
    active: the contact mask marched.  Outside it everything is zero and ``sliding``
    is False.
    """

    p_t: np.ndarray
    q: np.ndarray
    trial: np.ndarray
    sliding: np.ndarray
    work: np.ndarray
    excess: np.ndarray
    bound: np.ndarray
    active: np.ndarray

    @property
    def utilization(self):
        """|p*|/(μ p_n) at the points (> 1 where the return mapping slides; inf where μ p_n = 0 < |p*|)."""
        norm = np.hypot(*self.trial)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(norm > 0, norm / self.bound, 0.0)


@dataclass(frozen=True)
class SlipState:
    """What the march carries from one outer iteration to the next.

    seen: the stick/slip partitions met so far ((n_lines, n_along) bool arrays, in order);
    frozen: the prescribed decisions (slide or stick) of the pinned points, or None while the
    return mapping decides everywhere; pinned: (n_lines, n_along) the points whose decision is
    prescribed; cycled: the last march met a partition for the ``CYCLE_REPEATS``-th time.  The
    policy is the rolling solve's for its active set (docs/model.md §8.4, §9.6), narrowed to
    the points that cycle: the points that differ among the partitions of the cycle are pinned
    at their last decision, the others go on deciding, and the march reports the pointwise
    ``excess`` the pinning costs.
    """

    seen: tuple = ()
    frozen: np.ndarray | None = None
    pinned: np.ndarray | None = None
    cycled: bool = False


def march_slip(stick_gap, p_n, mu, kt, active=None, state=None):
    """The Coulomb return mapping along every tread line, lines vectorised: (SlipMarch, SlipState).

    stick_gap: (2, n_lines, n_along) the adhesion gap (g2, g3) at the points, in
    flow order along each line (mm; only its values on ``active`` points matter);
    p_n: (n_lines, n_along) normal pressure (MPa) — the caller may pass the
    previous outer iterate's, so the slip traction μ p_n is lagged; mu: friction
    coefficient, a scalar or an array broadcasting to p_n (inf = adhesion); kt:
    tangential penalty (MPa/mm); active: (n_lines, n_along) contact mask (default:
    p_n > 0); state: a ``SlipState`` (None: a fresh one).

    At an inactive point q is reset to 0, so every run of contact points along a
    line starts from q = 0 at its entry point (the material enters the patch
    unstrained tangentially).  With μ = inf (every point of ``mu``) the march is
    adhesion without a march: p_t = kt g on the active points, q = 0, no work.
    """
    g = np.asarray(stick_gap, dtype=float)
    p_n = np.asarray(p_n, dtype=float)
    if g.shape != (2,) + p_n.shape or p_n.ndim != 2:
        raise ValueError(f"stick_gap {g.shape} must be (2,) + p_n.shape, p_n (n_lines, n_along), got {p_n.shape}")
    active = p_n > 0 if active is None else np.asarray(active, dtype=bool)
    state = SlipState() if state is None else state
    mu = np.broadcast_to(np.asarray(mu, dtype=float), p_n.shape)
    if np.any(mu < 0) or kt <= 0:
        raise ValueError("friction needs mu >= 0 and kt > 0")
    adhesion = np.isinf(mu)
    # the Coulomb bound; inf·0 would be nan on an unloaded active point
    bound = np.where(active, np.where(adhesion, np.inf, np.where(adhesion, 0.0, mu) * p_n), 0.0)
    if np.all(adhesion):
        out = _adhesion(g, kt, active, bound)
        return out, _record(state, out.sliding)
    p_t, q, trial, sliding, work = _return_mapping(g, kt, active, bound, state)
    excess = np.where(active, np.hypot(*trial) - bound, 0.0)
    out = SlipMarch(p_t, q, trial, sliding, work, excess, bound, active)
    return out, _record(state, sliding)


def _adhesion(g, kt, active, bound):
    """The ``SlipMarch`` of μ = inf everywhere: p_t = kt g on the active points, q = 0, no work."""
    zero2 = np.zeros_like(g)
    p_t = kt * g * active
    return SlipMarch(p_t, zero2, p_t, np.zeros(g.shape[1:], bool), np.zeros(g.shape[1:]), -bound, bound, active)


def _return_mapping(g, kt, active, bound, state):
    """The radial return marched point by point along the lines: (p_t, q, trial, sliding, work).

    A point pinned by ``state`` slides or sticks as prescribed (a prescribed slide
    only where it is active and μ p_n is finite).
    """
    n_lines, n_along = g.shape[1:]  # = p_n.shape, checked by the caller
    p_t, q, trial = np.zeros_like(g), np.zeros_like(g), np.zeros_like(g)
    sliding, work = np.zeros((n_lines, n_along), bool), np.zeros((n_lines, n_along))
    q_prev = np.zeros((2, n_lines))
    for k in range(n_along):
        on = active[:, k]
        pstar = kt * (g[:, :, k] - q_prev) * on
        norm = np.hypot(*pstar)
        b = bound[:, k]
        slide = norm > b
        if state.frozen is not None:
            slide = np.where(state.pinned[:, k], state.frozen[:, k] & on & np.isfinite(b), slide)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(slide, b / norm, 1.0)  # μ p_n/|p*| on the sliding points
        ratio = np.where(slide & (norm == 0), 0.0, ratio)  # a prescribed slide without a direction
        factor = 1.0 - ratio  # of p*/kt, the slip increment
        dq = (factor / kt) * pstar
        traction = ratio * pstar
        q_k = np.where(on, q_prev + dq, 0.0)
        trial[:, :, k], p_t[:, :, k], q[:, :, k] = pstar, traction, q_k
        sliding[:, k] = slide
        # W = p_t · Δq summed from the parallel factors (each ≥ 0): no cancellation, W ≥ 0 exactly
        work[:, k] = ratio * factor / kt * (pstar[0] ** 2 + pstar[1] ** 2)
        q_prev = q_k
    return p_t, q, trial, sliding, work


def _record(state, sliding):
    """The state after a march with this partition: a partition met ``CYCLE_REPEATS`` times before
    pins the points that differ among the partitions since its first visit (the cycle's members)."""
    if state.seen and np.array_equal(state.seen[-1], sliding):  # settled, not cycling
        return SlipState(state.seen, state.frozen, state.pinned, False)
    seen = state.seen + (sliding.copy(),)
    visits = [i for i, p in enumerate(state.seen) if p.shape == sliding.shape and np.array_equal(p, sliding)]
    if len(visits) < CYCLE_REPEATS:
        return SlipState(seen, state.frozen, state.pinned, False)
    cycle = np.stack(seen[visits[0] :])
    members = cycle.any(axis=0) & ~cycle.all(axis=0)
    pinned = members if state.pinned is None else state.pinned | members
    frozen = sliding.copy() if state.frozen is None else np.where(members, sliding, state.frozen)
    return SlipState(seen, frozen, pinned, True)


@dataclass(frozen=True)
class SlipZones:
    """Per tread line: entry, first stick→slip transition and exit angles (rad), sliding fraction.

    entry, exit: angles of the first and last active point (nan without contact);
    transition: where the first sliding point of the line begins to slide (nan if the
    line sticks throughout; the entry if its first point slides); fraction: sliding
    share of the line's active points, by weight when weights were given (nan
    without contact); patch_fraction: the same over all lines together.
    """

    entry: np.ndarray
    transition: np.ndarray
    exit: np.ndarray
    fraction: np.ndarray
    patch_fraction: float


def slip_zones(phi, active, sliding, weights=None, utilization=None):
    """The ``SlipZones`` of a partition.

    phi, active, sliding, weights, utilization: (n_lines, n_along).  The transition
    lies between the last sticking point before the first sliding point and that
    point; given the utilization |p*|/(μ p_n) of ``SlipMarch.utilization`` it is the
    linear interpolate of its crossing of 1 there, else the sliding point's angle.
    """
    phi = np.asarray(phi, dtype=float)
    active = np.asarray(active, dtype=bool)
    sliding = np.asarray(sliding, dtype=bool) & active
    n_lines, n_along = phi.shape
    w = np.ones_like(phi) if weights is None else np.asarray(weights, dtype=float)
    has = active.any(axis=1)
    rows = np.arange(n_lines)
    first = np.argmax(active, axis=1)
    last = n_along - 1 - np.argmax(active[:, ::-1], axis=1)
    entry = np.where(has, phi[rows, first], np.nan)
    exit_ = np.where(has, phi[rows, last], np.nan)
    slides = sliding.any(axis=1)
    k = np.argmax(sliding, axis=1)
    transition = np.where(slides, phi[rows, k], np.nan)
    km = np.maximum(k - 1, 0)
    before = slides & (k > 0) & active[rows, km]  # a sticking active point precedes the first slide
    if utilization is not None:
        u = np.asarray(utilization, dtype=float)
        ua, ub = u[rows, km], u[rows, k]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.clip((1.0 - ua) / (ub - ua), 0.0, 1.0)
        t = np.where(np.isfinite(t), t, 1.0)
        transition = np.where(before, phi[rows, km] + t * (phi[rows, k] - phi[rows, km]), transition)
    area = (w * active).sum(axis=1)
    slid = (w * sliding).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        fraction = np.where(has, slid / area, np.nan)
    total = area.sum()
    return SlipZones(entry, transition, exit_, fraction, float(slid.sum() / total) if total > 0 else float("nan"))


@dataclass(frozen=True)
class TangentWeights:
    """The linearised traction p_t ≈ D g + p0 at each point, for the outer iteration.

    D: (2, 2, n_lines, n_along) ∂p_t,k/∂g_k at fixed q_(k−1) (MPa/mm), times the
    point weights if given (N/mm); p0: (2, n_lines, n_along) the offset (MPa, times
    the weights if given: N) so that D g + p0 = p_t at the state linearised about.
    ``diagonal`` is (D22, D33), the approximation that drops the coupling D23.
    """

    D: np.ndarray
    p0: np.ndarray

    @property
    def diagonal(self):
        return np.stack([self.D[0, 0], self.D[1, 1]])


def tangent_weights(march, stick_gap, kt, weights=None):
    """The consistent local tangent of the return mapping and its offset: ``TangentWeights``.

    march: the ``SlipMarch`` about which to linearise; stick_gap: the g it was marched
    with, (2, n_lines, n_along); kt (MPa/mm); weights: (n_lines, n_along) point area
    weights w (mm²), or None for per-unit-area values.  Per point, n = p*/|p*|:

        stick:  D = kt I,                            p0 = −kt q_(k−1)
        slip:   D = kt (μ p_n/|p*|) (I − n nᵀ),      p0 = μ p_n n − D g
        open:   D = 0,                               p0 = 0

    D is symmetric and positive semidefinite: zero stiffness along the sliding
    direction, kt μ p_n/|p*| across it.  It is the derivative at fixed q_(k−1) and
    fixed p_n (the slip traction lagged): the upstream history q_(k−1) and the
    pressure coupling μ n ∂p_n are left out, so a Newton step on it is inexact (the
    outer fixed point converges to the same state; at convergence D g + p0 = p_t).

    In the rolling matrix the D-weighted penalty term is
    T2ᵀ W22 T2 + T3ᵀ W33 T3 + T2ᵀ W23 T3 + T3ᵀ W23 T2 (W = w D per point), which
    ``assembly.weighted_gram`` takes as the operators (T2, T3, T2 + T3) with the
    weights (W22 − W23, W33 − W23, W23); the offsets enter the right-hand side as
    T2ᵀ (w p0_2) + T3ᵀ (w p0_3), and D replaces kt in the columns of s, c_l, d_l
    (docs/model.md §9.3).  The diagonal form keeps (W22, W33) only, the drop-in
    replacement for the two Wt = kt·w of §5.5; in plane strain only W22 is used.
    """
    g = np.asarray(stick_gap, dtype=float)
    pstar, slide, active = march.trial, march.sliding, march.active
    norm = np.hypot(*pstar)
    with np.errstate(divide="ignore", invalid="ignore"):
        n = np.where(norm > 0, pstar / norm, 0.0)
        # ≤ 1: a slide prescribed by a frozen partition where |p*| < μ p_n keeps kt as its stiffness bound
        ratio = np.where(slide & (norm > 0), np.minimum(march.bound / norm, 1.0), 0.0)
    eye = np.eye(2)[:, :, None, None]
    D_slip = kt * ratio * (eye - n[:, None] * n[None, :])
    D = np.where(slide, D_slip, kt * eye) * active
    p0 = march.p_t - np.einsum("ij...,j...->i...", D, g * active)
    if weights is not None:
        w = np.asarray(weights, dtype=float)
        D, p0 = D * w, p0 * w
    return TangentWeights(D, p0)


def friction_power(work, weights, phi):
    """Friction dissipation per radian of rotation, Σ_k w_k W_k / δφ_k (N·mm/rad), of the model.

    work: (n_lines, n_along) ``SlipMarch.work`` (N/mm); weights: (n_lines, n_along)
    the point area weights w (mm²); phi: (n_lines, n_along) angles (rad).  δφ_k is
    the point's share of its line, (φ_(k+1) − φ_(k−1))/2 (half a step at the line's
    ends), so w_k/δφ_k is the line's area per radian for the nodal tread quadrature
    (trapezoidal weights, docs/model.md §5.1).  Times ω: the power (N·mm/s); times
    ``mirror`` for the whole tire; divided by R0 + s: per unit travel (N).
    """
    phi = np.asarray(phi, dtype=float)
    share = np.empty_like(phi)
    share[:, 1:-1] = 0.5 * (phi[:, 2:] - phi[:, :-2])
    share[:, 0], share[:, -1] = 0.5 * (phi[:, 1] - phi[:, 0]), 0.5 * (phi[:, -1] - phi[:, -2])
    return float(np.sum(np.asarray(weights) * np.asarray(work) / share))

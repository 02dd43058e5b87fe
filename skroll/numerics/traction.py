"""The tangential law of the rolling solve: adhesion or Coulomb friction, and the operating point
(docs/model.md §5.3, §9).

With μ finite the sliding displacement q along every tread line is history, like e^v: frozen in
one outer iteration, where it shifts the stick gap, and marched again (``friction.march_slip``)
from the new state.  The linear solves take tangential weights W with their own offset P, so that
W g + P is the march's traction w p_t at the state: the fixed point is the Coulomb state whatever
the weights, the weights set the rate.
"""

import logging
import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from . import friction
from .closure import entry_points

log = logging.getLogger(__name__)

# the linearizations of the friction stage, in the order a solve tries them (docs/model.md §9.3;
# benchmarks/results/friction_tangent.md): "consistent" (the return mapping's tangent with the
# upstream coupling), then "initial" (kt at every point, q lagged: slow where much slides);
# "secant" (kt μ p_n/|p*| at the sliding points, with the coupling) is there to be measured
FRICTION_TANGENTS = ("consistent", "initial")


@dataclass(frozen=True)
class TangentialLaw:
    """The tangential law and operating point of docs/model.md §9: μ (inf = adhesion), tan α,
    the prescribed axle torque M_axle (N·mm) and, for a slip ratio, the prescribed slip s (mm/rad)."""

    mu: float = math.inf
    tan_alpha: float = 0.0
    torque: float = 0.0
    slip: float | None = None

    @property
    def friction(self):
        return math.isfinite(self.mu)

    @classmethod
    def of(cls, operation, contact, slip=None):
        """The law of an operating point and contact law (``skroll.model.Operation``, ``ContactLaw``)."""
        return cls(
            mu=contact.friction_coefficient,
            tan_alpha=math.tan(math.radians(operation.slip_angle)),
            torque=operation.axle_torque if operation.drive == "axle_torque" else 0.0,
            slip=slip,
        )

    def travel(self, R0, s):
        """Drum surface travel per radian of tire rotation, (R0 + s)/cos α (mm/rad)."""
        return (R0 + s) if self.tan_alpha == 0 else (R0 + s) * math.sqrt(1.0 + self.tan_alpha**2)


def friction_stages(mu):
    """The continuation in μ: adhesion (inf), then μ; [inf] without friction."""
    return [math.inf] if not math.isfinite(mu) else [math.inf, mu]


def tractions(ops, W2, W3, P2, P3, z, phi_rel, c_of, lines, u, Q=None):
    """(p_t2, p_t3) (MPa) of the linearised law w p_t = W g + Q g + P at the new (u, z); P None: adhesion."""
    tread, law = ops.disc.tread, ops.law
    R0 = ops.model.tire.outer_radius
    w = np.maximum(tread.w, 1e-300)
    g2 = z[1] * phi_rel + c_of[tread.line] - tread.T2 @ u
    if not ops.axial_closure:
        Qg2 = 0.0 if Q is None else Q[: g2.size, : g2.size] @ g2
        return (W2 * g2 + (0.0 if P2 is None else P2) + Qg2) / w, np.zeros_like(g2)
    d_of = np.zeros_like(c_of)
    d_of[lines] = z[2 + len(lines) : 2 + 2 * len(lines)]
    g3 = d_of[tread.line] + (R0 + z[1]) * law.tan_alpha * phi_rel - tread.T3 @ u
    Qg2, Qg3 = coupled(Q, g2, g3)
    p_t2 = (W2 * g2 + (0.0 if P2 is None else P2) + Qg2) / w
    p_t3 = (W3 * g3 + (0.0 if P3 is None else P3) + Qg3) / w
    return p_t2, p_t3


def stick_gap(ops, x, active, E, phi_rel):
    """The adhesion gap (g2, g3) (mm) at the tread points of the state x = (u, z), flattened line-major.

    The entry displacements are interpolated from u (E u2, E u3: what the closures
    c_l, d_l equal), so only u and the slip s of z are used; g3 carries the lateral
    drift (R0 + s) tan α (φ − φ0) (docs/model.md §9.1).
    """
    disc, law = ops.disc, ops.law
    tread = disc.tread
    u, s = x[: disc.n_dofs], x[disc.n_dofs + 1]
    u2 = tread.T2 @ u
    g2 = active * (s * phi_rel + (E @ u2)[tread.line] - u2)
    if not ops.axial_closure:
        return np.stack([g2, np.zeros_like(g2)])
    u3 = tread.T3 @ u
    drift = (ops.model.tire.outer_radius + s) * law.tan_alpha * phi_rel
    return np.stack([g2, active * ((E @ u3)[tread.line] + drift - u3)])


def march_at(ops, state, x, active, overlap, E, phi_rel, slip_state=None, entering=None):
    """The Coulomb march (``friction.march_slip``) at the state x with its pressure: (march, gap, new SlipState).

    ``entering``: the points let into contact at this iteration; they slide with no bound for it.
    Their overlap at x, before the solve that lets them in, is no pressure: at a cornering tread
    edge's exit it was 0.14 mm, a bound of 278 MPa that made them stick and the next solve
    overshoot (docs/model.md §9.6).
    """
    disc, contact = ops.disc, ops.model.contact
    tread = disc.tread
    shape = tread.phi.shape
    kn, kt = contact.normal_penalty, contact.tangential_penalty
    g = stick_gap(ops, x, active, E, phi_rel).reshape((2,) + shape)
    p_n = kn * np.maximum(overlap, 0.0) * active
    if entering is not None:
        p_n = np.where(entering, 0.0, p_n)
    p_n = p_n.reshape(shape)
    march, slip_state = friction.march_slip(g, p_n, state.friction.mu, kt, active.reshape(shape), slip_state)
    return march, g, slip_state


def friction_weights(ops, state, x, active, overlap, E, phi_rel):
    """Tangent weights (W2, W3) (N/mm), offsets (P2, P3) (N), upstream coupling Q and the partition's changes.

    The weights of ``state.friction.tangent`` and, unless "initial", the coupling Q = (Q2, Q3) of the
    sticking points to the last sliding point upstream of them (``upstream_coupling``), with
    their own offset, so that W g + Q g + P is the march's traction w p_t at x: the fixed point
    is the Coulomb state whatever the tangent, the tangent sets the rate (docs/model.md §9.3).
    W and Q are kept while the partition holds (the matrix, its closure columns and the
    coupling's Woodbury factors with them); the offsets follow every march.
    """
    tread = ops.disc.tread
    kt = ops.model.contact.tangential_penalty
    w = tread.w
    march, g, state.friction.slip = march_at(
        ops, state, x, active, overlap, E, phi_rel, state.friction.slip, active & ~state.contact.active
    )
    if state.friction.slip.cycled:
        log.warning("rolling: the stick/slip partition cycles; its flipping points are pinned from here")
    reversed_ = (
        _reversed_slides(state, march)
        if state.friction.tangent == "consistent"
        else np.zeros(march.sliding.shape, bool)
    )
    r = reversed_.ravel()
    partition = (march.sliding.tobytes(), r.tobytes())
    if state.friction.linearization is not None and state.friction.linearization[0] == partition:
        W2, W3, Q = state.friction.linearization[1:]
    else:
        D = _slip_tangent(march, g, kt, state.friction.tangent, state.friction.along * ops.tread_stiffness)
        W2, W3 = w * D[0, 0].ravel(), w * D[1, 1].ravel()
        Q = None
        if state.friction.tangent != "initial":
            w2d = tread.w.reshape(tread.phi.shape)
            Q = upstream_coupling(march, friction.tangent_weights(march, g, kt).D, kt, w2d, reversed_)
            if ops.axial_closure:
                Q = _summed(Q, cross_terms(march, D, w2d, march.sliding & ~reversed_))
        # reversing points take the stick branch, w p_t = w kt (g − q_(k−1)), for one step
        W2, W3 = np.where(r, kt * w, W2), np.where(r, kt * w, W3)
        state.friction.linearization = (partition, W2, W3, Q)
        log.debug("friction: new linearization, %d sliding, %d reversed", int(march.sliding.sum()), int(r.sum()))
    g2, g3 = g[0].ravel(), g[1].ravel()
    Qg2, Qg3 = coupled(Q, g2, g3)
    P2 = w * march.p_t[0].ravel() - W2 * g2 - Qg2
    P3 = w * march.p_t[1].ravel() - W3 * g3 - Qg3
    if r.any():
        q_before = np.concatenate([np.zeros((2, march.q.shape[1], 1)), march.q[:, :, :-1]], axis=2)
        P2 = np.where(r, -kt * w * q_before[0].ravel() - Qg2, P2)
        P3 = np.where(r, -kt * w * q_before[1].ravel() - Qg3, P3)
    sliding = march.sliding.ravel()
    changes = (
        int((sliding != state.friction.sliding).sum()) if state.friction.sliding is not None else int(sliding.sum())
    )
    state.friction.sliding = sliding
    return W2, W3, P2, P3, Q, changes


def _reversed_slides(state, march):
    """Sliding points whose sliding direction turned by more than 90° since the last march, and not the last time.

    Such a point has no sliding state to settle in: the traction ±μ p_n it is given pushes its
    node past the stick band |p*| ≤ μ p_n (width 2 μ p_n/kt in gap) to the other side.  Solved once
    on the stick branch it lands in the band, and the next march decides (docs/model.md §9.3).
    """
    norm = np.hypot(*march.trial)
    with np.errstate(invalid="ignore", divide="ignore"):
        n = np.where(norm > 0, march.trial / norm, 0.0)
    previous, flagged = state.friction.slide_direction, state.friction.reversed
    state.friction.slide_direction = np.where(march.sliding, n, 0.0)
    if previous is None or previous.shape != n.shape:
        state.friction.reversed = np.zeros(march.sliding.shape, bool)
        return state.friction.reversed
    turned = march.sliding & (np.einsum("i...,i...->...", n, previous) < 0)
    state.friction.reversed = turned & ~flagged
    return state.friction.reversed


def upstream_coupling(march, D, kt, w, stick_rows=None):
    """Q, sparse (2n × 2n) on the stacked gaps (g2, g3) (N/mm): each point's traction on the gaps upstream of it.

    The march makes p_t,k depend on g_k and, through q_(k−1), on the gaps of the points that
    slid before it on its line.  With M_(k,j) = ∂q_k/∂g_j (2 × 2, zero at the entry):

        stick at k:  dp_t,k = kt (dg_k − dq_(k−1)),   M_(k,j) = M_(k−1,j)
        slide at k:  dp_t,k = D_k (dg_k − dq_(k−1)),  M_(k,k) = I − D_k/kt,  M_(k,j) = (D_k/kt) M_(k−1,j)

    so Q_(k,j) = −w_k D_k M_(k−1,j) (D_k = kt I at a sticking point).  A point sticking after one
    slide at j gets −(kt I − D_j), the 1D case; a run of sliding points also couples across its
    sliding direction (D_k/kt there is μ p_n/|p*| ≈ 1), the dependence whose absence made the
    partition crawl in 2D.  Left out, a sliding point, free to move along its sliding direction,
    swings the trial of the points after it by kt times its move (docs/model.md §9.3).
    D: (2, 2, n_lines, n_along) the return mapping's tangent (MPa/mm); w: (n_lines, n_along) mm²;
    stick_rows: points whose own row takes the stick branch (a reversing slide, solved once as
    sticking) while the march's q goes on as it slid.  None where no point has a slide upstream.
    """
    n_lines, n_along = march.active.shape
    n = n_lines * n_along
    stick_rows = np.zeros((n_lines, n_along), bool) if stick_rows is None else stick_rows
    eye = np.eye(2)[:, :, None]
    M = np.zeros((2, 2, n_lines, n_along))  # ∂q_(k−1)/∂g_j of every line
    reach = np.zeros((n_lines, n_along), bool)  # the j with M_(k−1,j) ≠ 0
    lines = np.arange(n_lines)[:, None] * n_along
    rows, cols, vals = [], [], []
    for k in range(n_along):
        on = march.active[:, k]
        slide = march.sliding[:, k] & on
        Dk = np.where((slide & ~stick_rows[:, k])[None, None], D[:, :, :, k], kt * eye)
        C = -np.einsum("abl,bclj->aclj", Dk, M) * w[:, k][None, None, :, None]
        li, j = np.nonzero(reach & on[:, None])
        for a in range(2):
            for b in range(2):
                rows.append(a * n + lines[li, 0] + k)
                cols.append(b * n + lines[li, 0] + j)
                vals.append(C[a, b, li, j])
        Ds = np.where(slide[None, None], D[:, :, :, k], 0.0) / kt
        M = np.where(slide[None, None, :, None], np.einsum("abl,bclj->aclj", Ds, M), M)
        M[:, :, :, k] = np.where(slide[None, None], eye - Ds, 0.0)
        reach = np.where(on[:, None], reach, False)
        reach[:, k] = slide
        M = M * reach[None, None]
    rows = np.concatenate(rows)
    if rows.size == 0:
        return None
    return sp.csr_matrix((np.concatenate(vals), (rows, np.concatenate(cols))), shape=(2 * n, 2 * n))


def cross_terms(march, D_local, w, rows):
    """The local 2 × 2 tangent's off-diagonal w D23 at the ``rows`` points, as a sparse (2n × 2n) on (g2, g3)
    (the weights W carry its diagonal); None where it is zero everywhere."""
    n = w.size
    k = np.flatnonzero(rows.ravel() & (D_local[0, 1].ravel() != 0))
    if k.size == 0:
        return None
    v = (w * D_local[0, 1]).ravel()[k]
    return sp.csr_matrix((np.concatenate([v, v]), (np.concatenate([k, n + k]), np.concatenate([n + k, k]))),
                         shape=(2 * n, 2 * n))  # fmt: skip


def _summed(a, b):
    return b if a is None else a if b is None else (a + b).tocsr()


def coupled(Q, g2, g3):
    """(Q (g2, g3)) split into its circumferential and axial parts (N per point); zeros for Q None."""
    if Q is None:
        return 0.0, 0.0
    f = Q @ np.concatenate([g2, g3])
    return f[: g2.size], f[g2.size :]


def final_march(ops, state, out):
    """The Coulomb march at the final state, for the results: {"march", "zones", "frozen"}."""
    disc = ops.disc
    tread = disc.tread
    overlap = tread.gap_shape + out.z[0] - disc.normal @ out.u
    phi0, E = entry_points(np.where(out.active, np.maximum(overlap, 1e-12), np.minimum(overlap, -1e-12)), tread.phi)
    phi_rel = np.where(out.active, tread.phi.ravel() - phi0[tread.line], 0.0)
    slip_state = state.friction.slip if state.friction.slip.frozen is not None else None
    march, _, _ = march_at(ops, state, out.x, out.active, overlap, E, phi_rel, slip_state)
    zones = friction.slip_zones(
        tread.phi, march.active, march.sliding, tread.w.reshape(tread.phi.shape), march.utilization
    )
    return {"march": march, "zones": zones, "frozen": state.friction.slip.frozen is not None}


def _slip_tangent(march, g, kt, tangent, k_node=None):
    """The local 2 × 2 tangent per point for the ``tangent``, (2, 2, n_lines, n_along) (MPa/mm); any choice
    keeps the fixed point (D g + p0 = p_t).

    "consistent": the return mapping's local tangent kt (μ p_n/|p*|) (I − n nᵀ) at a sliding point,
    given, along the sliding direction n, the stiffness k_node of the tire under the point instead
    of none (N/mm per mm² of the point: the diagonal of K there): kt ratio (I − n nᵀ) + k_node n nᵀ.
    With none, a sliding node is free to move, swings by its whole elastic response per iteration
    and its partition cycles; with its own stiffness the move is relaxed by about half.
    "initial": kt I; "secant": kt μ p_n/|p*| I at the sliding points.
    """
    eye = np.eye(2)[:, :, None, None]
    if tangent == "consistent":
        pstar, slide = march.trial, march.sliding
        norm = np.hypot(*pstar)
        with np.errstate(divide="ignore", invalid="ignore"):
            n = np.where(norm > 0, pstar / norm, 0.0)
            ratio = np.where(slide & (norm > 0), np.minimum(march.bound / norm, 1.0), 0.0)
        along = np.zeros_like(norm) if k_node is None else np.minimum(k_node, kt)
        nn = n[:, None] * n[None, :]
        D = np.where(slide, kt * ratio * (eye - nn) + along * nn, kt * eye)
        return D * march.active
    D = kt * eye * march.active
    if tangent == "secant":
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(march.sliding, np.minimum(march.bound / np.hypot(*march.trial), 1.0), 1.0)
        D = D * np.where(np.isfinite(ratio), ratio, 0.0)
    return D

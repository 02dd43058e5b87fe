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

from . import friction
from .closure import entry_points

log = logging.getLogger(__name__)

# the tangential weights of the friction stage's linear solves (docs/model.md §9.3): "initial" (kt at
# every point, q lagged: the adhesion matrix and its factorization; stable, slow where much slides),
# "secant" (kt μ p_n/|p*| at the sliding points) or "consistent" (the diagonal of the tangent at
# fixed upstream slip, zero stiffness along the sliding direction: cycles, measured in the report)
FRICTION_TANGENT = "initial"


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
    def from_scene(cls, scene, slip=None):
        op = scene["operation"]
        return cls(
            mu=scene["contact"]["friction_coefficient"],
            tan_alpha=math.tan(math.radians(op["slip_angle"])),
            torque=op["axle_torque"] if op["drive"] == "axle_torque" else 0.0,
            slip=slip,
        )

    def travel(self, R0, s):
        """Drum surface travel per radian of tire rotation, (R0 + s)/cos α (mm/rad)."""
        return (R0 + s) if self.tan_alpha == 0 else (R0 + s) * math.sqrt(1.0 + self.tan_alpha**2)


def friction_stages(mu):
    """The continuation in μ: adhesion (inf), then μ; [inf] without friction."""
    return [math.inf] if not math.isfinite(mu) else [math.inf, mu]


def tractions(ops, W2, W3, P2, P3, z, phi_rel, c_of, lines, u):
    """(p_t2, p_t3) (MPa) of the linearised law w p_t = W g + P at the new (u, z); P None: adhesion."""
    tread, law = ops.disc.tread, ops.law
    R0 = ops.scene["tire"]["outer_radius"]
    w = np.maximum(tread.w, 1e-300)
    g2 = z[1] * phi_rel + c_of[tread.line] - tread.T2 @ u
    p_t2 = (W2 * g2 + (0.0 if P2 is None else P2)) / w
    if not ops.axial_closure:
        return p_t2, np.zeros_like(p_t2)
    d_of = np.zeros_like(c_of)
    d_of[lines] = z[2 + len(lines) : 2 + 2 * len(lines)]
    g3 = d_of[tread.line] + (R0 + z[1]) * law.tan_alpha * phi_rel - tread.T3 @ u
    p_t3 = (W3 * g3 + (0.0 if P3 is None else P3)) / w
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
    drift = (ops.scene["tire"]["outer_radius"] + s) * law.tan_alpha * phi_rel
    return np.stack([g2, active * ((E @ u3)[tread.line] + drift - u3)])


def march_at(ops, state, x, active, overlap, E, phi_rel, slip_state=None):
    """The Coulomb march (``friction.march_slip``) at the state x with its pressure: (march, gap, new SlipState)."""
    disc, scene = ops.disc, ops.scene
    tread = disc.tread
    shape = tread.phi.shape
    kn, kt = scene["contact"]["normal_penalty"], scene["contact"]["tangential_penalty"]
    g = stick_gap(ops, x, active, E, phi_rel).reshape((2,) + shape)
    p_n = (kn * np.maximum(overlap, 0.0) * active).reshape(shape)
    march, slip_state = friction.march_slip(g, p_n, state.mu, kt, active.reshape(shape), slip_state)
    return march, g, slip_state


def friction_weights(ops, state, x, active, overlap, E, phi_rel):
    """Tangent weights (W2, W3) (N/mm), offsets (P2, P3) (N) of the march at x, and the partition's changes.

    The weights of ``FRICTION_TANGENT`` with their own offset, so that W g + P is the
    march's traction w p_t at x: the fixed point is the Coulomb state whatever the
    weights, the weights set the rate (docs/model.md §9.3).
    """
    tread = ops.disc.tread
    kt = ops.scene["contact"]["tangential_penalty"]
    march, g, state.slip = march_at(ops, state, x, active, overlap, E, phi_rel, state.slip)
    if state.slip.cycled:
        log.warning("rolling: the stick/slip partition cycles; frozen from here")
    D = _slip_tangent(march, g, kt)
    w = tread.w
    W2, W3 = w * D[0].ravel(), w * D[1].ravel()
    P2 = w * (march.p_t[0].ravel() - D[0].ravel() * g[0].ravel())
    P3 = w * (march.p_t[1].ravel() - D[1].ravel() * g[1].ravel())
    sliding = march.sliding.ravel()
    changes = int((sliding != state.sliding).sum()) if state.sliding is not None else int(sliding.sum())
    state.sliding = sliding
    return W2, W3, P2, P3, changes


def final_march(ops, state, out):
    """The Coulomb march at the final state, for the results: {"march", "zones", "frozen"}."""
    disc = ops.disc
    tread = disc.tread
    overlap = tread.gap_shape + out.z[0] - disc.normal @ out.u
    phi0, E = entry_points(np.where(out.active, np.maximum(overlap, 1e-12), np.minimum(overlap, -1e-12)), tread.phi)
    phi_rel = np.where(out.active, tread.phi.ravel() - phi0[tread.line], 0.0)
    slip_state = state.slip if state.slip.frozen is not None else None
    march, _, _ = march_at(ops, state, out.x, out.active, overlap, E, phi_rel, slip_state)
    zones = friction.slip_zones(
        tread.phi, march.active, march.sliding, tread.w.reshape(tread.phi.shape), march.utilization
    )
    return {"march": march, "zones": zones, "frozen": state.slip.frozen is not None}


def _slip_tangent(march, g, kt):
    """(D22, D33) per point for ``FRICTION_TANGENT``; any choice keeps the fixed point (D g + p0 = p_t)."""
    if FRICTION_TANGENT == "consistent":
        return friction.tangent_weights(march, g, kt).diagonal
    D = np.broadcast_to(kt * march.active, (2,) + march.active.shape).astype(float)
    if FRICTION_TANGENT == "secant":
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(march.sliding, march.bound / np.hypot(*march.trial), 1.0)
        D = D * np.where(np.isfinite(ratio), ratio, 0.0)
    return D

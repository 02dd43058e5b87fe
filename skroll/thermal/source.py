"""The frozen-displacement source: the revolution-averaged heat of a rolling result per element row,
also at other flow factors of the rubber (one viscous march, no rolling solve), and the coupling's
model step, the fixed point of that source's temperature (docs/model.md §10).
"""

from dataclasses import dataclass

import numpy as np

from ..numerics.energy import outlet_energy_density, power_W
from ..numerics.tensor import trace
from ..numerics.viscous import ViscousMarch
from ..post import KMH
from ..rolling import rubber_at_points
from .coupling import Coupling

# the model step's Newton: its iterations at most, and the temperature step of its difference quotient (K)
MODEL_ITERATIONS = 30
MODEL_DIFFERENCE_K = 0.05
# contraction of the coupling assumed before one is observed (to choose the first solves' tolerance)


@dataclass
class FrozenSource:
    """The revolution-averaged heat of a rolling result, and of its displacement u at other flow
    factors f of the rubber: the element rows' powers W_k(f) (W, whole tire).

    Per 3D element row k, D_k = ∫ f̃ S^v:S^v dV (N·mm/rad, the sector's dissipation) and E_k = the
    stored energy leaving through φ+ per radian (on a closed ring 0) take their shapes from a march
    of u with B/ω · f, and their totals at the result's own f from the solve's F_R (R0 + s) and
    E_out (R0 + s), so that there ∫ q̄ dV = (F_R + E_out) V exactly; W_k = mirror ω (D_k + E_k), and
    q̄ = W_k / V_k on the row's section cells (V_k = 2π mirror ∫ r dA).  At another f the same
    scale factors hold (the model of ``model_step``); each point row's march depends on its own f
    only, so ∂W/∂f is diagonal per point row.
    """

    coupling: Coupling
    u: np.ndarray
    ev_last: object  # a closed ring's end state of the result (its march starts there), or None
    scales: tuple  # (dissipation, stored energy out): W per (N·mm/rad) of the march's shares
    power: np.ndarray  # (n_rows,) W_k at the result's own flow factor
    figures: dict

    @classmethod
    def of(cls, c, result):
        r = result.rolling
        u = np.asarray(result.point_data["displacement"], float).ravel()
        ev_last = getattr(result.start, "ev_last", None)
        f = result.flow_factor
        D, E = _march_shares(c, u, ev_last, None if f is None else f[c.disc.points.rows[:, 0]])
        travel = result.model.tire.outer_radius + r.slip_mm_per_rad
        watts = c.disc.mirror * r.omega_rad_s * 1e-3  # W per N·mm/rad of the sector
        D_total = r.rolling_resistance_N * travel / c.disc.mirror
        scale_D = watts * D_total / D.sum() if D.sum() > 0 else 0.0
        if D.sum() <= 0:  # no dissipation shape: the total spread evenly
            D = np.full(D.size, D_total / D.size)
            scale_D = watts
        scale_E = 0.0
        if not c.disc.sector.periodic and r.energy_out_N > 0:
            scale_E = watts * r.energy_out_N * travel / c.disc.mirror / E.sum()
        power = _row_sum(c, scale_D * D) + scale_E * E
        speed = result.model.operation.speed_kmh * KMH
        figures = {
            "power_W": power_W(r.rolling_resistance_N + r.energy_out_N, speed),
            "dissipated_power_sector_W": r.dissipated_power_W,
            "energy_out_W": power_W(r.energy_out_N, speed),
            "source_integral_W": float(c.cells(power) @ c.section.volume),
        }
        return cls(c, u, ev_last, (scale_D, scale_E), power, figures)

    def row_power(self, f_rows):
        """(W_k (n_rows,), w_p (n_point_rows,)): the element rows' powers (W) at flow factors f per point
        row, and the point rows' dissipated shares of them (W)."""
        D, E = _march_shares(self.coupling, self.u, self.ev_last, f_rows)
        w = self.scales[0] * D
        return _row_sum(self.coupling, w) + self.scales[1] * E, w


def _march_shares(c, u, ev_last, f_rows):
    """(D_p (n_point_rows,), E_k (n_rows,)) of a march of u with B/ω · f (f per point row; None: 1):
    every point row's dissipation ∫ f̃ S^v:S^v dV and every element row's stored energy in its last
    element (N·mm/rad; 0 on a closed ring): the shapes ``FrozenSource`` scales."""
    disc, integrator = c.disc, c.model.rolling.integrator
    pts = disc.points
    rubber = rubber_at_points(c.model.rubber, disc, None if f_rows is None else c.points(f_rows))
    march = ViscousMarch(disc, rubber, integrator)
    march.next_integrator, march.ev_last = integrator, ev_last  # the solve's own march
    e, ev, info = march(u)
    D = (pts.dx[pts.rows] * info["dissipation"]).sum(axis=1)
    E = np.zeros(c.n_rows)
    if not disc.sector.periodic:
        out = pts.outlet
        W = outlet_energy_density(disc, rubber, trace(disc.strain(u)), e, ev) * pts.dx[out]
        E = np.bincount(np.arange(out.size) // disc.basis.dx.shape[1], W, c.n_rows)
    return D, E


def _row_sum(c, per_point_row):
    """Sum over each element row's point rows (point row k·nq + j lies in element row k), along axis 0."""
    x = np.asarray(per_point_row)
    return x.reshape(c.n_rows, -1, *x.shape[1:]).sum(axis=1)


def model_step(c, model, T, relaxation=1.0, accuracy=None, start=None):
    """The coupling's next temperature: the fixed point T* = T_0 + Φ W(f(T*)) of the frozen-displacement
    model (``FrozenSource``), relaxed, T + ω (T* − T) (nodal, °C).

    Newton on the element-row powers W (W), from ``start`` (the previous step's W*; default the
    result's own heat): F(W) = W − W_model(τ(W)), τ = P (T_0 + Φ W) the point rows' temperatures,
    J = I − Σ_p (∂w_p/∂τ_p) P_p Φ (a point row's heat depends on its own temperature only): the
    derivatives first from one march at τ + ``MODEL_DIFFERENCE_K``, then each point row's secant
    through its last two iterates (one march per iteration); the stored energy out (≲ 1 % of P) is
    left out of J.  Stops when W moves T by less than ``accuracy`` (K; default
    and at least a tenth of ``thermal.tolerance``), or after ``MODEL_ITERATIONS`` (its last iterate:
    the coupling checks every step against the rolling solve).  Returns (T_next, iterations, W*).
    """
    T0, Phi = c.response
    P = c.probe
    tau0, Psi = P @ T0, P @ Phi
    tol = max(0.1 * c.model.thermal.tolerance, accuracy or 0.0)
    W, iterations, dw, last = (model.power if start is None else start).copy(), 0, None, None
    while iterations < MODEL_ITERATIONS:
        iterations += 1
        tau = tau0 + Psi @ W
        Wm, w = model.row_power(c.flow_factor_rows(tau))
        F = W - Wm
        if np.abs(Phi @ F).max() < tol:
            break
        if dw is None:  # a difference quotient first, then each point row's own secant
            dw = (model.row_power(c.flow_factor_rows(tau + MODEL_DIFFERENCE_K))[1] - w) / MODEL_DIFFERENCE_K
        else:
            d = tau - last[0]
            moved = np.abs(d) >= MODEL_DIFFERENCE_K
            dw[moved] = (w - last[1])[moved] / d[moved]
        last = tau, w
        J = np.eye(c.n_rows) - _row_sum(c, dw[:, None] * Psi)
        try:
            W = np.maximum(W - np.linalg.solve(J, F), 0.0)  # heat is never negative
        except np.linalg.LinAlgError:  # heat rising with T as fast as the cooling: left to the coupling's check
            break
    T_star = T0 + Phi @ W
    return T + relaxation * (T_star - T), iterations, W

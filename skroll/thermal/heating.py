"""Self-heating: the rolling solve's dissipation as the source of the section's heat problem, and the
temperature back into the rubber (docs/model.md §10).

- ``FrozenSource``: q̄(r, x3) = (1/2π) ∮ q dφ on every 3D element row, from a rolling result:
  the power the row dissipates in the sector plus the stored energy it carries out through φ+
  (which the rest of the revolution dissipates), over the row's ring volume.  Its integral is the
  whole tire's heat, P = (F_R + E_out) V (W), exactly.  At the result's displacement it is also a
  cheap model of the heat at another temperature (one viscous march, no rolling solve).
- ``steady_heating``: the fixed point T → 1/a_T(T) at the point rows → ``solve_rolling(start=
  previous, flow_factor=...)`` → q̄ → T, until T changes by less than ``thermal.tolerance``; each
  step is the fixed point of the frozen-displacement model (``model_step``, Newton).
- ``warm_up``: the implicit transient from ambient, the source refreshed by a rolling solve when
  the temperature has moved by more than ``thermal.refresh`` since the last one.

Units: the rolling side mm, N, MPa, s; the heat side SI (W, W/m³, m) and °C (``skroll.thermal.conduction``).
"""

import logging
import math
import time
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..checks.size import discretization
from ..model import resolve
from ..numerics import material
from ..numerics.tensor import trace
from ..numerics.viscous import ViscousMarch
from ..post import KMH
from ..rolling import rubber_at_points, solve_rolling
from ..scene import validate
from .conduction import Boundary, Conduction, section_mesh, shift_of_scene

log = logging.getLogger(__name__)


# loosest rolling tolerance of an inner solve of the steady coupling, and of a transient refresh
# (docs/model.md#104-coupling)
INNER_TOLERANCE_MAX = 1e-3
INNER_TOLERANCE_TRANSIENT = 1e-4
# the model step's Newton: its iterations at most, and the temperature step of its difference quotient (K)
MODEL_ITERATIONS = 30
MODEL_DIFFERENCE_K = 0.05
# contraction of the coupling assumed before one is observed (to choose the first solves' tolerance)
CONTRACTION_GUESS = 0.5


class HeatingNotConverged(RuntimeError):
    """The thermal fixed point did not converge; ``history`` holds its iterations."""

    def __init__(self, message, history):
        super().__init__(message)
        self.history = history


def mcadams_h(speed_m_s):
    """Forced-convection film coefficient of a surface in air at speed V (W/(m² K); V in m/s):
    McAdams (Heat Transmission, 1954), h = 5.7 + 3.8 V for V < 4.88 m/s, h = 7.2 V^0.78 above."""
    V = float(speed_m_s)
    return 5.7 + 3.8 * V if V < 4.88 else 7.2 * V**0.78


def film_coefficients(scene):
    """{"tread": h, "side": h, "rim": h or None} (W/(m² K)) of a scene's ``thermal`` section."""
    th = scene["thermal"]
    if th["convection"] == "mcadams":
        h = th["h_scale"] * mcadams_h(scene["operation"]["speed_kmh"] / 3.6)
        h_tread, h_side = h, h
    else:
        h_tread, h_side = th["h_tread"], th["h_side"]
    return {
        "tread": h_tread + th["tread_conductance"],
        "side": h_side,
        "rim": th["h_rim"] if th["rim"] == "convective" else None,
    }


def boundary_of(scene):
    """The conduction problem's ``Boundary`` for a scene (all films to the ambient)."""
    th, h = scene["thermal"], film_coefficients(scene)
    Ta = th["ambient_temperature"]
    films = {"tread": (h["tread"], Ta), "side": (h["side"], Ta)}
    fixed = {}
    if h["rim"] is None:
        fixed["rim"] = th["rim_temperature"]
    else:
        films["rim"] = (h["rim"], Ta)
    return Boundary(films, fixed)


def section_of(disc, refine=1):
    """The section matched to the 3D mesh's radial and axial nodes."""
    s = disc.sector
    return section_mesh(s.r, s.xi, disc.geometry.tire, s.half_model, s.plane_strain, refine)


@dataclass
class Coupling:
    """What the coupling keeps per scene: discretization, section, conduction operator, probes, and
    the section's linear response to the element rows' powers."""

    scene: dict
    disc: object
    section: object
    conduction: Conduction
    probe: object  # nodal T -> T at the point rows

    @classmethod
    def of(cls, scene, disc=None, force=False):
        scene = validate(scene)
        disc = discretization(resolve(scene), disc, "roll", force)
        th = scene["thermal"]
        section = section_of(disc, th["refine"])
        conduction = Conduction(section, th["conductivity"], th["heat_capacity"], boundary_of(scene))
        basis, rows = disc.basis, disc.points.rows
        x = basis.mapping.F(basis.X).reshape(3, -1)[:, rows[:, rows.shape[1] // 2]]
        probe = conduction.probe(np.hypot(x[0], x[1]), x[2])
        return cls(scene, disc, section, conduction, probe)

    @property
    def ambient(self):
        return self.scene["thermal"]["ambient_temperature"]

    @property
    def n_rows(self):
        return self.disc.sector.element_rows.shape[0]

    @cached_property
    def row_volume(self):
        """(n_rows,) ring volume of every 3D element row's section cells (m³)."""
        return np.bincount(self.section.cell, self.section.volume, self.n_rows)

    @cached_property
    def response(self):
        """(T_0, Φ): the steady nodal temperature (°C) is T_0 + Φ W for element-row powers W (W),
        each spread uniformly over its row's ring volume (Φ in K/W, one solve per row)."""
        steady, cell = self.conduction.steady, self.section.cell
        T0 = steady(np.zeros(cell.size))
        return T0, np.column_stack([steady((cell == k) / self.row_volume[k]) - T0 for k in range(self.n_rows)])

    def cells(self, row_power):
        """q̄ (W/m³) per section cell of the element rows' powers (W)."""
        return (row_power / self.row_volume)[self.section.cell]

    def points(self, f_rows):
        """A value per point row as one per quadrature point (constant along each row)."""
        f = np.empty(self.disc.points.phi.shape)
        f[self.disc.points.rows] = f_rows[:, None]
        return f

    def flow_factor_rows(self, T_rows):
        """(n_point_rows,) 1/a_T at the point rows' temperatures (°C)."""
        f = 1.0 / shift_of_scene(T_rows, self.scene["thermal"])
        if not np.all(np.isfinite(f) & (f > 0)):
            raise ValueError("flow factor not finite")
        return f

    def flow_factor(self, T):
        """(n_points,) 1/a_T at the quadrature points from the nodal section temperature T (°C)."""
        return self.points(self.flow_factor_rows(self.probe @ T))

    def cold_start(self, cold=None):
        """(T = ambient on the section, the rolling result there: ``cold`` if given)."""
        th = self.scene["thermal"]
        T = np.full(self.section.basis.N, self.ambient)
        if cold is None:
            uniform = th["ambient_temperature"] == th["reference_temperature"] or th["shift_law"] == "none"
            cold = self.solve(None if uniform else T)
        return T, cold

    def solve(self, T, start=None, tolerance=None):
        """The rolling result at the section temperature T (None: the scene's rubber, a_T = 1).

        ``tolerance``: a looser rolling.tolerance for an inner solve of the coupling, whose
        temperature is itself not converged yet (never tighter than the scene's).
        """
        f = None if T is None else self.flow_factor(T)
        scene = self.scene
        if tolerance is not None and tolerance > scene["rolling"]["tolerance"]:
            scene = {**scene, "rolling": {**scene["rolling"], "tolerance": tolerance}}
        return solve_rolling(scene, self.disc, start=start, flow_factor=f).but(flow_factor=f)

    def source(self, result):
        """(q̄ per section cell (W/m³), energy figures (W), the ``FrozenSource`` of the result)."""
        model = FrozenSource.of(self, result)
        return self.cells(model.power), model.figures, model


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
        s, r = result.summary, result.summary["rolling"]
        u = np.asarray(result.point_data["displacement"], float).ravel()
        ev_last = getattr(getattr(result, "start", None), "ev_last", None)
        f = getattr(result, "flow_factor", None)
        D, E = _march_shares(c, u, ev_last, None if f is None else f[c.disc.points.rows[:, 0]])
        travel = s["scene"]["tire"]["outer_radius"] + r["slip_mm_per_rad"]
        watts = c.disc.mirror * r["omega_rad_s"] * 1e-3  # W per N·mm/rad of the sector
        D_total = r["rolling_resistance_N"] * travel / c.disc.mirror
        scale_D = watts * D_total / D.sum() if D.sum() > 0 else 0.0
        if D.sum() <= 0:  # no dissipation shape: the total spread evenly
            D = np.full(D.size, D_total / D.size)
            scale_D = watts
        scale_E = 0.0
        if not c.disc.sector.periodic and r["energy_out_N"] > 0:
            scale_E = watts * r["energy_out_N"] * travel / c.disc.mirror / E.sum()
        power = _row_sum(c, scale_D * D) + scale_E * E
        speed = s["scene"]["operation"]["speed_kmh"] * KMH
        figures = {
            "power_W": (r["rolling_resistance_N"] + r["energy_out_N"]) * speed * 1e-3,
            "dissipated_power_sector_W": r["dissipated_power_W"],
            "energy_out_W": r["energy_out_N"] * speed * 1e-3,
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
    disc, scene = c.disc, c.scene
    pts = disc.points
    rubber = rubber_at_points(resolve(scene).rubber, disc, None if f_rows is None else c.points(f_rows))
    march = ViscousMarch(disc, rubber, scene["rolling"]["integrator"])
    march.next_integrator, march.ev_last = scene["rolling"]["integrator"], ev_last  # the solve's own march
    e, ev, info = march(u)
    D = (pts.dx[pts.rows] * info["dissipation"]).sum(axis=1)
    E = np.zeros(c.n_rows)
    if not disc.sector.periodic:
        out = pts.outlet
        W = material.strain_energy(trace(disc.strain(u))[out], e[:, out], ev[:, out], rubber) * pts.dx[out]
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
    tol = max(0.1 * c.scene["thermal"]["tolerance"], accuracy or 0.0)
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


def _summary(c, T, q, figures, hot, cold, iterations, seconds):
    """The ``thermal`` object of results.json."""
    sec, cond = c.section, c.conduction
    k = int(np.argmax(T))
    out, source = cond.heat_out(T, q)
    P = figures["power_W"]
    return {
        "peak_temperature_C": float(T[k]),
        "peak_r_mm": float(sec.mesh.p[0, k] * 1e3),
        "peak_x3_mm": float(sec.mesh.p[1, k] * 1e3),
        "mean_temperature_C": cond.mean(T),
        "ambient_temperature_C": c.ambient,
        "heat_out_W": out,
        "heat_out_total_W": float(sum(out.values())),
        **figures,
        "source_error": abs(figures["source_integral_W"] - P) / P if P > 0 else 0.0,
        "heat_balance_error": abs(sum(out.values()) - source) / source if source > 0 else 0.0,
        "film_coefficients_W_m2K": film_coefficients(c.scene),
        "rolling_resistance_cold_N": cold["rolling"]["rolling_resistance_N"],
        "rolling_resistance_hot_N": hot["rolling"]["rolling_resistance_N"],
        "coefficient_hot": hot["rolling"]["coefficient"],
        "coupling_iterations": iterations,
        "wall_time_s": seconds,
        "section": {"nodes": int(sec.mesh.p.shape[1]), "cells": int(sec.mesh.nelements)},
    }


@dataclass
class Heating:
    """Outcome of ``steady_heating`` / ``warm_up``: the hot rolling result, the section temperature
    (nodal, °C), the source q̄ (W/m³ per cell), the ``thermal`` summary, the transient curve."""

    result: object
    cold: object
    T: np.ndarray
    q: np.ndarray
    thermal: dict
    coupling: Coupling
    curve: list = None


def inner_tolerance(scene, change, rise):
    """The rolling tolerance worth an inner solve of the coupling: a tenth of the temperature change
    left, relative to the temperature rise (a relative error ε in F_R moves T by about ε · rise), between
    the scene's rolling.tolerance and INNER_TOLERANCE_MAX."""
    wanted = 0.1 * change / max(rise, 1.0)
    return min(max(wanted, scene["rolling"]["tolerance"]), INNER_TOLERANCE_MAX)


def steady_heating(scene, disc=None, force=False, cold=None):
    """The coupled steady state of a validated scene: ``Heating``.

    Iteration n: q̄ from the rolling result at T_{n−1} (T_0 = ambient), G(T_{n−1}) its steady
    temperature; stop when max |G(T_{n−1}) − T_{n−1}| < ``thermal.tolerance`` (reporting
    T = G(T_{n−1})), else T_n = ``model_step`` (the fixed point of the source at the result's
    displacement, relaxed by ``thermal.relaxation``) and the rolling solve at T_n, started from the
    previous one, at a rolling tolerance worth the residual expected next (``inner_tolerance``; the
    scene's once it is expected below ``thermal.tolerance``).  Raises ``HeatingNotConverged``.
    """
    t0 = time.perf_counter()
    c = Coupling.of(scene, disc, force)
    th = c.scene["thermal"]
    T, cold = c.cold_start(cold)
    result, history = cold, []
    contraction, step, W_star = CONTRACTION_GUESS, None, None
    for it in range(1, th["max_iterations"] + 1):
        q, figures, model = c.source(result)
        T_new = c.conduction.steady(q)
        change = float(np.abs(T_new - T).max())
        if step:
            contraction = change / step  # the residual left by the last model step, per K of step
        done = change < th["tolerance"]
        history.append(
            {
                "iteration": it,
                "temperature_change_K": change,
                "peak_temperature_C": float(T_new.max()),
                "rolling_resistance_N": result["rolling"]["rolling_resistance_N"],
                "power_W": figures["power_W"],
            }
        )
        log.info(
            "heat %2d: max |G(T) - T| %.3g K, peak %.2f degC, F_R %.5g N, P %.4g W",
            it,
            change,
            T_new.max(),
            result["rolling"]["rolling_resistance_N"],
            figures["power_W"],
        )
        if done:
            T = T_new
            break
        # the model's fixed point to a hundredth of the residual: the rolling solve corrects the rest
        T_next, newton, W_star = model_step(c, model, T, th["relaxation"], 0.01 * change, W_star)
        if not np.all(np.isfinite(T_next)):
            raise HeatingNotConverged("the thermal fixed point diverged (temperature not finite)", history)
        step = float(np.abs(T_next - T).max())
        expected = contraction * step
        last = expected < 0.5 * th["tolerance"] or th["shift_law"] == "none"  # without a shift: G(T) is T
        tolerance = None if last else inner_tolerance(c.scene, expected, T_next.max() - c.ambient)
        log.info("heat %2d: model step %.3g K (%d Newton its), residual ~%.2g K next", it, step, newton, expected)
        T = T_next
        result = c.solve(T, start=result, tolerance=tolerance)
    else:
        raise HeatingNotConverged(
            f"the thermal fixed point did not converge in thermal.max_iterations = {th['max_iterations']} "
            f"(last max |dT| {change:.3g} K > thermal.tolerance = {th['tolerance']:g} K): lower "
            "thermal.relaxation or raise thermal.max_iterations",
            history,
        )
    if result["scene"]["rolling"]["tolerance"] > c.scene["rolling"]["tolerance"]:
        # the reported hot state at the scene's own tolerance: its solve, its source, its temperature
        log.info("heat: the hot state again at rolling.tolerance = %g", c.scene["rolling"]["tolerance"])
        result = c.solve(T, start=result)
        q, figures, _ = c.source(result)
        T = c.conduction.steady(q)
    summary = _summary(c, T, q, figures, result, cold, it, time.perf_counter() - t0)
    summary["history"] = history
    return Heating(result, cold, T, q, summary, c)


def warm_up(scene, minutes, disc=None, force=False, cold=None, order=2):
    """The warm-up from ambient over ``minutes`` (BDF2, step ``thermal.time_step``): ``Heating`` with
    ``curve`` = rows (time_s, peak_C, mean_C, F_R_N, power_W, rolling_solves)."""
    t0 = time.perf_counter()
    c = Coupling.of(scene, disc, force)
    th = c.scene["thermal"]
    T0, cold = c.cold_start(cold)
    state = {"result": cold, "T_solved": T0, "solves": 1}
    state["q"], state["figures"], _ = c.source(cold)
    curve = [(0.0, c.ambient, c.ambient, cold["rolling"]["rolling_resistance_N"], state["figures"]["power_W"], 1)]

    def q_of(T, t):
        if th["shift_law"] != "none" and np.abs(T - state["T_solved"]).max() > th["refresh"]:
            tolerance = inner_tolerance(c.scene, th["refresh"], T.max() - c.ambient)
            state["result"] = c.solve(T, start=state["result"], tolerance=min(tolerance, INNER_TOLERANCE_TRANSIENT))
            state["q"], state["figures"], _ = c.source(state["result"])
            state["T_solved"], state["solves"] = T.copy(), state["solves"] + 1
        return state["q"]

    def record(t, T):
        r = state["result"]["rolling"]
        curve.append(
            (
                t,
                float(T.max()),
                c.conduction.mean(T),
                r["rolling_resistance_N"],
                state["figures"]["power_W"],
                state["solves"],
            )
        )

    dt = th["time_step"]
    n = max(1, math.ceil(minutes * 60.0 / dt - 1e-9))
    T = c.conduction.transient(T0, q_of, minutes * 60.0 / n, n, order=order, callback=record)
    summary = _summary(
        c, T, state["q"], state["figures"], state["result"], cold, state["solves"], time.perf_counter() - t0
    )
    summary.update(
        minutes=minutes, time_step_s=minutes * 60.0 / n, steps=n, stored_heat_J=c.conduction.stored(T, c.ambient)
    )
    summary["storage_rate_W"] = summary["source_integral_W"] - summary["heat_out_total_W"]
    del summary["heat_balance_error"]  # not at steady state: the difference is being stored
    return Heating(state["result"], cold, T, state["q"], summary, c, curve)


def write_heating(heating, out_dir):
    """results.json (the hot rolling summary with a ``thermal`` object), fields.vtu (the hot rolling
    fields), thermal.vtu (section: T °C at the nodes, q̄ W/m³ per cell; coordinates mm) and, for a
    warm-up, warmup.csv; each atomically.  Returns the directory."""
    from pathlib import Path

    import meshio

    from ..output import atomic_write, open_atomic, write_results

    out = Path(out_dir)
    (out / "thermal.vtu").unlink(missing_ok=True)
    (out / "warmup.csv").unlink(missing_ok=True)
    mesh = heating.coupling.section.mesh
    points = np.vstack([mesh.p * 1e3, np.zeros(mesh.p.shape[1])]).T  # (r, x3, 0) in mm
    section = meshio.Mesh(
        points,
        [("quad", mesh.t.T)],
        point_data={"temperature_C": heating.T},
        cell_data={"heat_source_W_m3": [heating.q]},
    )
    atomic_write(out / "thermal.vtu", lambda tmp: section.write(str(tmp)))
    if heating.curve is not None:
        with open_atomic(out / "warmup.csv", newline="") as f:
            f.write("time_s,peak_temperature_C,mean_temperature_C,rolling_resistance_N,power_W,rolling_solves\n")
            for row in heating.curve:
                f.write(",".join(f"{v:.10g}" for v in row) + "\n")
    heating.result.summary["thermal"] = heating.thermal
    write_results(heating.result, out)
    return out

"""Self-heating: the rolling solve's dissipation as the source of the section's heat problem, and the
temperature back into the rubber (docs/model.md §10).

- ``revolution_source``: q̄(r, x3) = (1/2π) ∮ q dφ on every 3D element row, from a rolling result:
  the power the row dissipates in the sector plus the stored energy it carries out through φ+
  (which the rest of the revolution dissipates), over the row's ring volume.  Its integral is the
  whole tire's heat, P = (F_R + E_out) V (W), exactly.
- ``steady_heating``: the fixed point T → 1/a_T(T) at the point rows → ``solve_rolling(start=
  previous, flow_factor=...)`` → q̄ → T, until T changes by less than ``thermal.tolerance``.
- ``warm_up``: the implicit transient from ambient, the source refreshed by a rolling solve when
  the temperature has moved by more than ``thermal.refresh`` since the last one.

Units: the rolling side mm, N, MPa, s; the heat side SI (W, W/m³, m) and °C (``skroll.thermal``).
"""

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from . import material
from .discretize import for_scene
from .post import KMH
from .rolling import rubber_of, solve_rolling
from .scene import validate
from .tensor import trace
from .thermal import Boundary, Conduction, section_mesh, shift_of_scene
from .viscous import ViscousMarch

log = logging.getLogger(__name__)


# loosest rolling tolerance of an inner solve of the steady coupling, and of a transient refresh
# (docs/numerics.md#self-heating-coupling)
INNER_TOLERANCE_MAX = 1e-3
INNER_TOLERANCE_TRANSIENT = 1e-4


class Aitken:
    """Aitken's dynamic relaxation of a vector fixed point T = G(T) (Irons & Tuck 1969; as used for
    partitioned fluid-structure coupling, Küttler & Wall 2008): T ← T + ω_n r_n, r_n = G(T_n) − T_n,
    ω_n = −ω_{n−1} r_{n−1}·(r_n − r_{n−1}) / |r_n − r_{n−1}|², from ω_0 and clipped to [0.05, 1].
    The coupling's map is strongly decreasing (hot rubber dissipates less), so the plain iteration
    oscillates; the relaxation finds the damping from the observed residuals."""

    def __init__(self, omega0):
        self.omega, self.previous = omega0, None

    def step(self, T, r):
        if self.previous is not None:
            dr = r - self.previous
            denom = float(dr @ dr)
            if denom > 0:
                self.omega = float(np.clip(-self.omega * (self.previous @ dr) / denom, 0.05, 1.0))
        self.previous = r
        return T + self.omega * r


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
    return section_mesh(s.r, s.xi, disc.scene["tire"], s.half_model, s.plane_strain, refine)


@dataclass
class Coupling:
    """What the coupling keeps per scene: discretization, section, conduction operator, probes."""

    scene: dict
    disc: object
    section: object
    conduction: Conduction
    probe: object  # nodal T -> T at the point rows
    history: list = field(default_factory=list)

    @classmethod
    def of(cls, scene, disc=None, force=False):
        scene = validate(scene)
        disc = for_scene(scene, disc, "roll", force)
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

    def flow_factor(self, T):
        """(n_points,) 1/a_T at the quadrature points from the nodal section temperature T (°C)."""
        rows = self.disc.points.rows
        f_rows = 1.0 / shift_of_scene(self.probe @ T, self.scene["thermal"])
        f = np.empty(self.disc.points.phi.shape)
        f[rows] = f_rows[:, None]
        if not np.all(np.isfinite(f) & (f > 0)):
            raise ValueError("flow factor not finite")
        return f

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
        result = solve_rolling(scene, self.disc, start=start, flow_factor=f)
        result.flow_factor = f
        return result

    def source(self, result):
        """(q̄ per section cell (W/m³), energy figures (W)) of a rolling result: ``revolution_source``."""
        return revolution_source(
            result, self.disc, rubber_of(self.scene, self.disc, getattr(result, "flow_factor", None)), self.section
        )


def revolution_source(result, disc, rubber, section):
    """The revolution-averaged heat source q̄ (W/m³) on the section's cells, and the energy figures.

    Per 3D element row k, D_k = ∫ f̃ S^v:S^v dV (N·mm/rad, the sector's dissipation) and E_k = the
    stored energy leaving through φ+ per radian (on a closed ring 0): their shapes from a march of
    the result's displacement, their totals scaled to the solve's F_R (R0 + s) and E_out (R0 + s),
    so that ∫ q̄ dV = (F_R + E_out) V exactly.  q̄_k = mirror ω (D_k + E_k) / V_k, V_k the ring
    volume 2π mirror ∫ r dA of the row's section cells.
    """
    s, r = result.summary, result.summary["rolling"]
    pts = disc.points
    nq = disc.basis.dx.shape[1]
    n_rows = disc.sector.element_rows.shape[0]
    u = np.asarray(result.point_data["displacement"], float).ravel()
    travel = s["scene"]["tire"]["outer_radius"] + r["slip_mm_per_rad"]
    e, ev, info = ViscousMarch(disc, rubber, s["scene"]["rolling"]["integrator"])(u)
    D = np.bincount(np.arange(pts.rows.shape[0]) // nq, (pts.dx[pts.rows] * info["dissipation"]).sum(axis=1), n_rows)
    D_total = r["rolling_resistance_N"] * travel / disc.mirror
    D = D * (D_total / D.sum()) if D.sum() > 0 else np.full(n_rows, D_total / n_rows)
    E = np.zeros(n_rows)
    if not disc.sector.periodic and r["energy_out_N"] > 0:
        out = pts.outlet
        W = material.strain_energy(trace(disc.strain(u))[out], e[:, out], ev[:, out], rubber) * pts.dx[out]
        E = np.bincount(np.arange(out.size) // nq, W, n_rows)
        E = E * (r["energy_out_N"] * travel / disc.mirror / E.sum())
    omega = r["omega_rad_s"]
    row_power = disc.mirror * omega * (D + E) * 1e-3  # W per element row (whole tire)
    volume = section.volume  # m³ per cell
    row_volume = np.bincount(section.cell, volume, n_rows)
    q = row_power[section.cell] / row_volume[section.cell]
    speed = s["scene"]["operation"]["speed_kmh"] * KMH
    figures = {
        "power_W": (r["rolling_resistance_N"] + r["energy_out_N"]) * speed * 1e-3,
        "dissipated_power_sector_W": r["dissipated_power_W"],
        "energy_out_W": r["energy_out_N"] * speed * 1e-3,
        "source_integral_W": float(q @ volume),
    }
    return q, figures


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

    Iteration n: q̄ from the rolling result at T_{n−1} (T_0 = ambient), G(T_{n−1}) the steady
    temperature of q̄; stop when max |G(T_{n−1}) − T_{n−1}| < ``thermal.tolerance`` (T_n = G(T_{n−1})),
    else T_n = T_{n−1} + ω_n (G(T_{n−1}) − T_{n−1}) with Aitken's ω_n (from ``thermal.relaxation``), and
    the rolling solve at T_n, started from the previous one.  Raises ``HeatingNotConverged``.
    """
    t0 = time.perf_counter()
    c = Coupling.of(scene, disc, force)
    th = c.scene["thermal"]
    T, cold = c.cold_start(cold)
    result, history = cold, []
    relax = Aitken(th["relaxation"])
    for it in range(1, th["max_iterations"] + 1):
        q, figures = c.source(result)
        T_new = c.conduction.steady(q)
        change = float(np.abs(T_new - T).max())
        done = change < th["tolerance"]
        # without a shift the map does not depend on T: the full step
        T = T_new if done or th["shift_law"] == "none" else relax.step(T, T_new - T)
        history.append(
            {
                "iteration": it,
                "temperature_change_K": change,
                "peak_temperature_C": float(T.max()),
                "rolling_resistance_N": result["rolling"]["rolling_resistance_N"],
                "power_W": figures["power_W"],
            }
        )
        log.info(
            "heat %2d: max |dT| %.3g K, peak %.2f degC, F_R %.5g N, P %.4g W",
            it,
            change,
            T.max(),
            result["rolling"]["rolling_resistance_N"],
            figures["power_W"],
        )
        if done:
            break
        if not np.all(np.isfinite(T)):
            raise HeatingNotConverged("the thermal fixed point diverged (temperature not finite)", history)
        result = c.solve(T, start=result, tolerance=inner_tolerance(c.scene, change, T.max() - c.ambient))
    else:
        raise HeatingNotConverged(
            f"the thermal fixed point did not converge in thermal.max_iterations = {th['max_iterations']} "
            f"(last max |dT| {change:.3g} K > thermal.tolerance = {th['tolerance']:g} K): lower "
            "thermal.relaxation or raise thermal.max_iterations",
            history,
        )
    if result["scene"]["rolling"]["tolerance"] > c.scene["rolling"]["tolerance"]:
        # the reported hot state at the scene's own tolerance: its solve, its source, its temperature
        result = c.solve(T, start=result)
        q, figures = c.source(result)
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
    state["q"], state["figures"] = c.source(cold)
    curve = [(0.0, c.ambient, c.ambient, cold["rolling"]["rolling_resistance_N"], state["figures"]["power_W"], 1)]

    def q_of(T, t):
        if th["shift_law"] != "none" and np.abs(T - state["T_solved"]).max() > th["refresh"]:
            tolerance = inner_tolerance(c.scene, th["refresh"], T.max() - c.ambient)
            state["result"] = c.solve(T, start=state["result"], tolerance=min(tolerance, INNER_TOLERANCE_TRANSIENT))
            state["q"], state["figures"] = c.source(state["result"])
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

    from .output import atomic_write, open_atomic, write_results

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

"""Post-processing: the summary that becomes ``results.json`` and the fields of ``fields.vtu``.

Pressures are evaluated at the tread quadrature points, where the penalty
law holds (at the nodes the bilinear trace of u cannot follow the parabolic
gap, and kn·(g° − u_n) there is off by kn·h²/(12 R), several MPa at
kn = 2000 MPa/mm).  The profile along x3 = 0 is extrapolated from the two
point lines nearest that plane as an even function of x3:
p(0) = (p1 δ2² − p2 δ1²)/(δ2² − δ1²).
"""

import math
import resource
import sys

import numpy as np

from .checks.quality import assess
from .checks.scope import check_scope
from .numerics import energy, friction, material
from .numerics.contact import patch_extent
from .numerics.tensor import element_mean, to_cartesian, to_tensor, trace
from .result import RollingResult, StaticResult, from_summary

KMH = 1e6 / 3600.0  # mm/s per km/h


def finished(model, disc, summary, u, pressure, cell_data, point_data=None):
    """The ``StaticResult`` or ``RollingResult`` (by summary["mode"]) of a solve: its summary with the mesh
    size and the quality gate, and its fields (u and the contact pressure at the nodes, and the given)."""
    mesh = disc.sector.mesh
    summary["mesh"] = {
        "elements": int(mesh.nelements),
        "nodes": int(mesh.p.shape[1]),
        "dofs": int(u.size),
        "free_dofs": int((~disc.sector.fixed).sum()),
        "tread_points": int(disc.surface.n_points),
        "half_model": disc.mirror == 2.0,
    }
    point_data = {
        "displacement": u.reshape(-1, 3),
        "contact_pressure": nodal_pressure(disc, pressure),
        **(point_data or {}),
    }
    summary["quality"] = assess(summary, model)
    cls = RollingResult if summary["mode"] == "rolling" else StaticResult
    return from_summary(cls, summary, model=model, sector=disc.sector, point_data=point_data, cell_data=cell_data)


def nodal_pressure(disc, pressure):
    """Lumped L2 projection of point pressures onto the tread nodes (0 elsewhere)."""
    n = disc.surface.n_points
    N = disc.surface.interpolation[:n, 0::3]
    w = disc.surface.weight.ravel()
    mass = N.T @ w
    out = np.zeros(N.shape[1])
    on = mass > 0
    out[on] = (N.T @ (w * pressure))[on] / mass[on]
    return out


def central_line_values(disc, values):
    """(x2, values at x3 = 0) extrapolated from the two point lines nearest x3 = 0."""
    values = values.reshape(disc.surface.weight.shape)
    if disc.sector.plane_strain:  # the solution does not depend on x3
        return disc.surface.x[1][0], values[0]
    x3 = disc.surface.x[2][:, 0]
    on_plane = np.flatnonzero(np.abs(x3) < 1e-9)
    if on_plane.size:  # nodal rule: a line of points lies on x3 = 0
        return disc.surface.x[1][on_plane[0]], values[on_plane[0]]
    order = np.flatnonzero(x3 > 0)[np.argsort(x3[x3 > 0])][:2]
    (d1, d2), (v1, v2) = x3[order], values[order]
    return disc.surface.x[1][order[0]], (v1 * d2**2 - v2 * d1**2) / (d2**2 - d1**2)


def contact_summary(model, disc, overlap, pressure):
    """Contact patch measures and the central profile (mm, mm², MPa)."""
    R0, H0 = model.tire.outer_radius, model.tire.tread_width
    kn = model.contact.normal_penalty
    phi = disc.sector.phi
    x2, d0 = central_line_values(disc, overlap)
    start, end = patch_extent(x2, d0, R0 * math.sin(phi[0]), R0 * math.sin(phi[-1]))
    shape = disc.surface.weight.shape
    x3 = disc.surface.x[2][:, 0]
    column = int(np.argmin(np.abs(disc.surface.x[1][0] - 0.5 * (start + end)))) if np.isfinite(start) else 0
    lo_edge = 0.0 if disc.mirror == 2.0 else -0.5 * H0
    if disc.sector.plane_strain:
        width = H0 if np.isfinite(start) else 0.0
    else:
        a, b = patch_extent(x3, overlap.reshape(shape)[:, column], lo_edge, 0.5 * H0)
        width = float((b - a) * disc.mirror) if np.isfinite(a) else 0.0
    k = int(np.argmax(pressure))
    contact = {
        "length_mm": float(end - start) if np.isfinite(start) else 0.0,
        "width_mm": width,
        "area_mm2": float(disc.mirror * disc.surface.weight.ravel()[overlap > 0].sum()),
        "peak_pressure_MPa": float(pressure[k]),
        "peak_pressure_x2_mm": float(disc.surface.x[1].ravel()[k]),
        "peak_pressure_x3_mm": float(disc.surface.x[2].ravel()[k]),
        "x2_start_mm": float(start),
        "x2_end_mm": float(end),
        "points_per_contact_line": int((overlap.reshape(shape) > 0).sum(axis=1).max()),
        "patch_half_angle_rad": float(np.abs(disc.tread.phi.ravel()[overlap > 0]).max(initial=0.0)),
    }
    profile = {"x2_mm": x2.tolist(), "pressure_MPa": (kn * np.maximum(d0, 0.0)).tolist()}
    return contact, profile


def stress_fields(disc, sigma):
    """Element-mean Cauchy stress (MPa), its von Mises stress and the hydrostatic pressure of point stresses.

    sigma: (6, n_points) Cartesian stress at the quadrature points (``material.stress``).
    """
    mean = to_tensor(element_mean(sigma.reshape((6,) + disc.basis.dx.shape), disc.basis.dx))  # (3, 3, ne)
    s = mean - np.eye(3)[:, :, None] * np.trace(mean) / 3.0
    return {
        "stress": mean.transpose(2, 0, 1).reshape(-1, 9),
        "mises_stress": np.sqrt(1.5 * np.einsum("ije,ije->e", s, s)),
        "hydrostatic_pressure": -np.trace(mean) / 3.0,
    }


def rolling_result(ops, state, out, converged, reason, history, iterations):
    """The ``RollingResult`` of a rolling solve from its operators, final state and last iterate."""
    model, disc = ops.model, ops.disc
    u, approach, slip = out.u, float(out.z[0]), float(out.z[1])
    speed = model.operation.speed_kmh * KMH
    travel = ops.law.travel(model.tire.outer_radius, slip)  # mm of drum surface per radian of tire rotation
    omega = speed / travel
    overlap = disc.tread.gap_shape + approach - disc.normal @ u
    check_scope(model, approach, overlap, disc, out.active)
    eps = disc.strain(u)
    forces = energy.contact_forces(disc, out.p_n, out.p_t2, u)
    contact, profile = _rolling_contact(model, disc, state, out, overlap)
    traction, extra_fields = _traction(ops, out, forces, travel, omega, profile)
    rolling = _rolling_answers(ops, out, trace(eps), forces, traction, travel)
    summary = {
        "mode": "rolling",
        "converged": converged,
        **({} if converged else {"reason": reason}),
        "load_N": disc.mirror * float(disc.tread.w @ out.p_n),
        "approach_mm": approach,
        "contact": contact,
        "profile": profile,
        "rolling": rolling,
        "traction": traction,
        "solver": _rolling_stats(state, iterations, history),
    }
    cells = _rolling_cell_fields(disc, ops.rubber, eps, out.e, out.ev, omega)
    return finished(model, disc, summary, u, out.p_n, cells, extra_fields)


def _rolling_contact(model, disc, state, out, overlap):
    """The patch and central profile of a rolling state, with its contact set's consistency and pinning."""
    contact, profile = contact_summary(model, disc, overlap, out.p_n)
    wrong_side = (overlap > 0) != out.active
    pinned = state.contact.pinning.pinned
    contact["active_set_frozen"] = pinned is not None
    contact["pinned_points"] = 0 if pinned is None else int(pinned.sum())
    contact["inconsistent_points"] = int(wrong_side.sum())
    contact["inconsistent_pressure_MPa"] = (
        float(model.contact.normal_penalty * np.abs(overlap[wrong_side]).max()) if wrong_side.any() else 0.0
    )
    contact["entry_x2_mm"] = contact["x2_start_mm"]
    contact["exit_x2_mm"] = contact["x2_end_mm"]
    profile["shear_MPa"] = central_line_values(disc, out.p_t2)[1].tolist()
    return contact, profile


def _rolling_answers(ops, out, theta, forces, traction, travel):
    """The ``rolling`` section: F_R by dissipation, drum torque and stress power, the energy out and balance,
    the speeds, the slip and the march's diagnostics (``traction`` loses its "drum_force")."""
    model, disc, rubber, info = ops.model, ops.disc, ops.rubber, out.info
    speed = model.operation.speed_kmh * KMH
    F_R = out.rolling_resistance
    E_out = energy.stored_energy_out(disc, rubber, theta, out.e, out.ev) / travel
    drum = traction.pop("drum_force")
    dissipated = F_R + traction["friction_force_N"]
    supplied = F_R + traction["friction_force_N"] + E_out + traction["axle_force_equivalent_N"]
    scale = max(dissipated, abs(traction["axle_force_equivalent_N"]))
    return {
        "rolling_resistance_N": F_R,
        "rolling_resistance_drum_N": drum,
        "rolling_resistance_stress_power_N": energy.stress_power(disc, rubber, theta, out.e, out.ev) / travel,
        "energy_out_N": E_out,
        # over the largest power flow: driven or braked, the axle's power dwarfs the dissipation
        "energy_balance_error": abs(supplied - drum) / scale if scale > 0 else float("nan"),
        "coefficient": F_R / model.operation.load,
        "omega_rad_s": speed / travel,
        "omega_drum_rad_s": speed / model.drum.radius,
        "slip_mm_per_rad": float(out.z[1]),
        "axle_torque_Nmm": out.torque,
        "axle_force_x2_N": forces["axle_force_x2"],
        "dissipated_power_W": energy.power_W(F_R, speed),
        "integrator": model.rolling.integrator,
        "rk4_stability_exceeded": model.rolling.integrator == "rk4" and bool(info.get("rk4_stability_exceeded", False)),
        "max_step_stiffness": float(info.get("max_step_stiffness", float("nan"))),
        "full_revolution": disc.sector.periodic,
        "periodicity_error": float(info.get("periodicity_error", 0.0)),
    }


def _rolling_stats(state, iterations, history):
    """The ``solver`` section of a rolling solve: the linear solver's and the march's counts, the timings."""
    stats = {**state.contact.system.stats, **state.march.counts}
    stats.update(
        iterations=iterations,
        wall_time_s=state.timing["total_s"],
        peak_memory_mb=peak_memory_mb(),
        timing=state.timing,
        history=history,
    )
    return stats


def _traction(ops, out, forces, travel, omega, profile):
    """The tangential results of docs/model.md §9: forces, moments, friction, zones; and the tread fields.

    Signs: F2 = mirror ∫ p_t2 dA is the drum's force on the tire along e2 (the direction
    the tread moves through the patch; > 0 in free rolling and braking, < 0 driving);
    F3 = ∫ p_t3 dA; M_z = ∫ (y2 t3 − y3 t2) dA about x1; the axle torque M_t > 0 brakes.
    The dict's "drum_force" (popped by the caller) is F_R,drum = ∫ (p_t2 cos α + p_t3 sin α) dA.
    """
    model, disc, law = ops.model, ops.disc, ops.law
    tread, mirror = disc.tread, disc.mirror
    half = mirror == 2.0
    p_t3 = np.zeros_like(out.p_t2) if out.p_t3 is None else out.p_t3
    y = (disc.interpolation @ out.u).reshape(3, -1)
    y2, y3 = tread.x2 + y[1], disc.surface.x[2].ravel() + y[2]
    F2 = forces["drum_force"]
    F3 = 0.0 if half else float(tread.w @ p_t3)
    drum = F2
    if law.tan_alpha:
        drum = (F2 + law.tan_alpha * F3) / math.sqrt(1.0 + law.tan_alpha**2)
    free = law.slip is None and law.torque == 0.0
    axle = 0.0 if free else float(out.torque)
    drive = model.operation.drive
    kappa = model.operation.slip_ratio if drive == "slip_ratio" else float("nan")
    load = mirror * float(tread.w @ out.p_n)
    traction = {
        "drum_force": drum,
        "friction_coefficient": law.mu,
        "drive": drive,
        "slip_angle_deg": model.operation.slip_angle,
        "slip_ratio": kappa,
        "axle_torque_Nmm": float(out.torque),
        "axle_torque_target_Nmm": float("nan") if law.slip is not None else law.torque,
        "axle_power_W": axle * omega * 1e-3,
        "axle_force_equivalent_N": axle / travel,
        "longitudinal_force_N": F2,
        "lateral_force_N": F3,
        "aligning_moment_Nmm": 0.0 if half else float(tread.w @ (y2 * p_t3 - y3 * out.p_t2)),
        "pressure_centre_x3_mm": 0.0 if half or load == 0 else float(tread.w @ (out.p_n * y3)) / (load / mirror),
        "force_over_load": math.hypot(F2, F3) / load if load > 0 else float("nan"),
        "friction_force_N": 0.0,
        "friction_power_W": 0.0,
        "sliding_fraction": 0.0,
    }
    if out.friction is None:
        return traction, {}
    return traction, _friction(ops, out, p_t3, travel, load, traction, profile)


def _friction(ops, out, p_t3, travel, load, traction, profile):
    """With friction: the Coulomb answers into ``traction`` and ``profile``; the tread's sliding displacement
    and tangential traction fields (point data)."""
    model, disc, law = ops.model, ops.disc, ops.law
    tread, mirror = disc.tread, disc.mirror
    speed = model.operation.speed_kmh * KMH
    march, zones = out.friction["march"], out.friction["zones"]
    shape = tread.phi.shape
    P_f = mirror * friction.friction_power(march.work, tread.w.reshape(shape), tread.phi)
    wrong = (np.abs(march.excess) * march.active * ((march.excess > 0) != march.sliding)).ravel()
    violation = mirror * float(tread.w @ wrong)
    # the solved traction against the march at the solved state: 0 at the Coulomb fixed point
    mismatch = np.hypot(out.p_t2 - march.p_t[0].ravel(), p_t3 - march.p_t[1].ravel())
    traction.update(
        coulomb_residual=float(mismatch.max(initial=0.0) / max(float(out.p_n.max(initial=0.0)), 1e-300)),
        friction_force_N=P_f / travel,
        friction_power_W=energy.power_W(P_f / travel, speed),
        sliding_fraction=zones.patch_fraction,
        slip_partition_frozen=bool(out.friction["frozen"]),
        coulomb_excess_MPa=float(np.max(march.excess * march.active * ~march.sliding, initial=0.0)),
        # a frozen partition's cost: sticking past μ p_n, or sliding short of it (slip against the traction),
        # as the tangential force it misplaces (N) and over the friction capacity μ F1
        coulomb_violation_N=violation,
        coulomb_violation=violation / (law.mu * load) if load > 0 else float("nan"),
        coulomb_violation_peak_MPa=float(np.max(wrong, initial=0.0)),
        slip_zones=_zones_table(disc, zones),
    )
    profile["friction_bound_MPa"] = central_line_values(disc, march.bound.ravel())[1].tolist()
    profile["sliding"] = central_line_values(disc, march.sliding.ravel().astype(float))[1].tolist()
    zeros = np.zeros(disc.sector.mesh.p.shape[1])
    point_data = {  # (0, e2, e3) components, lumped L2 projections on the tread nodes like the pressure
        "sliding_displacement": np.column_stack([zeros, *(nodal_pressure(disc, q.ravel()) for q in march.q)]),
        "tangential_traction": np.column_stack([zeros, *(nodal_pressure(disc, p) for p in (out.p_t2, p_t3))]),
    }
    return point_data


def _zones_table(disc, zones):
    """Per tread line in contact: x3 and the entry, stick→slip transition and exit x2 (mm), sliding fraction."""
    R0 = disc.geometry.tire.outer_radius
    x3 = disc.surface.x[2][:, 0]
    rows = []
    for k in np.flatnonzero(np.isfinite(zones.entry)):

        def x2(phi):
            return float(R0 * math.sin(phi)) if math.isfinite(phi) else None

        rows.append(
            {
                "x3_mm": float(x3[k]),
                "entry_x2_mm": x2(zones.entry[k]),
                "transition_x2_mm": x2(zones.transition[k]),
                "exit_x2_mm": x2(zones.exit[k]),
                "sliding_fraction": float(zones.fraction[k]),
            }
        )
    return rows


def _rolling_cell_fields(disc, rubber, eps, e, ev, omega):
    """Stress (with the viscous branch), viscous strain and heat source, element means."""
    ev_cartesian = to_cartesian(ev, disc.points.phi)
    cell = stress_fields(disc, material.stress(eps, ev_cartesian, rubber))
    cell["heat_source_W_m3"] = energy.heat_source(disc, rubber, e, ev, omega)
    mean_ev = to_tensor(element_mean(ev_cartesian.reshape((6,) + disc.basis.dx.shape), disc.basis.dx))
    cell["viscous_strain"] = mean_ev.transpose(2, 0, 1).reshape(-1, 9)
    return cell


def peak_memory_mb():
    """Peak resident memory of this process (MB)."""
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / 1024.0**2 if sys.platform == "darwin" else rss / 1024.0

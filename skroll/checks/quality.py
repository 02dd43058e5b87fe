"""Is a converged answer trustworthy?  The checks every result carries (docs/numerics.md#quality-gate).

A fixed point can converge and still be nonsense: a load so small that F_R is rounding
noise, a mesh so coarse that the contact patch falls between two tread points, a march
past its stability limit.  ``assess`` runs the checks below on a result's summary and
returns the ``quality`` object of results.json: every check with its value, limit and
outcome, a verdict ``trusted`` and, for each failed check, a reason that names the scene
field to change.  Limits are data (``LIMITS``), each with the measurement behind it in
docs/numerics.md.
"""

import math

from ..numerics.accelerate import contraction_bound
from ..numerics.active_set import INCONSISTENT_PRESSURE
from .scope import SMALL_STRAIN_LIMIT

LIMITS = {
    # |F_R + E_out − F_R,drum| / F_R: 0.9 % on the default mesh, 6.9 % on 24×4×3; F_R,drum converges
    # at first order, so past 10 % the mesh does not resolve the adhesion zone
    "energy_balance": 0.10,
    # contact points along the tread line with the most of them (14 on the default mesh)
    "points_per_contact_line": 3,
    # |F1 − target| / target and |M_t| / (F1 R0): the solve meets both to 1e-6
    "load_error": 1e-6,
    "torque_error": 1e-6,
    # pressure at points on the wrong side of a frozen contact set, over the peak pressure
    "inconsistent_pressure": INCONSISTENT_PRESSURE,
    # max |p_t − p_t(march at the result)| / peak pressure with friction: the stick/slip fixed point
    "coulomb_residual": 0.01,
    # the tangential force a frozen stick/slip partition misplaces (its points sticking past μ p_n or
    # sliding short of it), over the friction capacity μ F1
    "coulomb_violation": 0.01,
    # the error of the peak pressure the penalty's compliance leaves, estimated as PENALTY_ERROR_PER_COMPLIANCE
    # times its penetration p_max/kn over the gap closed across the patch, L²/(8 R_eff) (docs/numerics.md#quality-gate)
    "penalty_error": 0.01,
}
# peak-pressure error per unit of the penalty's relative compliance η = (p_max/kn) / (L²/(8 R_eff)): measured
# 0.22–0.36 (the largest kept) against a 100× stiffer penalty on elastic plane-strain rollers (G = 100, 300,
# 1000 MPa, η 0.004–0.14) and the paper's tire (η 6·10⁻⁴): tests/test_hard_cases.py, docs/numerics.md
PENALTY_ERROR_PER_COMPLIANCE = 0.36


def assess(summary, model):
    """The ``quality`` object of a static or rolling summary of ``model`` (skroll.model.Model):
    {"trusted", "checks", "reasons"}."""
    checks = [
        _check(
            "converged",
            summary["converged"],
            True,
            summary["converged"],
            f"the solve did not converge: {summary.get('reason', '')}",
        )
    ]
    checks += _contact_checks(summary, model)
    if "rolling" in summary:
        checks += _rolling_checks(summary, model)
    checks.append(_penalty_check(summary["contact"], model))  # (last: the earlier checks keep their places)
    reasons = [c["reason"] for c in checks if not c["passed"]]
    return {
        "trusted": not reasons,
        "checks": [{k: v for k, v in c.items() if k != "reason"} for c in checks],
        "reasons": reasons,
    }


def _check(name, value, limit, passed, reason):
    return {"name": name, "value": value, "limit": limit, "passed": bool(passed), "reason": reason}


def _contact_checks(summary, model):
    c, target = summary["contact"], model.operation.load
    m = model.mesh
    n = c["points_per_contact_line"]
    spacing = 2.0 * m.fine_half_angle * model.tire.outer_radius / m.n_fine
    load_error = abs(summary["load_N"] - target) / target
    thickness = model.tire.outer_radius - model.tire.inner_radius
    checks = [
        _check(
            "load_met",
            load_error,
            LIMITS["load_error"],
            load_error <= LIMITS["load_error"],
            f"the load is met to {load_error:.2g} of operation.load only",
        ),
        _check(
            "patch_resolved",
            n,
            LIMITS["points_per_contact_line"],
            n >= LIMITS["points_per_contact_line"],
            f"the contact patch ({c['length_mm']:.3g} mm long) spans {n} tread point(s) per line, fewer than "
            f"{LIMITS['points_per_contact_line']}, the points {spacing:.3g} mm apart: refine mesh.n_fine = "
            f"{m.n_fine} (or narrow mesh.fine_half_angle = {m.fine_half_angle:g} rad), or raise "
            f"operation.load = {target:g} N if the patch is meant to be this small",
        ),
        _check(
            "patch_in_fine_zone",
            c["patch_half_angle_rad"],
            m.fine_half_angle,
            c["patch_half_angle_rad"] <= m.fine_half_angle,
            f"the contact patch reaches {c['patch_half_angle_rad']:.3g} rad, outside the uniformly fine zone "
            f"mesh.fine_half_angle = {m.fine_half_angle:g} rad: widen it",
        ),
        _check(
            "small_strain",
            summary["approach_mm"] / thickness,
            SMALL_STRAIN_LIMIT,
            summary["approach_mm"] <= SMALL_STRAIN_LIMIT * thickness,
            "the approach u0 is beyond the small-strain range: lower operation.load",
        ),
    ]
    frozen = c.get("inconsistent_pressure_MPa", 0.0) / max(c["peak_pressure_MPa"], 1e-300)
    checks.append(
        _check(
            "contact_set_consistent",
            frozen,
            LIMITS["inconsistent_pressure"],
            frozen <= LIMITS["inconsistent_pressure"],
            f"the contact set cycled; with its flipping points pinned, {c.get('inconsistent_points', 0)} point(s) "
            f"are on the wrong side ({100 * frozen:.2g} % of the peak pressure)",
        )
    )
    return checks


def penalty_error(contact, model):
    """(estimated relative error of the peak pressure, penetration p_max/kn (mm), gap closed across the patch
    L²/(8 R_eff) (mm)) of the penalty's compliance: the error is ``PENALTY_ERROR_PER_COMPLIANCE`` times the
    penetration over the gap; 1/R_eff = 1/R0 + 1/Rd, L the central line's contact length (no patch: inf)."""
    sink = contact["peak_pressure_MPa"] / model.contact.normal_penalty
    closure = contact["length_mm"] ** 2 / 8.0 * (1.0 / model.tire.outer_radius + 1.0 / model.drum.radius)
    return (PENALTY_ERROR_PER_COMPLIANCE * sink / closure if closure > 0 else math.inf), sink, closure


def _penalty_check(c, model):
    err, sink, closure = penalty_error(c, model)
    kn, limit = model.contact.normal_penalty, LIMITS["penalty_error"]
    # the error falls as 1/kn and a little faster, the patch shortening; half again for that
    stiffer = 1.5 * kn * err / limit if math.isfinite(err) else 10.0 * kn
    return _check(
        "penalty_stiff_enough",
        err,
        limit,
        err <= limit,
        f"the penalty's compliance lowers the peak pressure by about {100 * err:.2g} % (the tread sinks {sink:.3g} mm "
        f"at the peak, against a gap of {closure:.3g} mm closed across the {c['length_mm']:.3g} mm patch): raise "
        f"contact.normal_penalty = {kn:g} MPa/mm to at least {stiffer:.3g}",
    )


def _rolling_checks(summary, model):
    r = summary["rolling"]
    tr = summary.get("traction", {})
    target = tr.get("axle_torque_target_Nmm", 0.0)
    prescribed_slip = not math.isfinite(target)  # a slip ratio: the torque is an output
    torque = 0.0 if prescribed_slip else abs(r["axle_torque_Nmm"] - target)
    torque /= model.operation.load * model.tire.outer_radius
    checks = _energy_checks(r, tr, model, free=not prescribed_slip and target == 0.0) + [
        _check(
            "torque_met",
            torque,
            LIMITS["torque_error"],
            torque <= LIMITS["torque_error"],
            f"the axle torque misses its target {target:g} N.mm (by {torque:.2g} F1 R0): the solve did not converge",
        ),
        _check(
            "rk4_stable",
            r["max_step_stiffness"],
            2.785,
            not r["rk4_stability_exceeded"],
            'rk4 steps exceeded their stability limit: use rolling.integrator = "implicit" or refine mesh.n_fine',
        ),
    ]
    return checks + _friction_checks(tr) + _ring_checks(r, model)


def _energy_checks(r, tr, model, free):
    """The energy balance and the sign of F_R.  An elastic rubber (no viscous flow: G* = 0 or B/ω = 0)
    dissipates nothing, F_R = 0 and the relative residual is 0/0; its stored energy leaves the sector as it
    enters (E_out, counted for a rubber that enters relaxed, has no counterpart): the balance is the drum's
    torque, 0 to rounding, |F_R,drum| ≤ 1e-6 F1, and rounding has no sign."""
    F_R, drum = r["rolling_resistance_N"], r["rolling_resistance_drum_N"]
    residual = r["energy_balance_error"]
    friction_part = tr.get("friction_force_N", 0.0)
    axle_part = tr.get("axle_force_equivalent_N", 0.0)
    limit, rounding = LIMITS["energy_balance"], 0.0
    if contraction_bound(model.rubber) == 0.0 and F_R == 0.0 and friction_part == 0.0 and axle_part == 0.0:
        limit, rounding = LIMITS["load_error"], LIMITS["load_error"] * model.operation.load
        residual = abs(drum) / model.operation.load
    balanced = math.isfinite(residual) and residual <= limit
    terms = (
        "F_R + E_out = F_R,drum"
        if friction_part == 0.0 and axle_part == 0.0
        else f"F_R + F_friction + E_out + M_axle/travel = F_R,drum (F_friction {friction_part:.4g} N, "
        f"M_axle/travel {axle_part:.4g} N)"
    )
    return [
        _check(
            "energy_balance",
            residual,
            limit,
            balanced,
            f"the energy balance {terms} misses by {100 * residual:.3g} % (F_R {F_R:.4g} N by "
            f"dissipation, {drum:.4g} N by drum torque): refine the mesh (mesh.n_fine, mesh.n_radial, "
            f"mesh.n_axial) or check operation.load = {model.operation.load:g} N",
        ),
        _check(
            "rolling_resistance_sign",
            min(F_R, drum),
            0.0,
            F_R >= 0.0 and (drum > 0.0 or not free or abs(drum) <= rounding),
            f"the rolling resistance has the wrong sign (dissipation {F_R:.4g} N, drum torque {drum:.4g} N)",
        ),
    ]


def _friction_checks(tr):
    """With friction: the traction at the Coulomb march, and the frozen partition's violation."""
    checks = []
    if "coulomb_residual" in tr:
        res = tr["coulomb_residual"]
        checks.append(
            _check(
                "coulomb_consistent",
                res,
                LIMITS["coulomb_residual"],
                res <= LIMITS["coulomb_residual"],
                f"the tangential traction misses the Coulomb march at the result by {100 * res:.2g} % of the "
                "peak pressure: the stick/slip fixed point is not converged (raise rolling.max_iterations, or "
                "see docs/model.md §9.6)",
            )
        )
    if "coulomb_violation" in tr:
        v = tr["coulomb_violation"]
        checks.append(
            _check(
                "coulomb_partition",
                v,
                LIMITS["coulomb_violation"],
                v <= LIMITS["coulomb_violation"],
                f"the frozen stick/slip partition violates Coulomb's law at some points (sticking past mu p_n or "
                f"sliding short of it) by {100 * v:.2g} % of the friction capacity mu F1: refine the mesh or see "
                "docs/model.md §9.6",
            )
        )
    return checks


def _ring_checks(r, model):
    """On the closed ring: the viscous strain periodic to rolling.tolerance (an elastic rubber's e^v is
    rounding noise, and so is its relative mismatch: nothing to check)."""
    if not r["full_revolution"]:
        return []
    err = r["periodicity_error"]
    return [
        _check(
            "periodic",
            err,
            model.rolling.tolerance,
            err < model.rolling.tolerance or contraction_bound(model.rubber) == 0.0,
            f"the ring's viscous strain is periodic to {err:.2g} only",
        )
    ]

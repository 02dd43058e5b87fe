"""Accuracy on request: a ladder of meshes with a guarded Richardson estimate, and the sector study
(docs/numerics.md#accuracy-on-request).

``solve_accurate(scene)`` (the scene's ``[accuracy]`` fields; ``accuracy.target`` > 0):

1. **meshes from the physics**: a static footprint on a coarse mesh gives the contact length L and
   the patch's half-angle; the coarsest rung has ``accuracy.elements_per_contact_length`` elements
   along L, ``elements_per_thickness`` through the rubber and ``elements_per_half_width`` across
   half the width (more where the elements would be too elongated), and the uniformly fine zone is
   widened to ``FINE_MARGIN`` times the patch's half-angle where the scene's is smaller;
2. **the sector**: on the coarsest rung, the stored energy leaving the sector against F_R
   (E_out/F_R) estimates its truncation error; it is checked by one solve on the next larger
   sector, and the sector grows (``SECTOR_STEPS``, up to the full ring) until both are below a
   third of the target;
3. **the ladder**: the counts are multiplied by ``accuracy.refinement`` in every direction, each
   rung starts from the previous rung's solution interpolated onto it (``transfer``), and after
   three rungs the error of F_R on the finest is estimated by ``extrapolate`` (Richardson with the
   observed order, capped to ``FORMAL_ORDER`` where it is above ``ORDER_CAP``, or the spread of
   the last rungs where the order is outside ``ORDER_RANGE`` or
   the ladder is not monotone); the ladder stops when mesh + sector estimate < target.  A rolling
   patch that comes within 1/``FINE_MARGIN`` of the fine zone's edge widens the zone and restarts
   the ladder (recorded): the patch never reaches the graded zone silently.

The answer is the finest rung's ``Result`` with an ``error_estimate`` object in its summary.
The extrapolation and the mesh counts are pure functions, tested on manufactured sequences.
"""

import copy
import logging
import math
import time

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from ..numerics.active_set import Start
from ..numerics.closure import entry_points
from ..scene import validate

log = logging.getLogger(__name__)

# observed orders outside this range are not trusted: the spread of the last rungs stands in
# (trilinear hexahedra: 2 for smooth energies; F_R,drum converges at first order)
ORDER_RANGE = (0.5, 4.0)
# an observed order above ORDER_CAP is not trusted for the extrapolation: Richardson with
# FORMAL_ORDER (the trilinear elements' order) instead; three rungs that look faster than the
# elements can converge are pre-asymptotic (ε0 = 0.1: observed 3.5, Richardson with it 2× low)
ORDER_CAP = 2.5
FORMAL_ORDER = 2.0
# the Richardson estimate |f_n - f_inf| is multiplied by this (Roache's factor for three grids)
SAFETY = 1.25
# sector half-angles tried in turn after the scene's own; None = the full ring (nothing cut off)
SECTOR_STEPS = (math.pi / 2, 2 * math.pi / 3, None)
# the fine zone is kept at least this many times the patch's half-angle
FINE_MARGIN = 2.0
# the share of the target the sector truncation may take
SECTOR_SHARE = 1.0 / 3.0
# quantities estimated besides F_R (reported, not driving the stop)
QUANTITIES = {
    "rolling_resistance_N": lambda s: s["rolling"]["rolling_resistance_N"],
    "approach_mm": lambda s: s["approach_mm"],
    "rolling_resistance_drum_N": lambda s: s["rolling"]["rolling_resistance_drum_N"],
    "contact_length_mm": lambda s: s["contact"]["length_mm"],
    "pressure_centroid_x2_mm": lambda s: pressure_centroid(s["profile"]),
}


# ---------------------------------------------------------------------------------------------
# pure functions
# ---------------------------------------------------------------------------------------------


def richardson(h, f):
    """Observed order p and extrapolated value from three (h, f), h decreasing (not necessarily a constant ratio).

    Solves (f1 − f2)/(f2 − f3) = (h1^p − h2^p)/(h2^p − h3^p) for p by bisection; (None, None) when the
    differences change sign (no monotone convergence) or no p in (0.05, 12] fits.
    """
    (h1, h2, h3), (f1, f2, f3) = h, f
    d12, d23 = f1 - f2, f2 - f3
    if d23 == 0 or d12 * d23 <= 0:
        return None, None
    target = d12 / d23

    def ratio(p):
        return (h1**p - h2**p) / (h2**p - h3**p)

    lo, hi = 0.05, 12.0
    if not (ratio(lo) - target) * (ratio(hi) - target) < 0:
        return None, None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if (ratio(lo) - target) * (ratio(mid) - target) <= 0:
            hi = mid
        else:
            lo = mid
    p = 0.5 * (lo + hi)
    return p, f3 - d23 * h3**p / (h2**p - h3**p)  # f = f_inf + C h^p


def extrapolate(h, f, order_range=ORDER_RANGE, safety=SAFETY, order_cap=ORDER_CAP, formal_order=FORMAL_ORDER):
    """The error estimate of the last of the values f on the mesh sizes h (decreasing).

    Returns {"rungs", "h", "value" (the last), "extrapolated", "estimate" (absolute),
    "relative_estimate", "order" (observed), "order_used", "method", "note"}.  Three or more
    rungs: Richardson on the last three, estimate safety·|f_n − f_∞|, if the last three are
    monotone and the observed order is in order_range, with the observed order, or with
    formal_order where the observed one is above order_cap (the note says so); else the spread
    max |f_i − f_n| of the last three (method "spread", the note says why).  Two rungs: the spread
    of the two, an assumed order 1 (method "two rungs").
    """
    h, f = [float(v) for v in h], [float(v) for v in f]
    out = {"rungs": f, "h": h, "value": f[-1] if f else None, "extrapolated": None, "estimate": None}
    out.update(relative_estimate=None, order=None, order_used=None, method="none", note="")
    if len(f) < 2:
        out["note"] = "one rung: no estimate"
        return out
    if len(f) == 2:
        (h1, h2), (f1, f2) = h, f
        f_inf = f2 - (f1 - f2) * h2 / (h1 - h2)  # order 1 assumed
        est = max(abs(f2 - f_inf), abs(f2 - f1))
        out.update(extrapolated=f_inf, estimate=est, method="two rungs", note="two rungs: order 1 assumed")
        return _relative(out)
    p, f_inf = richardson(h[-3:], f[-3:])
    spread = max(abs(v - f[-1]) for v in f[-3:])
    lo, hi = order_range
    if p is None:
        d12, d23 = f[-3] - f[-2], f[-2] - f[-1]
        why = "the last three rungs are not monotone" if d12 * d23 <= 0 else "no order fits the last three rungs"
        out.update(estimate=spread, method="spread", note=f"{why}: the spread of the last three rungs")
        return _relative(out)
    out["order"] = p
    if not lo <= p <= hi:
        out.update(
            extrapolated=f_inf,
            estimate=spread,
            method="spread",
            note=f"observed order {p:.3g} outside [{lo:g}, {hi:g}]: the spread of the last three rungs",
        )
        return _relative(out)
    if p > order_cap:  # faster than the elements converge: pre-asymptotic, extrapolate with their order
        (_, h2, h3), f2 = h[-3:], f[-2]
        q = formal_order
        f_inf = f[-1] - (f2 - f[-1]) * h3**q / (h2**q - h3**q)
        note = (
            f"observed order {p:.3g} above {order_cap:g}, faster than the trilinear elements' formal order "
            f"{q:g} (pre-asymptotic): Richardson with the order {q:g}, safety factor {safety:g}"
        )
    else:
        q, note = p, f"Richardson with the observed order {p:.3g}, safety factor {safety:g}"
    out.update(extrapolated=f_inf, estimate=safety * abs(f[-1] - f_inf), method="richardson", order_used=q)
    out["note"] = note
    return _relative(out)


def _relative(out):
    v = out["value"]
    out["relative_estimate"] = out["estimate"] / abs(v) if v else math.inf
    return out


def rung_counts(base, factor, k, plane_strain=False):
    """(n_fine, n_radial, n_axial) of rung k: base × factor^k, rounded (n_axial kept in plane strain)."""
    n = [max(1, int(round(c * factor**k))) for c in base]
    n[0] = _even(base[0] * factor**k)
    if plane_strain:
        n[2] = base[2]
    return tuple(n)


def _even(x):
    """The even integer nearest x (a node on φ = 0, where the patch is), at least 2."""
    return max(2, 2 * int(round(x / 2.0)))


def coarse_counts(acc, tire, length, fine_half_angle, plane_strain=False):
    """The coarsest rung's (n_fine, n_radial, n_axial) from a contact length (mm).

    The circumferential spacing h_c = length / elements_per_contact_length; at least
    elements_per_thickness radial elements, more where they would be over 3 h_c thick, and
    elements_per_half_width axial elements, more where they would be over 4 h_c wide.
    """
    R0, Ri = tire["outer_radius"], tire["inner_radius"]
    hc = length / acc["elements_per_contact_length"]
    n_fine = max(4, _even(2.0 * fine_half_angle * R0 / hc))
    n_radial = max(acc["elements_per_thickness"], int(math.ceil((R0 - Ri) / (3.0 * hc))))
    half_width = 0.5 * max(tire["tread_width"], tire["base_width"])
    n_axial = 1 if plane_strain else max(acc["elements_per_half_width"], int(math.ceil(half_width / (4.0 * hc))))
    return n_fine, n_radial, n_axial


def fine_zone_for(patch_half_angle, fine_half_angle, sector_half_angle):
    """(new fine half-angle, adapted?): at least FINE_MARGIN × the patch, inside 0.9 of the sector."""
    want = FINE_MARGIN * patch_half_angle
    if want <= fine_half_angle:
        return fine_half_angle, False
    return min(want, 0.9 * sector_half_angle), True


def pressure_centroid(profile):
    """x2 (mm) of the centroid of the central-line pressure profile (nan without contact)."""
    x2, p = np.asarray(profile["x2_mm"]), np.asarray(profile["pressure_MPa"])
    total = np.trapezoid(p, x2) if hasattr(np, "trapezoid") else np.trapz(p, x2)
    if total <= 0:
        return float("nan")
    moment = np.trapezoid(p * x2, x2) if hasattr(np, "trapezoid") else np.trapz(p * x2, x2)
    return float(moment / total)


# ---------------------------------------------------------------------------------------------
# rung-to-rung transfer
# ---------------------------------------------------------------------------------------------


def interpolate_nodal(sector_from, values, sector_to):
    """Nodal values (n_nodes, k) on ``sector_from`` interpolated trilinearly in (r, φ, ξ) onto ``sector_to``."""
    r, phi, xi = sector_from.r, sector_from.phi, sector_from.xi
    v = np.asarray(values, dtype=float).reshape(len(xi), len(r), len(phi), -1).copy()
    if sector_from.periodic:  # the layer φ = +π is unused (the elements take φ = −π's nodes): copy it
        v[:, :, -1] = v[:, :, 0]
    axes = (xi, r, phi)
    fn = RegularGridInterpolator(axes, v, method="linear", bounds_error=False, fill_value=None)
    Z, R, P = np.meshgrid(sector_to.xi, sector_to.r, sector_to.phi, indexing="ij")
    pts = np.column_stack([np.clip(c.ravel(), a[0], a[-1]) for c, a in zip((Z, R, P), axes)])
    return fn(pts)


def transfer(result, disc):
    """A ``Start`` on ``disc`` from the rolling ``result`` of another mesh (same tire, drum, sector kind).

    u trilinearly interpolated node by node, u0 and s taken over, the contact set from the
    interpolated overlap, the closures c_l = u2(φ0_l), d_l = u3(φ0_l) re-derived; the operators and
    the factorization are built anew (nothing of the old mesh is reused but the state).
    """
    old = result.start
    n_old = old.disc.n_dofs
    u_old = old.x[:n_old].reshape(-1, 3)
    u = interpolate_nodal(old.disc.sector, u_old, disc.sector).ravel()
    u[disc.sector.fixed] = 0.0
    u0, s = float(old.x[n_old]), float(old.x[n_old + 1])
    tread = disc.tread
    overlap = tread.gap_shape + u0 - disc.normal @ u
    active = overlap > 0
    phi0, E = entry_points(np.where(active, np.maximum(overlap, 1e-12), np.minimum(overlap, -1e-12)), tread.phi)
    lines = np.flatnonzero(np.isfinite(phi0))
    c = (E @ (tread.T2 @ u))[lines]
    d = (E @ (tread.T3 @ u))[lines] if not disc.sector.plane_strain else np.zeros(0)
    x = np.concatenate([u, [u0, s], c, d])
    return Start("rolling", disc, (None,), {}, active, x, None)


# ---------------------------------------------------------------------------------------------
# the driver
# ---------------------------------------------------------------------------------------------


def with_mesh(scene, counts=None, fine_half_angle=None, sector=False):
    """A copy of the scene with the mesh counts, fine zone and sector (half-angle, None = full ring; False: kept)."""
    s = copy.deepcopy(scene)
    m = s["mesh"]
    if counts is not None:
        m["n_fine"], m["n_radial"], m["n_axial"] = (int(c) for c in counts)
    if fine_half_angle is not None:
        m["fine_half_angle"] = float(fine_half_angle)
    if sector is not False:
        if sector is None:  # the sector ends are unused on the ring; ±π keep any fine zone valid
            m["full_revolution"] = True
            m["phi_minus"], m["phi_plus"] = -math.pi, math.pi
        else:
            m["full_revolution"] = False
            m["phi_minus"], m["phi_plus"] = -float(sector), float(sector)
    s["accuracy"]["target"] = 0.0  # a rung is one solve
    return validate(s)


def sector_half_angle(scene):
    m = scene["mesh"]
    return None if m["full_revolution"] else min(-m["phi_minus"], m["phi_plus"])


def _sector_name(half):
    return "full ring" if half is None else f"±{half:.4g} rad"


class _Solver:
    """Rolling solves with their cost, through ``solve_rolling`` (``solve`` may be replaced in tests)."""

    def __init__(self, force=False):
        self.force = force
        self.total_s = 0.0
        self.solves = []

    def roll(self, scene, start=None, label=""):
        from ..rolling import solve_rolling

        t = time.perf_counter()
        res = solve_rolling(scene, start=start, force=self.force)
        dt = time.perf_counter() - t
        self.total_s += dt
        m = scene["mesh"]
        self.solves.append(
            {
                "what": label,
                "mesh": [m["n_fine"], m["n_radial"], m["n_axial"]],
                "sector": _sector_name(sector_half_angle(scene)),
                "dofs": res["mesh"]["dofs"],
                "iterations": res["solver"]["iterations"],
                "warm": start is not None,
                "wall_s": dt,
            }
        )
        log.info("accuracy: %s: F_R = %.6g N, %d iterations, %.2f s", label, _fr(res), res["solver"]["iterations"], dt)
        return res

    def static(self, scene):
        from ..static import solve_static

        t = time.perf_counter()
        try:
            res = solve_static(scene, force=self.force)
        except Exception:  # noqa: BLE001 - e.g. G = 0 relaxed: the instantaneous footprint instead
            s = copy.deepcopy(scene)
            s["static"]["modulus"] = "instantaneous"
            res = solve_static(validate(s), force=self.force)
        dt = time.perf_counter() - t
        self.total_s += dt
        m = scene["mesh"]
        self.solves.append(
            {"what": "static footprint", "mesh": [m["n_fine"], m["n_radial"], m["n_axial"]], "wall_s": dt}
        )
        return res


def _fr(res):
    return res["rolling"]["rolling_resistance_N"]


def footprint(solver, scene):
    """Static footprint on a coarse mesh (refined while the patch spans under 5 points per line):
    (contact length mm, patch half-angle rad, fine half-angle rad, notes)."""
    a = scene["mesh"]["fine_half_angle"]
    half = sector_half_angle(scene) or math.pi
    plane = scene["mesh"]["plane_strain"]
    counts = [24, 4, 1 if plane else 3]
    notes = []
    for _ in range(4):
        res = solver.static(with_mesh(scene, counts, a))
        c = res["contact"]
        a_new, adapted = fine_zone_for(c["patch_half_angle_rad"], a, half)
        if adapted:
            notes.append(
                f"static patch reaches {c['patch_half_angle_rad']:.3g} rad: fine zone widened from {a:.3g} to "
                f"{a_new:.3g} rad"
            )
            counts[0] = int(math.ceil(counts[0] * a_new / a))
            a = a_new
            continue
        if c["points_per_contact_line"] >= 5:
            break
        counts[0] *= 2
    return c["length_mm"], c["patch_half_angle_rad"], a, notes


def sector_study(solver, scene, target, counts, fine_half_angle):
    """Choose the sector on the mesh ``counts``: (half-angle or None, estimate, rows, first result).

    For each sector (the scene's, then SECTOR_STEPS larger than it): E_out/F_R; below
    SECTOR_SHARE·target it is checked by one solve on the next larger sector, and the estimate is
    max(E_out/F_R, |ΔF_R|/F_R).  The full ring cuts nothing off (estimate 0).
    """
    first = sector_half_angle(scene)
    candidates = [first] + ([h for h in SECTOR_STEPS if h is None or h > first + 1e-9] if first is not None else [])
    limit = SECTOR_SHARE * target
    rows, results = [], {}

    def solve(i):
        if i not in results:
            half = candidates[i]
            a = fine_half_angle if half is None else min(fine_half_angle, 0.9 * half)
            results[i] = solver.roll(with_mesh(scene, counts, a, half), label=f"sector {_sector_name(half)}")
        return results[i]

    for i, half in enumerate(candidates):
        res = solve(i)
        F = _fr(res)
        e_out = res["rolling"]["energy_out_N"] / F if half is not None else 0.0
        row = {"sector": _sector_name(half), "half_angle_rad": half, "F_R_N": F, "energy_out_over_F_R": e_out}
        rows.append(row)
        if half is None:
            row.update(estimate=0.0, accepted=True, note="the full ring: nothing is cut off")
            return half, 0.0, rows, res
        if e_out > limit:
            row.update(estimate=e_out, accepted=False, note=f"E_out/F_R above {limit:.3g}: the sector grows")
            continue
        nxt = solve(i + 1)
        change = abs(_fr(nxt) - F) / F
        est = max(e_out, change)
        row.update(check_sector=_sector_name(candidates[i + 1]), check_change=change, estimate=est)
        if est <= limit:
            row.update(accepted=True, note="E_out/F_R and the enlarged sector's change both below the limit")
            return half, est, rows, res
        row.update(accepted=False, note=f"the enlarged sector changes F_R by {change:.3g}: the sector grows")
    raise AssertionError("unreachable: the full ring is always accepted")


def solve_accurate(scene, force=False, target=None):
    """Free rolling of the scene with F_R to the relative accuracy ``target`` (default accuracy.target).

    Returns the finest rung's ``Result`` with summary["error_estimate"] (see the module docstring).
    """
    t_start = time.perf_counter()
    scene = validate(scene)
    requested = copy.deepcopy(scene)
    acc = scene["accuracy"]
    target = acc["target"] if target is None else target
    if not target > 0:
        raise ValueError("solve_accurate needs accuracy.target > 0")
    solver = _Solver(force)
    plane = scene["mesh"]["plane_strain"]
    notes = []
    # 1. meshes from the physics
    if acc["mesh_from_physics"]:
        length, patch, a, fz_notes = footprint(solver, scene)
        notes += fz_notes
        base = coarse_counts(acc, scene["tire"], length, a, plane)
    else:
        m = scene["mesh"]
        length, patch, a = None, None, m["fine_half_angle"]
        base = (m["n_fine"], m["n_radial"], m["n_axial"])
    # 2. the sector, on the coarsest rung
    if acc["sector_study"]:
        half, sector_est, sector_rows, first = sector_study(solver, scene, target, base, a)
    else:
        half, sector_est, sector_rows, first = sector_half_angle(scene), 0.0, [], None
    if half is not None:
        a = min(a, 0.9 * half)
    # 3. the ladder
    restarts = 0
    while True:
        rungs, results, adapted = [], [], None
        for k in range(acc["max_rungs"]):
            counts = rung_counts(base, acc["refinement"], k, plane)
            rung_scene = with_mesh(scene, counts, a, half)
            if k == 0 and first is not None and first["scene"]["mesh"] == rung_scene["mesh"]:
                res = first
            else:
                start = transfer(results[-1], _disc(rung_scene, force)) if results else None
                res = solver.roll(rung_scene, start=start, label=f"rung {k} {counts}")
            results.append(res)
            rungs.append(counts)
            patch_roll = res["contact"]["patch_half_angle_rad"]
            a_new, widen = fine_zone_for(patch_roll, a, half or math.pi)
            if widen and restarts < 2:
                adapted = (patch_roll, a, a_new)
                break
            if k >= 2:
                est = _estimates(rungs, results, a)
                total = est["rolling_resistance_N"]["relative_estimate"] + sector_est
                if total < target:
                    break
        if adapted is None:
            break
        patch_roll, a_old, a = adapted
        base = (int(math.ceil(base[0] * a / a_old)),) + tuple(base[1:])
        restarts += 1
        first = None
        notes.append(
            f"the rolling patch reaches {patch_roll:.3g} rad, within 1/{FINE_MARGIN:g} of the fine zone's edge "
            f"({a_old:.3g} rad): widened to {a:.3g} rad with as fine a spacing, ladder restarted"
        )
        log.warning("accuracy: %s", notes[-1])
    est = _estimates(rungs, results, a)
    final = results[-1]
    rel_mesh = est["rolling_resistance_N"]["relative_estimate"]
    rel_mesh = math.inf if rel_mesh is None else rel_mesh
    total_rel = rel_mesh + sector_est
    met = total_rel < target
    F = _fr(final)
    if not met:
        notes.append(
            f"target {target:.3g} not met after accuracy.max_rungs = {acc['max_rungs']} rungs "
            f"(estimate {total_rel:.3g}): raise accuracy.max_rungs or loosen the target"
        )
        log.warning("accuracy: %s", notes[-1])
    final.summary["error_estimate"] = {
        "target": target,
        "met": bool(met),
        "value_N": F,
        "estimate_N": total_rel * abs(F),
        "relative_estimate": total_rel,
        "mesh_relative_estimate": rel_mesh,
        "sector_relative_estimate": sector_est,
        "refinement": acc["refinement"],
        "rungs": [list(c) for c in rungs],
        "fine_half_angle_rad": a,
        "fine_zone_restarts": restarts,
        "static_contact_length_mm": length,
        "static_patch_half_angle_rad": patch,
        "sector": {"chosen": _sector_name(half), "half_angle_rad": half, "estimate": sector_est, "study": sector_rows},
        "quantities": est,
        "cost": {
            "total_s": time.perf_counter() - t_start,
            "solves_s": solver.total_s,
            "final_rung_s": solver.solves[-1]["wall_s"] if solver.solves else None,
            "solves": solver.solves,
        },
        "notes": notes,
        # the scene asked for (its accuracy.target > 0): summary["scene"] is the finest rung's one solve
        "requested_scene": requested,
    }
    return final


def _disc(scene, force):
    from ..checks.size import discretization
    from ..model import resolve

    return discretization(resolve(scene), None, "roll", force)


def _estimates(rungs, results, fine_half_angle):
    h = [2.0 * fine_half_angle / c[0] for c in rungs]
    return {name: extrapolate(h, [get(r.summary) for r in results]) for name, get in QUANTITIES.items()}


def estimate_line(summary):
    """The CLI's line "F_R = 196.2 ± 0.8 N (estimated)" of a summary with an error_estimate."""
    e = summary["error_estimate"]
    # one significant digit of the estimate, two when it starts with a 1 (0.8, 1.5, 4)
    est = max(e["estimate_N"], 1e-12)
    lead = int(math.floor(math.log10(est)))
    digits = max(0, -lead + (1 if est / 10.0**lead < 2.0 else 0))
    text = f"F_R = {e['value_N']:.{digits}f} ± {e['estimate_N']:.{digits}f} N (estimated)"
    if not e["met"]:
        text += f", target {100 * e['target']:.3g} % NOT met"
    return text

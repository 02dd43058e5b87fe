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
The extrapolation (:mod:`skroll.numerics.richardson`) and the mesh counts (:mod:`skroll.studies.ladder`,
with the rung-to-rung transfer) are pure functions, tested on manufactured sequences; the footprint and
the sector study are :mod:`skroll.studies.sector`.  This module is the driver.
"""

import copy
import logging
import math
import time
from collections.abc import Mapping

import numpy as np

from ..numerics.richardson import FORMAL_ORDER, ORDER_CAP, ORDER_RANGE, SAFETY, extrapolate, richardson
from ..scene import validate
from .ladder import (
    FINE_MARGIN,
    _disc,
    _sector_name,
    coarse_counts,
    fine_zone_for,
    interpolate_nodal,
    rung_counts,
    sector_half_angle,
    transfer,
    with_mesh,
)
from .runners import check_arguments
from .sector import SECTOR_SHARE, SECTOR_STEPS, _fr, _Solver, footprint, sector_study

#: the public names of the accuracy modules, importable from here
__all__ = [
    "FINE_MARGIN",
    "FORMAL_ORDER",
    "ORDER_CAP",
    "ORDER_RANGE",
    "QUANTITIES",
    "SAFETY",
    "SECTOR_SHARE",
    "SECTOR_STEPS",
    "coarse_counts",
    "estimate_line",
    "extrapolate",
    "fine_zone_for",
    "footprint",
    "interpolate_nodal",
    "pressure_centroid",
    "richardson",
    "rung_counts",
    "sector_half_angle",
    "sector_study",
    "solve_accurate",
    "transfer",
    "with_mesh",
]

log = logging.getLogger(__name__)

# quantities estimated besides F_R (reported, not driving the stop)
QUANTITIES = {
    "rolling_resistance_N": lambda r: r.rolling.rolling_resistance_N,
    "approach_mm": lambda r: r.approach_mm,
    "rolling_resistance_drum_N": lambda r: r.rolling.rolling_resistance_drum_N,
    "contact_length_mm": lambda r: r.contact.length_mm,
    "pressure_centroid_x2_mm": lambda r: pressure_centroid(r.profile),
}


def pressure_centroid(profile):
    """x2 (mm) of the centroid of the central-line pressure profile (nan without contact)."""
    x2, p = np.asarray(profile.x2_mm), np.asarray(profile.pressure_MPa)
    total = np.trapezoid(p, x2) if hasattr(np, "trapezoid") else np.trapz(p, x2)
    if total <= 0:
        return float("nan")
    moment = np.trapezoid(p * x2, x2) if hasattr(np, "trapezoid") else np.trapz(p * x2, x2)
    return float(moment / total)


def solve_accurate(scene, force=False, target=None):
    """Free rolling of the scene with F_R to the relative accuracy ``target`` (default accuracy.target).

    Returns the finest rung's ``RollingResult`` with its error_estimate (see the module docstring).
    """
    t_start = time.perf_counter()
    check_arguments("solve_accurate", target=(target, "number"))
    if not isinstance(scene, Mapping):
        raise TypeError(f"solve_accurate: scene: expected a scene dict (skroll.load_scene), not {type(scene).__name__}")
    scene = validate(scene)
    requested = copy.deepcopy(scene)
    acc = scene["accuracy"]
    target = acc["target"] if target is None else target
    if not target > 0:
        raise ValueError("solve_accurate needs accuracy.target > 0")
    solver = _Solver(force)
    notes = []
    # 1. meshes from the physics
    length, patch, a, base, fz_notes = _coarsest(solver, scene)
    notes += fz_notes
    # 2. the sector, on the coarsest rung
    if acc["sector_study"]:
        half, sector_est, sector_rows, first = sector_study(solver, scene, target, base, a)
    else:
        half, sector_est, sector_rows, first = sector_half_angle(scene), 0.0, [], None
    if half is not None:
        a = min(a, 0.9 * half)
    # 3. the ladder
    rungs, results, a, restarts = _ladder(solver, scene, target, base, a, (half, sector_est), first, notes, force)
    final = results[-1]
    ladder, sector = (rungs, results, a, restarts), (half, sector_est, sector_rows)
    estimate = _error_estimate(target, acc, ladder, sector, (length, patch), solver, notes, t_start, requested)
    return final.but(error_estimate=estimate)


def _coarsest(solver, scene):
    """(contact length, patch half-angle, fine half-angle, coarsest counts, notes): from a static footprint
    with accuracy.mesh_from_physics, else the scene's own mesh (no length, no patch, no notes)."""
    acc, plane = scene["accuracy"], scene["mesh"]["plane_strain"]
    if acc["mesh_from_physics"]:
        length, patch, a, fz_notes = footprint(solver, scene)
        base = coarse_counts(acc, scene["tire"], length, a, plane)
        return length, patch, a, base, fz_notes
    m = scene["mesh"]
    length, patch, a = None, None, m["fine_half_angle"]
    base = (m["n_fine"], m["n_radial"], m["n_axial"])
    return length, patch, a, base, []


def _ladder(solver, scene, target, base, a, sector, first, notes, force):
    """(rung counts, results, fine half-angle, restarts): the ladder, restarted with a wider fine zone
    (at most twice, each restart noted) when the rolling patch comes near its edge."""
    restarts = 0
    while True:
        rungs, results, adapted = _rungs(solver, scene, target, base, a, sector, first, restarts, force)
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
    return rungs, results, a, restarts


def _rungs(solver, scene, target, base, a, sector, first, restarts, force):
    """(rung counts, results, adapted): the rungs solved from the coarsest until mesh + sector estimate
    < target or accuracy.max_rungs; adapted = (patch, fine half-angle, wider one) when a rung's patch
    asks for a wider fine zone (the ladder stops there), else None."""
    acc, plane = scene["accuracy"], scene["mesh"]["plane_strain"]
    half, sector_est = sector
    rungs, results, adapted = [], [], None
    for k in range(acc["max_rungs"]):
        counts = rung_counts(base, acc["refinement"], k, plane)
        rung_scene = with_mesh(scene, counts, a, half)
        if k == 0 and first is not None and first.scene["mesh"] == rung_scene["mesh"]:
            res = first
        else:
            start = transfer(results[-1], _disc(rung_scene, force)) if results else None
            res = solver.roll(rung_scene, start=start, label=f"rung {k} {counts}")
        results.append(res)
        rungs.append(counts)
        patch_roll = res.contact.patch_half_angle_rad
        a_new, widen = fine_zone_for(patch_roll, a, half or math.pi)
        if widen and restarts < 2:
            adapted = (patch_roll, a, a_new)
            break
        if k >= 2:
            est = _estimates(rungs, results, a)
            total = est["rolling_resistance_N"]["relative_estimate"] + sector_est
            if total < target:
                break
    return rungs, results, adapted


def _error_estimate(target, acc, ladder, sector, static, solver, notes, t_start, requested):
    """summary["error_estimate"] of the finest rung (a note and a warning if the target is not met).

    ladder : (rung counts, results, fine half-angle, restarts); sector : (half-angle, estimate, study
    rows); static : (contact length, patch half-angle) of the footprint (None, None without one).
    """
    rungs, results, a, restarts = ladder
    half, sector_est, sector_rows = sector
    length, patch = static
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
    return {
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


def _estimates(rungs, results, fine_half_angle):
    h = [2.0 * fine_half_angle / c[0] for c in rungs]
    return {name: extrapolate(h, [get(r) for r in results]) for name, get in QUANTITIES.items()}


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

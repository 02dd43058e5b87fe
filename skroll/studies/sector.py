"""The coarse solves of an accuracy ladder before its rungs: the static footprint that sizes the
meshes, and the sector study that chooses the sector on the coarsest rung; the rolling and static
solves with their cost (docs/numerics.md#accuracy-on-request).
"""

import copy
import logging
import math
import time

from ..scene import validate
from .ladder import _sector_name, fine_zone_for, sector_half_angle, with_mesh

log = logging.getLogger(__name__)

# sector half-angles tried in turn after the scene's own; None = the full ring (nothing cut off)
SECTOR_STEPS = (math.pi / 2, 2 * math.pi / 3, None)
# the share of the target the sector truncation may take
SECTOR_SHARE = 1.0 / 3.0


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
                "dofs": res.mesh.dofs,
                "iterations": res.solver.iterations,
                "warm": start is not None,
                "wall_s": dt,
            }
        )
        log.info("accuracy: %s: F_R = %.6g N, %d iterations, %.2f s", label, _fr(res), res.solver.iterations, dt)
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
    return res.rolling.rolling_resistance_N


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
        c = res.contact
        a_new, adapted = fine_zone_for(c.patch_half_angle_rad, a, half)
        if adapted:
            notes.append(
                f"static patch reaches {c.patch_half_angle_rad:.3g} rad: fine zone widened from {a:.3g} to "
                f"{a_new:.3g} rad"
            )
            counts[0] = int(math.ceil(counts[0] * a_new / a))
            a = a_new
            continue
        if c.points_per_contact_line >= 5:
            break
        counts[0] *= 2
    return c.length_mm, c.patch_half_angle_rad, a, notes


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
        e_out = res.rolling.energy_out_N / F if half is not None else 0.0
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

"""Warm-started chains of a sweep: the points ordered into chains of nearest neighbours, and the secant
predictor that starts each point of a chain from the ones before (docs/numerics.md#warm-starts)."""

import json
import math
import os
from dataclasses import replace

import numpy as np

from ..numerics.active_set import extrapolated
from ..numerics.discretize import GEOMETRY

#: most points per warm-started chain: a sweep's chains run in parallel, each point of a chain starts
#: from the one before (docs/numerics.md#warm-starts)
CHAIN_LENGTH = 4
#: the farthest a chain's secant predictor extrapolates, in steps of the last one (docs/numerics.md#warm-starts)
MAX_EXTRAPOLATION = 2.0


def _predicted_start(solved, scene, mode="roll"):
    """The start of the next point of a chain: the last result, moved on along the line through the last two
    when the three scenes lie on one line in their numeric fields (``active_set.extrapolated``), in free
    rolling with adhesion.

    Else the last result itself.  A static solve takes only the contact set of its start.  With friction
    the stick/slip partition is kinked in the varied value: on the μ = 1 F2(κ) curve predicted starts
    took 45 and 42 iterations at κ = −0.04, −0.03 against 32 and 17.  A driven, braked or steered patch
    in adhesion has a bistable exit point: on the F2(κ) curve predicted starts settled on its other
    state, F2 1 % apart at κ = 0.04.
    """
    if not solved:
        return None
    last = solved[-1][1]
    op = scene["operation"]
    free = math.isinf(scene["contact"]["friction_coefficient"]) and op["drive"] == "free" and op["slip_angle"] == 0
    ratio = _step_ratio(*(sc for sc, _ in solved), scene) if len(solved) == 2 and free and mode == "roll" else None
    before = solved[0][1]
    if ratio is None or not (before.converged and last.converged) or before.start is None or last.start is None:
        return last
    return replace(last, start=extrapolated(before.start, last.start, ratio))


def _step_ratio(a, b, c):
    """r with c − b = r (b − a) in every field of the three scenes (0 < r ≤ MAX_EXTRAPOLATION), else None."""
    ratios = []
    for section, fields in c.items():
        for key, vc in fields.items():
            va, vb = a[section][key], b[section][key]
            if va == vb == vc:
                continue
            if not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in (va, vb, vc)
            ):
                return None
            if vb == va:
                return None
            ratios.append((vc - vb) / (vb - va))
    if not ratios or not 0 < ratios[0] <= MAX_EXTRAPOLATION or max(ratios) - min(ratios) > 1e-9 * abs(ratios[0]):
        return None
    return ratios[0]


def chains(points, scenes, todo, mode, length=None):
    """The indices todo ordered into chains of nearest neighbours, each at most ``length`` long.

    Points are grouped by geometry (a warm start needs the same mesh); inside a group a greedy
    nearest-neighbour path through the varied values (each scaled by its range) starting from the
    first point in point order, cut into pieces of ``length`` (default: the group spread over this
    machine's cores, at most :data:`CHAIN_LENGTH`, at least 2).  The chains depend on the points and
    the machine only, never on the number of jobs, so a sweep's results are the same whatever ``jobs``.
    """
    groups = {}
    for i in todo:
        key = json.dumps([scenes[i][s] for s in GEOMETRY] + [scenes[i]["contact"]["quadrature"], mode], default=str)
        groups.setdefault(key, []).append(i)
    out = []
    for members in groups.values():
        path = _nearest_neighbour_path([_coordinates(points[i]) for i in members])
        ordered = [members[k] for k in path]
        n = length or min(CHAIN_LENGTH, max(2, math.ceil(len(ordered) / (os.cpu_count() or 1))))
        out += [ordered[k : k + n] for k in range(0, len(ordered), n)]
    return out


def _coordinates(point):
    return [v if isinstance(v, (int, float)) and not isinstance(v, bool) else hash(str(v)) for v in point.values()]


def _nearest_neighbour_path(coords):
    """Order of a greedy nearest-neighbour path through coords (rows), from the first; values scaled by range."""
    x = np.array(coords, dtype=float).reshape(len(coords), -1)
    for j in range(x.shape[1]):
        col, finite = x[:, j], np.isfinite(x[:, j])
        lo, hi = (col[finite].min(), col[finite].max()) if finite.any() else (0.0, 0.0)
        col[~finite] = 2 * hi - lo + 1.0  # inf (a flat road, say) after the largest finite value
        span = col.max() - col.min()
        x[:, j] = (col - col.min()) / span if span > 0 else 0.0
    order, left = [0], list(range(1, len(x)))
    while left:
        d = np.abs(x[left] - x[order[-1]]).sum(axis=1)
        order.append(left.pop(int(np.argmin(d))))
    return order

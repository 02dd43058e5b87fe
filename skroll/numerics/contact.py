"""Penalty contact with the drum: pure functions on surface-point arrays.

Lengths in mm, penalties in MPa/mm, pressures in MPa.  The drum axis lies at
(R0 + Rd − u0, 0); Rd = inf is a flat road.  See docs/model.md §5.
"""

import numpy as np
import scipy.sparse as sp


def initial_penetration(x2, approach, outer_radius, drum_radius, x1=None, radius=None):
    """g° = u0 − x2²/(2 R0) − x2²/(2 Rd): overlap of the undeformed tire and drum (mm).

    The paraboloids hold near the contact; given x1, points on the far half of a
    whole ring (x1 ≤ 0, where x2 is small again) get g° = u0 − 2 R0, far open.
    Given the points' section radius R (a profiled tread, R ≤ R0), g° = u0 −
    (R0 − R) − x2²/(2 R) − x2²/(2 Rd), to the same order (docs/model.md, Profiles).
    """
    if radius is None:
        g = approach - 0.5 * x2**2 * (1.0 / outer_radius + 1.0 / drum_radius)
    else:
        g = approach - (outer_radius - radius) - 0.5 * x2**2 * (1.0 / radius + 1.0 / drum_radius)
    return g if x1 is None else np.where(x1 > 0, g, approach - 2.0 * outer_radius)


def drum_normal(x2, drum_radius):
    """(3, ...) drum normal n_d = −e1 + (x2/Rd) e2 at the points."""
    x2 = np.asarray(x2, dtype=float)
    return np.stack([-np.ones_like(x2), x2 / drum_radius, np.zeros_like(x2)])


def normal_pressure(overlap, normal_penalty):
    """p_n = kn (g° − u_n) where the overlap g° − u_n is positive, else 0 (MPa)."""
    return normal_penalty * np.maximum(overlap, 0.0)


def normal_operator(interpolation, x2, drum_radius):
    """Sparse (n_points × n_dofs) map u ↦ u_n = n_d · u at the surface points."""
    n = interpolation.shape[0] // 3
    nd = drum_normal(x2.ravel(), drum_radius)
    return sum(sp.diags(nd[c]) @ interpolation[c * n : (c + 1) * n] for c in range(2))


def patch_extent(s, overlap, s_min, s_max):
    """Ends of the contact patch along a line of points: (start, end) in units of s.

    The patch is the run of positive overlap that holds the largest overlap;
    its ends are the interpolated zero crossings of the overlap between the
    last open and the first closed point, or s_min / s_max when the patch
    reaches the end of the line.  Returns (nan, nan) without contact.
    """
    s, overlap = np.asarray(s), np.asarray(overlap)
    closed = overlap > 0
    if not closed.any():
        return np.nan, np.nan
    k = int(np.argmax(overlap))
    lo = k
    while lo > 0 and closed[lo - 1]:
        lo -= 1
    hi = k
    while hi < len(s) - 1 and closed[hi + 1]:
        hi += 1
    start = s_min if lo == 0 else _crossing(s[lo - 1], s[lo], overlap[lo - 1], overlap[lo])
    end = s_max if hi == len(s) - 1 else _crossing(s[hi], s[hi + 1], overlap[hi], overlap[hi + 1])
    return start, end


def _crossing(sa, sb, da, db):
    return sa + (sb - sa) * da / (da - db)

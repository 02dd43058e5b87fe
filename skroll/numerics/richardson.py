"""Richardson extrapolation: the error of the last of a sequence of values on decreasing mesh sizes
(a ladder's rungs), with the observed order, guarded (docs/numerics.md#accuracy-on-request).

Pure math on the rung values f and mesh sizes h: no scene, no solve.
"""

import math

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

"""The fitted parameters of a calibration: the fittable rubber fields and their search ranges, the
names asked for, the start and the ln bounds, and the values at a point of the fit's ln p.
"""

import numpy as np

from .targets import CalibrationError

EPS0 = "rubber.epsilon0"
B_OMEGA = "rubber.b_over_omega"
#: the fittable fields and their default search ranges; every one is > 0 (the fit runs in ln p)
DEFAULT_BOUNDS = {
    EPS0: (1e-4, 1.0),
    B_OMEGA: (1e-3, 10.0),  # MPa^-(m+1)
    "rubber.viscous_shear_modulus": (0.5, 20.0),  # G*, MPa
    "rubber.shear_modulus": (0.5, 20.0),  # G, MPa
    "rubber.flow_exponent_m": (0.25, 4.0),
    "rubber.flow_exponent_n": (0.25, 4.0),
}


def fit_names(fit=None, fit_b_over_omega=False):
    """The full field names to fit, in order, from short (``epsilon0``) or full (``rubber.epsilon0``) names.

    fit : names as a list or a comma-separated string; None fits ε0 alone.  fit_b_over_omega adds B/ω
    (the older option).  Raises CalibrationError naming the allowed names for any other field.
    """
    if fit is None:
        fit = [EPS0]
    elif isinstance(fit, str):
        fit = [f for f in fit.split(",") if f.strip()]
    names = []
    for name in list(fit) + ([B_OMEGA] if fit_b_over_omega else []):
        full = name.strip() if "." in name else "rubber." + name.strip()
        if full not in DEFAULT_BOUNDS:
            allowed = ", ".join(n.split(".")[1] for n in DEFAULT_BOUNDS)
            raise CalibrationError(f"cannot fit {name.strip()!r}: the fittable parameters are {allowed}")
        if full not in names:
            names.append(full)
    if not names:
        raise CalibrationError("nothing to fit")
    return names


def _start_and_bounds(base_scene, names, bounds):
    """The search ranges, the probed fields, their start values and the ln bounds (lo, hi) of the fitted ones.

    The probed fields are the fitted ones, then ε0 and B/ω if not fitted (their sensitivities are
    reported); the start is the base scene's value of each.  Raises CalibrationError for a bound of
    a field that cannot be fitted, an elastic rubber, a start ≤ 0 or a bound with lo ≥ hi.
    """
    unknown = set(bounds or {}) - set(DEFAULT_BOUNDS)
    if unknown:
        raise CalibrationError(f"bounds for {', '.join(sorted(unknown))}: not a fittable parameter")
    bounds = {**DEFAULT_BOUNDS, **(bounds or {})}
    probed = names + [n for n in (EPS0, B_OMEGA) if n not in names]  # sensitivities reported for these
    start = {n: base_scene["rubber"][n.split(".")[1]] for n in probed}
    if not start[B_OMEGA] > 0:
        raise CalibrationError("rubber.b_over_omega = 0: the rubber is elastic, there is nothing to fit")
    for n in names:
        if not start[n] > 0:
            raise CalibrationError(f"{n} = {start[n]}: the fit runs in ln p, start from a value > 0")
    lo = np.log([bounds[n][0] for n in names])
    hi = np.log([bounds[n][1] for n in names])
    if not np.all(lo < hi):
        raise CalibrationError(f"bounds {bounds}: need lo < hi")
    return bounds, probed, start, (lo, hi)


def _values(start, names, x):
    """The parameter values at ln p = x of the fitted names, the start values of the other probed fields."""
    v = dict(start)
    # 10 significant digits: readable point names, far below any effect on F_R
    v.update({n: float(f"{np.exp(xi):.10g}") for n, xi in zip(names, x)})
    return v

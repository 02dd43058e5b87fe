"""Calibration of the rubber: fit ε0 (and other rubber values, e.g. G*) to a rolling-resistance target.

Fitted parameters p (short or full names, default ε0 alone): the keys of :data:`DEFAULT_BOUNDS`
(epsilon0, b_over_omega, viscous_shear_modulus G*, shear_modulus G, flow_exponent_m,
flow_exponent_n), each within its bounds.  The target (a band of F_R/F1, the default, a
coefficient, or measured F_R) and its ln residuals r_i: :mod:`skroll.studies.targets`.

``scipy.optimize.least_squares`` minimises Σ r_i² over ln p within the bounds, with a
forward-difference Jacobian (step ``DIFF_STEP`` in ln p).  An evaluation is one rolling solve per
load, warm-started from the state solved at that load for the nearest parameters so far when they
are within ``LINEAR_SPAN`` in ln p (moved linearly along a short line to the second nearest,
:func:`_interpolated`), else from rest; the solves of a
point, or of a point and its Jacobian columns, run at once on a pool of worker processes (one per
load by default), each keeping its discretization and factorization, so only the state travels.
Every solved (p, load) is cached in ``work_dir/evaluations`` so that a rerun solves nothing again.
The report gives the fitted values, the residual, the sensitivities d ln F_R / d ln p of every
fitted parameter (and of ε0 and B/ω) and the condition number of the Jacobian of the fitted columns.
What it costs and why: docs/numerics.md#calibration.

Why the band is the default and how F_R depends on ε0 and G*: see docs/numerics.md#calibration.

Success: the fit succeeds (``report["success"]``) when it meets its target to a tolerance on the
largest ln residual, max_i |r_i| ≤ ``tolerance`` (default :data:`TOLERANCE`: 0.05 for a
coefficient or measured F_R, i.e. within about 5 % at every load; ln 1.01 for a band, i.e. inside
it to 1 %).  Otherwise ``report["failure"]`` says by how much it missed and why the optimiser
stopped (its reason explained, see :data:`STOP_REASONS`; scipy's own message is kept as
``report["optimizer"]["scipy_message"]``).

:func:`write_outputs` writes the fitted scene as TOML (``skroll roll FILE`` accepts it), the report
as ``calibration.json`` and every evaluation as ``calibration.csv``.
"""

import math
import time

import numpy as np

from ..scene import as_scene
from .evaluations import LINEAR_SPAN, _evaluations, solve_task
from .evaluations import _Model as _Model  # benchmarks/calibration_inexact.py patches _Model._task here
from .parameters import B_OMEGA, DEFAULT_BOUNDS, EPS0, _start_and_bounds, _values, fit_names
from .report import STOP_REASONS, TOLERANCE, _report, stop_reason, write_outputs
from .runners import check_arguments
from .targets import CalibrationError, make_target, residuals

#: the public names of the calibration modules, importable from here
__all__ = [
    "B_OMEGA",
    "DEFAULT_BOUNDS",
    "DEFAULT_LOADS",
    "DIFF_STEP",
    "EPS0",
    "LINEAR_SPAN",
    "STOP_REASONS",
    "TOLERANCE",
    "calibrate",
    "fit_names",
    "solve_task",
    "stop_reason",
    "write_outputs",
]

DEFAULT_LOADS = (6000.0, 8500.0, 11500.0)  # N
DIFF_STEP = 0.02  # forward-difference step in ln p (2 %)


def calibrate(
    base_scene=None,
    loads=DEFAULT_LOADS,
    target=None,
    measured=None,
    band=None,
    fit=None,
    fit_b_over_omega=False,
    bounds=None,
    scan=0,
    jobs=None,
    work_dir=None,
    scheduler=None,
    max_evaluations=20,
    xtol=1e-3,
    progress=True,
    tolerance=None,
    executor=None,
):
    """Fit the flow-law parameters (default ε0) so that F_R/F1 at the loads matches the target.

    base_scene : scene dict, TOML path or None (the paper's scene), see :func:`skroll.scene.as_scene`;
        its values are the start.
    loads : loads F1 (N) of the fit (ignored with measured).
    target : target coefficient F_R/F1 (e.g. 0.018): fit the centre instead of a band.
    band : (lo, hi) target band of F_R/F1: the residual is the ln distance outside it (0 inside);
        the default objective, with the measured band 0.017–0.019, when neither target nor
        measured is given.
    measured : (loads, F_R) lists or a CSV path of measured pairs; overrides loads, target and band.
    fit : parameters to fit, short or full rubber.* names (list or "a,b"); default ["epsilon0"];
        allowed: the keys of :data:`DEFAULT_BOUNDS`.  fit_b_over_omega adds b_over_omega.
    bounds : {"rubber.epsilon0": (lo, hi), ...} search ranges (default :data:`DEFAULT_BOUNDS`).
    scan : evaluate this many log-spaced values of the first fitted parameter over its bounds
        first (the others at their start) and start from the best.
    jobs : local worker processes for the solves (default: one per load, at least one per core; 1
        solves in this process).  scheduler : a Dask scheduler to run them on instead, as for
        :func:`skroll.studies.sweep.run_sweep`.  executor : an open ``concurrent.futures`` executor of
        worker processes to run them on instead (e.g. one pool for a calibration and the sweeps
        after it: ``paper_figures/make_all.py``); jobs is then ignored.
    work_dir : cache of the evaluations (work_dir/evaluations); None keeps them in memory.
    max_evaluations : cap on the optimiser's function evaluations (Jacobian columns not counted).
    tolerance : the largest |ln residual| at which the fit counts as a success (default
        :data:`TOLERANCE` of the target's kind).

    Returns the report dict (see the module docstring); ``report["scene"]`` is the fitted scene,
    ``report["success"]`` whether it met the target, ``report["failure"]`` why not (None on success).
    A missed target is reported, not raised.  Raises CalibrationError for unusable input or a
    failed evaluation, SweepError if another process uses work_dir.
    """
    t0 = time.perf_counter()
    _check_arguments(loads, target, jobs, scan, tolerance, xtol, work_dir, fit, max_evaluations)
    base_scene = as_scene(base_scene)
    names = fit_names(fit, fit_b_over_omega)
    loads, goal, target_info = make_target(loads, target, band, measured)
    bounds, probed, start, ln_bounds = _start_and_bounds(base_scene, names, bounds)
    settings = _settings(goal, tolerance, xtol, max_evaluations)
    with _evaluations(base_scene, loads, goal, work_dir, progress, jobs, scheduler, executor) as model:
        fit = _fit(model, start, names, probed, ln_bounds, scan, xtol, max_evaluations)
    return _report(model, *fit, names, probed, start, bounds, ln_bounds, target_info, t0, settings)


def _check_arguments(loads, target, jobs, scan, tolerance, xtol, work_dir, fit, max_evaluations):
    """calibrate's TypeError for an argument of another type, naming it (runners.check_arguments)."""
    check_arguments(
        "calibrate", loads=(loads, "numbers"), target=(target, "number"), jobs=(jobs, "int"), scan=(scan, "int"),
        tolerance=(tolerance, "number"), xtol=(xtol, "number"), work_dir=(work_dir, "path"), fit=(fit, "names"),
        max_evaluations=(max_evaluations, "int"),
    )  # fmt: skip


def _settings(goal, tolerance, xtol, max_evaluations):
    """{tolerance, xtol, max_evaluations} of a fit (the tolerance by default the target kind's); a
    CalibrationError for a tolerance ≤ 0 or a max_evaluations that is not an integer ≥ 1."""
    tolerance = TOLERANCE[goal[0]] if tolerance is None else float(tolerance)
    if not tolerance > 0:
        raise CalibrationError(f"tolerance {tolerance}: must be > 0 (the largest ln residual counted as met)")
    if not (isinstance(max_evaluations, int) and max_evaluations >= 1):
        raise CalibrationError(f"max_evaluations {max_evaluations}: must be an integer >= 1")
    return {"tolerance": tolerance, "xtol": xtol, "max_evaluations": max_evaluations}


def _fit(model, start, names, probed, ln_bounds, scan, xtol, max_evaluations):
    """(solution, scan, fitted values, F_R at the loads there, sensitivity columns of the probed fields there)."""
    sol, scanned = _least_squares(model, start, names, ln_bounds, scan, xtol, max_evaluations)
    fitted = _values(start, names, sol.x)
    F = model.F_R(fitted)
    sens = _sensitivities(model, fitted, probed)  # fitted ones first, then ε0 and B/ω if not fitted
    return sol, scanned, fitted, F, sens


def _sensitivities(model, values, which):
    """d ln F_R / d ln p at the values, one column per field of which (forward differences, step DIFF_STEP),
    the columns' solves at once."""
    points = [values]
    for name in which:
        v = dict(values)
        v[name] = float(f"{v[name] * math.exp(DIFF_STEP):.10g}")
        points.append(v)
    F = model.batch(points)
    f0 = np.log(F[0])
    return np.column_stack([(np.log(Fj) - f0) / DIFF_STEP for Fj in F[1:]])


def _least_squares(model, start, names, ln_bounds, scan, xtol, max_evaluations):
    """Minimise Σ r_i² over ln p of the fitted names within the ln bounds; returns (solution, scan).

    The scan is the list of (Σ r_i², ln p) of the scanned starts (empty without scan).
    """
    from scipy.optimize import least_squares

    lo, hi = ln_bounds
    goal = model.target

    def fun(x):
        return residuals(model.F_R(_values(start, names, x)), model.loads, goal)

    def jac(x):
        # d r_i / d ln p = d ln F_R,i / d ln p where r_i depends on F_R,i; 0 inside a target band
        active = (fun(x) != 0.0) if goal[0] == "band" else np.ones(len(model.loads), bool)
        return _sensitivities(model, _values(start, names, x), names) * active[:, None]

    x0, scanned = _scan(model, start, names, np.clip(np.log([start[n] for n in names]), lo, hi), lo, hi, scan)
    # keep the start strictly inside the bounds (least_squares requires it)
    x0 = np.minimum(np.maximum(x0, lo + 1e-9), hi - 1e-9)
    sol = least_squares(
        fun,
        x0,
        jac=jac,
        bounds=(lo, hi),
        method="trf",
        xtol=xtol,
        ftol=1e-10,
        gtol=1e-10,
        max_nfev=max_evaluations,
        x_scale=1.0,
    )
    return sol, scanned


def _scan(model, start, names, x0, lo, hi, scan):
    """(start, scan): the best of scan log-spaced values of the first fitted parameter over its bounds
    (the others at x0, all solved at once) and every (Σ r_i², ln p) evaluated; x0 and [] without a scan."""
    if not (scan and scan > 1):
        return x0, []
    xs = []
    for xe in np.linspace(lo[0], hi[0], int(scan)):
        x = x0.copy()
        x[0] = xe
        xs.append(x)
    F = model.batch([_values(start, names, x) for x in xs])
    scanned = [(float(np.sum(residuals(f, model.loads, model.target) ** 2)), x) for f, x in zip(F, xs)]
    return min(scanned, key=lambda s: s[0])[1], scanned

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

import contextlib
import csv
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from ..numerics.active_set import Start
from ..numerics.discretize import GEOMETRY
from ..output import open_atomic, write_json, write_text_atomic
from ..scene import as_scene, scene_to_toml
from .points import point_dir_name, scene_hash
from .processes import output_lock, process_pool
from .targets import COMPUTED_BAND, MEASURED_BAND, CalibrationError, make_target, residuals, target_F_R

DEFAULT_LOADS = (6000.0, 8500.0, 11500.0)  # N
DIFF_STEP = 0.02  # forward-difference step in ln p (2 %)
#: in ln p: a solve starts warm from a solved point this close (else from rest), and two solved points
#: this close predict the warm state between them linearly
LINEAR_SPAN = 0.1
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
#: default tolerance on max_i |ln residual| for success, per target kind (band: inside it to 1 %)
TOLERANCE = {"coefficient": 0.05, "measured": 0.05, "band": math.log(1.01)}
#: why scipy.optimize.least_squares stopped, by its status, in the report's words
STOP_REASONS = {
    -1: "the optimiser refused its input (improper bounds or start)",
    0: "the evaluation budget ran out (max_evaluations = {max_evaluations}, --max-evaluations) "
    "before the fit converged",
    1: "the gradient of the squared residual vanished: no small change of the fitted parameters reduces the miss "
    "(a minimum of the residual, or a flat region)",
    2: "the squared residual stopped decreasing (relative change below 1e-10)",
    3: "the fitted parameters stopped moving (step below xtol = {xtol} in ln p)",
    4: "the squared residual stopped decreasing and the fitted parameters stopped moving",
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


class _Model:
    """Evaluations of F_R(loads; p), cached by the exact parameter values.

    Every (p, load) is one rolling solve, warm-started from the state solved at that load for the
    nearest p so far if it is near (docs/numerics.md#cost-of-a-calibration); the solves of a batch (a point and its
    Jacobian columns) run at once on the executor.  submit: task -> future (None: solve here).
    """

    def __init__(self, base, loads, target, submit, work_dir, progress):
        self.base, self.loads, self.target = base, list(loads), target
        self.submit, self.progress = submit, progress
        self.work_dir = Path(work_dir) / "evaluations" if work_dir is not None else None
        self.cache, self.history, self.solves = {}, [], 0
        self.states = {load: [] for load in self.loads}  # per load: (parameter values, warm state) solved
        self.kept = {}  # this process's discretizations when it solves the tasks itself

    def scene(self, values):
        return as_scene(self.base, {name: float(value) for name, value in values.items()})

    def F_R(self, values):
        """F_R at every load for the parameter values {name: value} (every fitted or probed field given)."""
        return self.batch([values])[0]

    def batch(self, points):
        """F_R at every load for each parameter point of points (a list of {name: value}), solved at once."""
        keys = [tuple(sorted((k, float(v)) for k, v in values.items())) for values in points]
        todo = list(dict.fromkeys(k for k in keys if k not in self.cache))
        tasks = [(key, load) for key in todo for load in self.loads]
        found = {t: self._read(*t) for t in tasks}
        runs = {t: self._task(*t) for t in tasks if found[t] is None}
        if self.submit is None:
            futures = {t: solve_task(task, self.kept) for t, task in runs.items()}
        else:
            futures = {t: self.submit(task) for t, task in runs.items()}
        for t in runs:
            found[t] = self._finish(t, futures[t])
        for key in todo:
            self._record(key, [found[(key, load)] for load in self.loads])
        return [self.cache[k] for k in keys]

    def _task(self, key, load):
        """(scene, warm state or None) of one solve: from the state at this load nearest in ln p, if it is
        within LINEAR_SPAN; else from rest (on the discretization kept)."""
        values = dict(key)
        scene = as_scene(self.base, {**values, "operation.load": load})
        near = sorted(self.states[load], key=lambda s: _distance(s[0], values))[:2]
        if not near or _distance(near[0][0], values) > LINEAR_SPAN:
            # from a far state the fixed point can settle elsewhere (docs/numerics.md#cost-of-a-calibration)
            return scene, None
        # from a neighbour the rk4 start only moves away from the implicit fixed point it is near
        return as_scene(scene, {"rolling.explicit_until": 0.0}), _interpolated(values, *near)

    def _point_dir(self, key, load):
        point = {**dict(key), "operation.load": load}
        return self.work_dir / point_dir_name(point, as_scene(self.base, point), "roll")

    def _read(self, key, load):
        """The F_R of an earlier run of this calibration's cache (None: not there, or of another scene)."""
        if self.work_dir is None:
            return None
        path = self._point_dir(key, load) / "results.json"
        try:
            saved = json.loads(path.read_text())
            scene = as_scene(self.base, {**dict(key), "operation.load": load})
            if saved["scene_hash"] == scene_hash(scene, "roll") and saved["converged"] is True:
                return {"F_R": float(saved["F_R_N"]), "solved": 0}
        except (OSError, ValueError, KeyError, TypeError):
            pass
        return None

    def _finish(self, t, future):
        """The solved task's row: its warm state kept, its result written to the cache."""
        row = future if isinstance(future, dict) else _row(future)
        key, load = t
        if row.get("error"):
            raise CalibrationError(f"evaluation at {dict(key)} failed: operation.load={load:g}: {row['error']}")
        self.solves += 1
        self.states[load].append((dict(key), row.pop("state")))
        if self.work_dir is not None:
            scene = as_scene(self.base, {**dict(key), "operation.load": load})
            out = self._point_dir(key, load)
            out.mkdir(parents=True, exist_ok=True)
            record = {"scene_hash": scene_hash(scene, "roll"), "converged": True, "F_R_N": row["F_R"], **row}
            write_text_atomic(out / "results.json", json.dumps(record, indent=1) + "\n")
        return row

    def _record(self, key, rows):
        F = np.array([r["F_R"] for r in rows], float)
        residual = residuals(F, self.loads, self.target)
        self.cache[key] = F
        self.history.append(
            {
                **dict(key),
                "F_R_N": F.tolist(),
                "residual": residual.tolist(),
                "rms": float(np.sqrt(np.mean(residual**2))),
                "iterations": [r.get("iterations") for r in rows],
                "warm_started": [r.get("warm") for r in rows],
            }
        )
        if self.progress:
            vals = ", ".join(f"{k} = {v:.6g}" for k, v in dict(key).items())
            print(
                f"[calibrate] {len(self.history)}: {vals}: F_R/F1 = "
                + ", ".join(f"{f / load:.5f}" for f, load in zip(F, self.loads))
                + f", rms log residual {self.history[-1]['rms']:.4f}",
                file=sys.stderr,
                flush=True,
            )


def _distance(a, b):
    """Distance of two parameter points {name: value > 0} in ln p (over the fields of b)."""
    return math.sqrt(sum(math.log(a[k] / b[k]) ** 2 for k in b))


def _interpolated(values, nearest, second=None):
    """The warm state for values: the unknowns of the nearest solved point moved along the line to the
    second nearest (linear in ln p, projected), its contact set and ring state as they are.

    Taken when the two points are within LINEAR_SPAN of each other and the values within twice
    that distance of the nearest, else the nearest's as it is: a linear predictor cuts the fixed
    point's start error from O(δ) to O(δ²), along a short line only.
    """
    (pa, sa), (pb, sb) = nearest, second or nearest
    keys = sorted(values)
    a, b, p = (np.log([q[k] for k in keys]) for q in (pa, pb, values))
    d = b - a
    span = float(np.linalg.norm(d))
    if not 0 < span <= LINEAR_SPAN or np.linalg.norm(p - a) > 2 * span or sa[1].shape != sb[1].shape:
        return sa
    t = float((p - a) @ d / (d @ d))
    return (sa[0], sa[1] + t * (sb[1] - sa[1]), sa[2])


def _row(future):
    """A worker's row, or the error of a worker that crashed."""
    try:
        return future.result()
    except Exception as exc:  # noqa: BLE001 - a crashed worker: the evaluation failed
        return {"error": f"{type(exc).__name__}: {exc}"}


#: in a worker process: per geometry, the discretization, stiffness and factorization of its last solve
_KEPT = {}


def solve_task(task, kept=None):
    """One solve of the calibration (in a worker process): F_R of the scene, warm from the state given.

    task: (scene, state) with state = (contact set, unknowns, ring end state) of an earlier solve at
    a neighbouring point, or None (from rest).  The discretization, stiffness and factorization are
    this process's own (kept, default the worker's), so only the state travels.  Returns a row
    with F_R (N), iterations, wall_time_s and the new state, or an error.
    """
    from ..rolling import solve_rolling

    scene, state = task
    kept = _KEPT if kept is None else kept
    geometry = json.dumps([scene[s] for s in GEOMETRY] + [scene["contact"]["quadrature"]], default=str)
    held = kept.get(geometry)
    start = None
    if held is not None and state is not None:
        start = Start("rolling", held["disc"], held["operators"], held.pop("system", {}), *state)
    try:
        result = solve_rolling(scene, disc=held["disc"] if held else None, start=start)
    except Exception as exc:  # noqa: BLE001 - reported to the fit, which stops with it
        return {"error": f"{type(exc).__name__}: {exc}"}
    if not result["converged"]:
        return {"error": f"not converged: {result.summary.get('reason', 'unknown reason')}"}
    s = result.start
    kept.clear()  # one geometry at a time: the last
    kept[geometry] = {"disc": s.disc, "operators": s.operators, "system": s.system}
    return {
        "F_R": float(result["rolling"]["rolling_resistance_N"]),
        "iterations": int(result["solver"]["iterations"]),
        "wall_time_s": float(result["solver"]["wall_time_s"]),
        "warm": start is not None,
        "state": (s.active, s.x, s.ev_last),
    }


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
    base_scene = as_scene(base_scene)
    names = fit_names(fit, fit_b_over_omega)
    loads, goal, target_info = make_target(loads, target, band, measured)
    bounds, probed, start, ln_bounds = _start_and_bounds(base_scene, names, bounds)
    tolerance = TOLERANCE[goal[0]] if tolerance is None else float(tolerance)
    if not tolerance > 0:
        raise CalibrationError(f"tolerance {tolerance}: must be > 0 (the largest ln residual counted as met)")
    if not (isinstance(max_evaluations, int) and max_evaluations >= 1):
        raise CalibrationError(f"max_evaluations {max_evaluations}: must be an integer >= 1")
    settings = {"tolerance": tolerance, "xtol": xtol, "max_evaluations": max_evaluations}

    cache = Path(work_dir) / "evaluations" if work_dir is not None else None
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
    with (
        output_lock(cache) if cache is not None else contextlib.nullcontext(),
        _executor(jobs, scheduler, len(loads), executor) as submit,
    ):
        model = _Model(base_scene, loads, goal, submit, work_dir, progress)
        sol, scanned = _least_squares(model, start, names, ln_bounds, scan, xtol, max_evaluations)
        fitted = _values(start, names, sol.x)
        F = model.F_R(fitted)
        sens = _sensitivities(model, fitted, probed)  # fitted ones first, then ε0 and B/ω if not fitted
    return _report(
        model, sol, scanned, fitted, F, sens, names, probed, start, bounds, ln_bounds, target_info, t0, settings
    )


@contextlib.contextmanager
def _executor(jobs, scheduler, n_loads, executor=None):
    """task -> future on a Dask cluster, the executor given, or a local pool, or None (solve in this
    process: jobs = 1).

    The local pool has ``jobs`` processes, by default one per load (at least one per core): a
    batch's solves are one per load and Jacobian column, so they keep every core busy even when
    the loads do not divide among the cores.
    """
    if scheduler is not None:
        from .runners import _dask_client

        client, owned = _dask_client(scheduler)
        try:
            yield lambda task: client.submit(solve_task, task, pure=False)
        finally:
            if owned:
                client.close()
        return
    if executor is not None:
        yield lambda task: executor.submit(solve_task, task)
        return
    workers = jobs or max(os.cpu_count() or 1, n_loads)
    if workers == 1:
        yield None
        return
    with process_pool(workers) as pool:
        yield lambda task: pool.submit(solve_task, task)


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


def _load_rows(loads, F, residual, goal, sens, probed):
    """One report row per load: F_R, coefficient, target, ln residual, bands met, sensitivities."""
    targets = target_F_R(goal, loads)
    rows = []
    for k, load in enumerate(loads):
        c = F[k] / load
        rows.append(
            {
                "load_N": load,
                "F_R_N": float(F[k]),
                "coefficient": float(c),
                "target_F_R_N": float(targets[k]),
                "log_residual": float(residual[k]),
                "in_measured_band": MEASURED_BAND[0] <= c <= MEASURED_BAND[1],
                "in_computed_band": COMPUTED_BAND[0] <= c <= COMPUTED_BAND[1],
                **{f"dlnFR_dln_{n.split('.')[1]}": float(sens[k, j]) for j, n in enumerate(probed)},
            }
        )
    return rows


def stop_reason(status, xtol, max_evaluations):
    """The optimiser's stop (least_squares' status) in the report's words."""
    text = STOP_REASONS.get(int(status), f"the optimiser stopped with status {int(status)}")
    return text.format(xtol=xtol, max_evaluations=max_evaluations)


def _failure(report, settings):
    """Why the fit missed its target (None if it met it)."""
    if report["success"]:
        return None
    worst = max(report["rows"], key=lambda r: abs(r["log_residual"]))
    t = report["target"]
    if t["kind"] == "band":
        aim = f"the band {t['band'][0]:g}-{t['band'][1]:g}"
    elif t["kind"] == "coefficient":
        aim = f"F_R/F1 = {t['coefficient']:g}"
    else:
        aim = "the measured F_R"
    return (
        f"the fit missed {aim}: the largest ln residual is {report['residual_max']:.4f} "
        f"(x{math.exp(abs(worst['log_residual'])):.3g} off at F1 = {worst['load_N']:g} N, "
        f"F_R/F1 = {worst['coefficient']:.5f}), above the tolerance {settings['tolerance']:.4g}; "
        f"the fit stopped: {report['optimizer']['reason']}"
    )


def _report(model, sol, scanned, fitted, F, sens, names, probed, start, bounds, ln_bounds, target_info, t0, settings):
    """The report dict of :func:`calibrate` (see the module docstring).

    sol, scanned : from :func:`_least_squares`; fitted, F, sens : the fitted values, F_R at the loads
    and the sensitivity columns of the probed fields there; settings : tolerance, xtol,
    max_evaluations; the rest as in :func:`calibrate`.
    """
    loads, goal = model.loads, model.target
    residual = residuals(F, loads, goal)
    J = sens[:, : len(names)]
    cond = float(np.linalg.cond(J)) if J.shape[1] > 1 else 1.0
    at_bound = [n for n, xi, a, b in zip(names, sol.x, *ln_bounds) if xi - a < 1e-6 or b - xi < 1e-6]
    scene = model.scene({n: fitted[n] for n in names})
    report = {
        "fitted": {n: fitted[n] for n in names},
        "initial": {n: start[n] for n in names},
        "bounds": {n: list(bounds[n]) for n in names},
        "target": target_info,
        "loads_N": list(loads),
        "rows": _load_rows(loads, F, residual, goal, sens, probed),
        "residual_rms": float(np.sqrt(np.mean(residual**2))),
        "residual_max": float(np.abs(residual).max()),
        "sensitivity": {n: float(np.mean(sens[:, j])) for j, n in enumerate(probed)},
        "jacobian_condition": cond,
        "at_bound": at_bound,
        "tolerance": settings["tolerance"],
        "optimizer": {
            "status": int(sol.status),
            "reason": stop_reason(sol.status, settings["xtol"], settings["max_evaluations"]),
            "scipy_message": sol.message,
            "nfev": int(sol.nfev),
            "njev": int(sol.njev or 0),
        },
        "evaluations": len(model.history),
        "solves": model.solves,
        "history": model.history,
        "scan": [{names[0]: float(np.exp(x[0])), "sum_sq": s} for s, x in scanned],
        "mesh": {k: scene["mesh"][k] for k in ("n_fine", "n_radial", "n_axial")},
        "wall_time_s": time.perf_counter() - t0,
        "scene": scene,
    }
    report["success"] = bool(report["residual_max"] <= settings["tolerance"])
    report["failure"] = _failure(report, settings)
    report["notes"] = _notes(report)
    return report


def _notes(report):
    notes = []
    kind = report["target"]["kind"]
    if report["residual_max"] > 0.01:
        if kind == "measured":
            notes.append("the measured values are not met at every load (residual above 1 %)")
        else:
            notes.append(
                ("the band is" if kind == "band" else "the target is") + " not met at every load: the "
                "computed F_R/F1 keeps a load dependence the fitted parameters cannot remove, or F_R has "
                "a maximum over ε0 below the target"
            )
    if report["at_bound"]:
        notes.append(f"the fit ended at the bound of {', '.join(report['at_bound'])}: widen --bounds")
    s = report["sensitivity"]
    if abs(s[EPS0] + s[B_OMEGA]) < 0.1 * max(abs(s[EPS0]), 1e-12):
        notes.append("d ln F_R/d ln ε0 ≈ −d ln F_R/d ln(B/ω): only the ratio (B/ω)/ε0 is identifiable (λ_ch − 1 ≪ ε0)")
    return notes


def write_outputs(report, out_dir, scene_path=None, write_scene=True):
    """DIR/calibrated.toml (or scene_path), DIR/calibration.json, DIR/calibration.csv; returns the scene
    path, or None if the scene was not written.

    write_scene : False skips the fitted scene (``skroll calibrate`` passes False for a fit that
        missed its target, unless --write-anyway) and removes a DIR/calibrated.toml left by an
        earlier run, so that it cannot pass for this fit's.  A scene written for a missed target
        says so in its first line.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    default = scene_path is None
    scene_path = Path(scene_path) if scene_path is not None else out / "calibrated.toml"
    if write_scene:
        scene_path.parent.mkdir(parents=True, exist_ok=True)
        fitted = ", ".join(f"{k} = {v:.6g}" for k, v in report["fitted"].items())
        missed = "" if report.get("success", True) else "; DID NOT MEET ITS TARGET (see calibration.json)"
        write_text_atomic(
            scene_path,
            f"# skroll calibrate: {fitted}; rms log residual {report['residual_rms']:.3g}{missed}\n"
            + scene_to_toml(report["scene"]),
        )
    else:
        if default:
            scene_path.unlink(missing_ok=True)
        scene_path = None
    body = {k: v for k, v in report.items() if k != "scene"}
    body["scene_file"] = str(scene_path) if scene_path is not None else None
    write_json(out / "calibration.json", body)
    names = sorted({k for h in report["history"] for k in h if k.startswith("rubber.")})
    with open_atomic(out / "calibration.csv", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(names + [f"F_R_N@{load:g}" for load in report["loads_N"]] + ["rms_log_residual"])
        for h in report["history"]:
            writer.writerow([h.get(n, "") for n in names] + h["F_R_N"] + [h["rms"]])
    return scene_path

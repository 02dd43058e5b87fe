"""Calibration of the rubber: fit ε0 (and other rubber values, e.g. G*) to a rolling-resistance target.

Command line::

    skroll calibrate [SCENE.toml] [--set section.key=value ...] [--loads 6000,8500,11500]
                     [--band 0.017:0.019 | --target 0.018 | --measured FILE.csv]
                     [--fit epsilon0,viscous_shear_modulus] [--fit-b-over-omega]
                     [--bounds [NAME=]LO:HI ...] [--scan N] [--jobs N] [--out DIR] [--write FILE.toml]

Fitted parameters p (``--fit``, short or full names, default ε0 alone): the keys of
:data:`DEFAULT_BOUNDS` (epsilon0, b_over_omega, viscous_shear_modulus G*, shear_modulus G,
flow_exponent_m, flow_exponent_n), each within its bounds; ``--fit-b-over-omega`` is
``--fit ...,b_over_omega``.  The residual at load F1_i, with c_i = F_R,i / F1_i:

- band (default, ``--band LO:HI``, default the paper's measured band 0.017–0.019): the ln
  distance outside it, r_i = min(0, ln(c_i/LO)) + max(0, ln(c_i/HI)) (0 inside);
- centre (``--target c``): r_i = ln(c_i / c);
- measured (``--measured FILE.csv`` of (load_N, rolling_resistance_N) pairs; then its loads are
  used): r_i = ln(F_R,i / F_R,i^measured).

``scipy.optimize.least_squares`` minimises Σ r_i² over ln p within the bounds, with a
forward-difference Jacobian (step ``DIFF_STEP`` in ln p); every evaluation is one sweep over the
loads (:func:`skroll.sweep.run_sweep`), cached in ``DIR/evaluations`` so that a rerun solves
nothing again.  The report gives the fitted values, the residual, the sensitivities
d ln F_R / d ln p of every fitted parameter (and of ε0 and B/ω) and the condition number of the
Jacobian of the fitted columns.

Why the band is the default (benchmarks/results/calibration_parameters.md, mesh 36×6×4, fit of ε0
and G* at 6, 8.5, 11.5 kN, 5 kN evaluated afterwards): the measurement is a band, and fitting its
centre over-constrains the fit.  The centre 0.018 gave F_R/F1 = 0.0172, 0.0179, 0.0181, 0.0180 at
5, 6, 8.5, 11.5 kN (G* = 5.59 MPa): inside the measured band but above the paper's computed band
0.015–0.018 at 8.5 kN.  The measured band 0.017–0.019 gave 0.0161, 0.0170, 0.0173, 0.0174
(G* = 4.51 MPa): every load inside the computed band, the calibration loads also inside the
measured one.  A band fit stops at the first parameters that put every load inside, i.e. on the
edge it approaches (from the paper's values, the lower edge): loads outside the fit (here 5 kN)
may then lie just outside the band.  Fitting the computed band 0.015–0.018 itself hugs its lower
edge at 6 kN and leaves 5 kN at 0.0136; adding 5 kN to the loads of the measured-band fit led it to
a steeper solution (0.0170–0.0190, above 0.018).  At the default mesh 48×8×6,
``skroll calibrate --fit epsilon0,viscous_shear_modulus`` gives ε0 = 0.00322, G* = 4.85 MPa and
F_R/F1 = 0.0170, 0.0176, 0.0179 at 6, 8.5, 11.5 kN (0.0169 at 5 kN): zero residual, inside the
computed band at every load of fig. 5 and inside the measured band at the calibration loads.

F_R is NOT monotone in ε0: ε0 sets the relaxation rate of the viscous branch (f ∝ (B/ω)/(λ_ch − 1
+ ε0)), and the dissipation peaks where the relaxation time matches the time a particle takes to
cross the contact (as for a Maxwell element, ωτ ≈ 1).  Large ε0 → slow flow → the viscous branch
barely relaxes; small ε0 → fast flow → it is always relaxed; both dissipate little.  A target
above that peak cannot be met with ε0 alone: with the paper's values the peak F_R/F1 is about
0.014–0.017 over 6–11.5 kN, rising ~20 % with the load, so ε0 alone reaches neither band at every
load.  G* raises the peak and, on the fast-flow side (small ε0), flattens the load dependence
(flat near G* ≈ 5 MPa): ``--fit epsilon0,viscous_shear_modulus`` reaches both bands.  The flow
exponents m and n do not (they only move the ε0 of the peak).  Below the peak there are two
solutions, one on each side; the fit finds the one on the side of its start (the scene's values,
or the best point of ``--scan``, a log-spaced scan of the first fitted parameter).  With m = n = 1
and λ_ch − 1 ≪ ε0 only the ratio (B/ω)/ε0 matters, so fitting both is nearly degenerate: their
sensitivities nearly cancel and the Jacobian condition number is large.

The fitted scene is written as TOML (``DIR/calibrated.toml`` or ``--write``); ``skroll roll FILE``
accepts it.  ``DIR/calibration.json`` holds the report, ``DIR/calibration.csv`` every evaluation.
"""

import argparse
import contextlib
import csv
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from .scene import SceneError, load_scene, scene_to_toml, validate
from .sweep import SweepError, parse_value, process_pool, run_sweep

DEFAULT_LOADS = (6000.0, 8500.0, 11500.0)
MEASURED_BAND = (0.017, 0.019)
COMPUTED_BAND = (0.015, 0.018)
DEFAULT_BAND = MEASURED_BAND
DIFF_STEP = 0.02  # forward-difference step in ln p (2 %)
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


class CalibrationError(RuntimeError):
    """An evaluation failed (a point of the sweep did not solve) or the input is unusable."""


def read_measured(path):
    """(loads, F_R) from a CSV of (load_N, rolling_resistance_N) pairs; a header row is optional.

    Columns are found by name (load_N / F1 / load, rolling_resistance_N / F_R), else the first two.
    """
    with open(path, newline="") as file:
        table = [row for row in csv.reader(file) if row and any(c.strip() for c in row)]
    if not table:
        raise CalibrationError(f"{path}: no data")

    def numeric(row):
        try:
            [float(c) for c in row[:2]]
            return True
        except ValueError:
            return False

    i_load, i_fr = 0, 1
    if not numeric(table[0]):
        header = [c.strip().lower() for c in table.pop(0)]
        for names, pick in (({"load_n", "f1", "f1_n", "load"}, "load"),
                            ({"rolling_resistance_n", "f_r", "f_r_n", "fr", "rolling_resistance"}, "fr")):
            hits = [k for k, h in enumerate(header) if h in names]
            if hits and pick == "load":
                i_load = hits[0]
            elif hits:
                i_fr = hits[0]
    try:
        pairs = sorted((float(r[i_load]), float(r[i_fr])) for r in table)
    except (ValueError, IndexError) as exc:
        raise CalibrationError(f"{path}: expected numeric (load_N, rolling_resistance_N) rows: {exc}") from exc
    if any(not (a > 0 and b > 0) for a, b in pairs):
        raise CalibrationError(f"{path}: loads and rolling resistances must be > 0")
    return [a for a, _ in pairs], [b for _, b in pairs]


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


def residuals(F_R, loads, target):
    """ln residuals of F_R (N) at the loads (N) for a target (see the module docstring).

    target : ("coefficient", c), ("band", (lo, hi)) or ("measured", F_R_measured).
    """
    F_R, loads = np.asarray(F_R, float), np.asarray(loads, float)
    kind, value = target
    if kind == "coefficient":
        return np.log(F_R / (value * loads))
    if kind == "measured":
        return np.log(F_R / np.asarray(value, float))
    lo, hi = value
    c = F_R / loads
    return np.minimum(0.0, np.log(c / lo)) + np.maximum(0.0, np.log(c / hi))


class _Model:
    """Evaluations of F_R(loads; p), cached by the exact parameter values."""

    def __init__(self, base, loads, target, jobs, work_dir, scheduler, executor, progress):
        self.base, self.loads, self.target = base, list(loads), target
        self.jobs, self.scheduler, self.executor, self.progress = jobs, scheduler, executor, progress
        self.work_dir = Path(work_dir) / "evaluations" if work_dir is not None else None
        self.cache, self.history, self.solves = {}, [], 0

    def scene(self, values):
        scene = {s: dict(t) for s, t in self.base.items()}
        for name, value in values.items():
            section, key = name.split(".")
            scene[section][key] = float(value)
        return validate(scene)

    def F_R(self, values):
        """F_R at every load for the parameter values {name: value} (every fitted or probed field given)."""
        key = tuple(sorted((k, float(v)) for k, v in values.items()))
        if key in self.cache:
            return self.cache[key]
        points = [{**{k: float(v) for k, v in values.items()}, "operation.load": load} for load in self.loads]
        rows = run_sweep(self.base, points, jobs=self.jobs, out=self.work_dir, scheduler=self.scheduler,
                         executor=self.executor, progress=False)
        self.solves += sum(r["solved"] for r in rows)
        failed = [r for r in rows if r["status"] != "ok"]
        if failed:
            raise CalibrationError(f"evaluation at {dict(key)} failed: " + "; ".join(
                f"{r['point']}: {r['error']}" for r in failed))
        F = np.array([r["F_R"] for r in rows], float)
        residual = residuals(F, self.loads, self.target)
        self.cache[key] = F
        self.history.append({**dict(key), "F_R_N": F.tolist(), "residual": residual.tolist(),
                             "rms": float(np.sqrt(np.mean(residual**2)))})
        if self.progress:
            vals = ", ".join(f"{k} = {v:.6g}" for k, v in dict(key).items())
            print(f"[calibrate] {len(self.history)}: {vals}: F_R/F1 = "
                  + ", ".join(f"{f / l:.5f}" for f, l in zip(F, self.loads))
                  + f", rms log residual {self.history[-1]['rms']:.4f}", file=sys.stderr, flush=True)
        return F


def calibrate(base_scene=None, loads=DEFAULT_LOADS, target=None, measured=None, band=None, fit=None,
              fit_b_over_omega=False, bounds=None, scan=0, jobs=None, work_dir=None, scheduler=None,
              max_evaluations=20, xtol=1e-3, progress=True):
    """Fit the flow-law parameters (default ε0) so that F_R/F1 at the loads matches the target.

    base_scene : resolved scene, TOML path or None (the paper's scene); its values are the start.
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
    jobs, scheduler : as for :func:`skroll.sweep.run_sweep` (one local pool is kept for the fit).
    work_dir : cache of the evaluations (work_dir/evaluations); None keeps them in memory.
    max_evaluations : cap on the optimiser's function evaluations (Jacobian columns not counted).

    Returns the report dict (see the module docstring); ``report["scene"]`` is the fitted scene.
    """
    from scipy.optimize import least_squares

    t0 = time.perf_counter()
    if base_scene is None or isinstance(base_scene, (str, Path)):
        base_scene = load_scene(base_scene)
    names = fit_names(fit, fit_b_over_omega)
    if measured is not None:
        if isinstance(measured, (str, Path)):
            source = str(measured)
            loads, fr = read_measured(measured)
        else:
            source = "given"
            loads, fr = [float(v) for v in measured[0]], [float(v) for v in measured[1]]
        goal = ("measured", list(fr))
        target_info = {"kind": "measured", "source": source, "F_R_N": list(fr)}
    elif target is not None and band is not None:
        raise CalibrationError("give a target coefficient or a target band, not both")
    elif target is None:
        lo_c, hi_c = (float(v) for v in (DEFAULT_BAND if band is None else band))
        if not 0 < lo_c < hi_c:
            raise CalibrationError(f"target band {lo_c}:{hi_c}: need 0 < lo < hi")
        goal = ("band", (lo_c, hi_c))
        target_info = {"kind": "band", "band": [lo_c, hi_c], "measured_band": list(MEASURED_BAND)}
    else:
        if not target > 0:
            raise CalibrationError(f"target coefficient {target}: must be > 0")
        goal = ("coefficient", float(target))
        target_info = {"kind": "coefficient", "coefficient": float(target), "measured_band": list(MEASURED_BAND)}
    loads = [float(v) for v in loads]
    if not loads:
        raise CalibrationError("no loads to fit")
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

    pool = process_pool(jobs) if scheduler is None and (jobs or 2) > 1 and len(loads) > 1 else None
    with pool if pool is not None else contextlib.nullcontext():
        model = _Model(base_scene, loads, goal, jobs, work_dir, scheduler, pool, progress)

        def values(x):
            v = dict(start)
            # 10 significant digits: readable point names, far below any effect on F_R
            v.update({n: float(f"{np.exp(xi):.10g}") for n, xi in zip(names, x)})
            return v

        def fun(x):
            return residuals(model.F_R(values(x)), loads, goal)

        def jac_columns(x, which):
            f0 = np.log(model.F_R(values(x)))
            cols = []
            for name in which:
                v = values(x)
                v[name] = float(f"{v[name] * math.exp(DIFF_STEP):.10g}")
                cols.append((np.log(model.F_R(v)) - f0) / DIFF_STEP)
            return np.column_stack(cols)

        def jac(x):
            # d r_i / d ln p = d ln F_R,i / d ln p where r_i depends on F_R,i; 0 inside a target band
            active = (fun(x) != 0.0) if goal[0] == "band" else np.ones(len(loads), bool)
            return jac_columns(x, names) * active[:, None]

        x0 = np.clip(np.log([start[n] for n in names]), lo, hi)
        scanned = []
        if scan and scan > 1:
            for xe in np.linspace(lo[0], hi[0], int(scan)):
                x = x0.copy()
                x[0] = xe
                scanned.append((float(np.sum(fun(x) ** 2)), x))
            x0 = min(scanned, key=lambda s: s[0])[1]
        # keep the start strictly inside the bounds (least_squares requires it)
        x0 = np.minimum(np.maximum(x0, lo + 1e-9), hi - 1e-9)
        sol = least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", xtol=xtol, ftol=1e-10, gtol=1e-10,
                            max_nfev=max_evaluations, x_scale=1.0)
        fitted = values(sol.x)
        F = model.F_R(fitted)
        residual = residuals(F, loads, goal)
        sens = jac_columns(sol.x, probed)  # fitted ones first, then ε0 and B/ω if not fitted
    J = sens[:, :len(names)]
    cond = float(np.linalg.cond(J)) if J.shape[1] > 1 else 1.0
    at_bound = [n for n, xi, a, b in zip(names, sol.x, lo, hi) if xi - a < 1e-6 or b - xi < 1e-6]
    scene = model.scene({n: fitted[n] for n in names})
    targets = {"coefficient": lambda: goal[1] * np.asarray(loads), "measured": lambda: np.asarray(goal[1], float),
               "band": lambda: np.sqrt(goal[1][0] * goal[1][1]) * np.asarray(loads)}[goal[0]]()
    rows = []
    for k, load in enumerate(loads):
        c = F[k] / load
        rows.append({"load_N": load, "F_R_N": float(F[k]), "coefficient": float(c), "target_F_R_N": float(targets[k]),
                     "log_residual": float(residual[k]),
                     "in_measured_band": MEASURED_BAND[0] <= c <= MEASURED_BAND[1],
                     "in_computed_band": COMPUTED_BAND[0] <= c <= COMPUTED_BAND[1],
                     **{f"dlnFR_dln_{n.split('.')[1]}": float(sens[k, j]) for j, n in enumerate(probed)}})
    report = {
        "fitted": {n: fitted[n] for n in names},
        "initial": {n: start[n] for n in names},
        "bounds": {n: list(bounds[n]) for n in names},
        "target": target_info,
        "loads_N": list(loads),
        "rows": rows,
        "residual_rms": float(np.sqrt(np.mean(residual**2))),
        "residual_max": float(np.abs(residual).max()),
        "sensitivity": {n: float(np.mean(sens[:, j])) for j, n in enumerate(probed)},
        "jacobian_condition": cond,
        "at_bound": at_bound,
        "optimizer": {"status": int(sol.status), "message": sol.message, "nfev": int(sol.nfev),
                      "njev": int(sol.njev or 0)},
        "evaluations": len(model.history),
        "solves": model.solves,
        "history": model.history,
        "scan": [{names[0]: float(np.exp(x[0])), "sum_sq": s} for s, x in scanned],
        "mesh": {k: scene["mesh"][k] for k in ("n_fine", "n_radial", "n_axial")},
        "wall_time_s": time.perf_counter() - t0,
        "scene": scene,
    }
    report["notes"] = _notes(report)
    return report


def _notes(report):
    notes = []
    kind = report["target"]["kind"]
    if report["residual_max"] > 0.01:
        if kind == "measured":
            notes.append("the measured values are not met at every load (residual above 1 %)")
        else:
            notes.append(("the band is" if kind == "band" else "the target is") + " not met at every load: the "
                         "computed F_R/F1 keeps a load dependence the fitted parameters cannot remove, or F_R has "
                         "a maximum over ε0 below the target")
    if report["at_bound"]:
        notes.append(f"the fit ended at the bound of {', '.join(report['at_bound'])}: widen --bounds")
    s = report["sensitivity"]
    if abs(s[EPS0] + s[B_OMEGA]) < 0.1 * max(abs(s[EPS0]), 1e-12):
        notes.append("d ln F_R/d ln ε0 ≈ −d ln F_R/d ln(B/ω): only the ratio (B/ω)/ε0 is identifiable "
                     "(λ_ch − 1 ≪ ε0)")
    return notes


def write_outputs(report, out_dir, scene_path=None):
    """DIR/calibrated.toml (or scene_path), DIR/calibration.json, DIR/calibration.csv; returns the scene path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scene_path = Path(scene_path) if scene_path is not None else out / "calibrated.toml"
    scene_path.parent.mkdir(parents=True, exist_ok=True)
    fitted = ", ".join(f"{k} = {v:.6g}" for k, v in report["fitted"].items())
    scene_path.write_text(f"# skroll calibrate: {fitted}; rms log residual {report['residual_rms']:.3g}\n"
                          + scene_to_toml(report["scene"]))
    body = {k: v for k, v in report.items() if k != "scene"}
    body["scene_file"] = str(scene_path)
    (out / "calibration.json").write_text(json.dumps(body, indent=2, default=_json_default) + "\n")
    names = sorted({k for h in report["history"] for k in h if k.startswith("rubber.")})
    with open(out / "calibration.csv", "w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(names + [f"F_R_N@{load:g}" for load in report["loads_N"]] + ["rms_log_residual"])
        for h in report["history"]:
            writer.writerow([h.get(n, "") for n in names] + h["F_R_N"] + [h["rms"]])
    return scene_path


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.bool_):
        return bool(value)
    raise TypeError(type(value))


def _parse_range(text, what):
    parts = [parse_value(p) for p in text.split(":")]
    if len(parts) != 2 or not all(isinstance(p, (int, float)) and not isinstance(p, bool) and p > 0 for p in parts):
        raise SweepError(f"{what} {text!r}: expected LO:HI with 0 < LO < HI")
    return float(parts[0]), float(parts[1])


def _parse_bounds(specs):
    """--bounds values: ``NAME=LO:HI`` (short or full rubber.* name) or a bare ``LO:HI`` for ε0."""
    bounds = {}
    for spec in specs:
        name, sep, text = spec.rpartition("=")
        full = fit_names([name])[0] if sep else EPS0
        bounds[full] = _parse_range(text, f"--bounds {full}")
    return bounds


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(
        prog="skroll calibrate",
        description="Fit flow-law parameters (default rubber.epsilon0) so that the computed F_R/F1 over a "
                    "load range matches a target coefficient, a target band or measured data.")
    parser.add_argument("scene", nargs="?", help="base scene TOML file (default: the paper's scene)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="override one field of the base scene (repeatable)")
    parser.add_argument("--loads", default=",".join(f"{v:g}" for v in DEFAULT_LOADS),
                        help="loads F1 of the fit, N (default 6000,8500,11500)")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--target", type=float, default=None,
                       help="target F_R/F1, e.g. 0.018: fit the centre instead of a band")
    group.add_argument("--band", default=None, metavar="LO:HI",
                       help="target band of F_R/F1, residual 0 inside (default 0.017:0.019, the measured band)")
    group.add_argument("--measured", metavar="FILE.csv", help="CSV of measured (load_N, rolling_resistance_N)")
    parser.add_argument("--fit", default="epsilon0", metavar="NAME,...",
                        help="rubber parameters to fit (default epsilon0); allowed: "
                             + ", ".join(n.split(".")[1] for n in DEFAULT_BOUNDS))
    parser.add_argument("--fit-b-over-omega", action="store_true", help="also fit b_over_omega (= --fit ...,b_over_omega)")
    parser.add_argument("--bounds", action="append", default=[], metavar="[NAME=]LO:HI",
                        help="search range of a fitted parameter (repeatable; no NAME: epsilon0, default 1e-4:1)")
    parser.add_argument("--bounds-b-over-omega", default=None, metavar="LO:HI",
                        help="range of b_over_omega (default 1e-3:10; = --bounds b_over_omega=LO:HI)")
    parser.add_argument("--scan", type=int, default=0, metavar="N",
                        help="first evaluate N log-spaced values of the first fitted parameter, start from the best")
    parser.add_argument("--max-evaluations", type=int, default=20, help="optimiser evaluations (default 20)")
    parser.add_argument("--jobs", type=int, default=None, help="local worker processes (default: all cores)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler (skroll[dask])")
    parser.add_argument("--out", default="calibrate", help="output and cache directory (default: calibrate)")
    parser.add_argument("--write", default=None, metavar="FILE.toml",
                        help="fitted scene file (default: OUT/calibrated.toml)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    args = parser.parse_args(argv)
    try:
        base = load_scene(args.scene, args.overrides)
        bounds = _parse_bounds(args.bounds)
        if args.bounds_b_over_omega:
            bounds[B_OMEGA] = _parse_range(args.bounds_b_over_omega, "--bounds-b-over-omega")
        loads = [float(parse_value(v)) for v in args.loads.split(",") if v.strip()]
        band = _parse_range(args.band, "--band") if args.band else None
        report = calibrate(base, loads=loads, target=args.target, measured=args.measured, band=band, fit=args.fit, fit_b_over_omega=args.fit_b_over_omega,
                           bounds=bounds, scan=args.scan, jobs=args.jobs, work_dir=args.out,
                           scheduler=args.scheduler, max_evaluations=args.max_evaluations, progress=not args.quiet)
        path = write_outputs(report, args.out, args.write)
    except (SceneError, SweepError, CalibrationError, ValueError) as err:
        print(f"skroll calibrate: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"skroll calibrate: error: {err}", file=sys.stderr)
        return 1
    print("\n".join(summary_lines(report)))
    print(f"  written            {path} (skroll roll {path}), {Path(args.out) / 'calibration.json'}")
    return 0


def summary_lines(report):
    fitted = ", ".join(f"{k} = {v:.5g} (start {report['initial'][k]:.4g})" for k, v in report["fitted"].items())
    t = report["target"]
    what = {"coefficient": lambda: f"F_R/F1 = {t['coefficient']:g}",
            "band": lambda: f"F_R/F1 in {t['band'][0]:g}-{t['band'][1]:g} (residual: ln distance outside)",
            "measured": lambda: f"measured F_R from {t['source']}"}[t["kind"]]()
    sens = ", ".join(f"d ln F_R/d ln {k.split('.')[1]} = {v:+.3f}" for k, v in report["sensitivity"].items())
    lines = [f"calibrated {fitted}",
             f"  target             {what}",
             f"  residual           rms {report['residual_rms']:.4f}, max {report['residual_max']:.4f} (ln)",
             f"  sensitivity        {sens}"
             + (f"; Jacobian condition {report['jacobian_condition']:.3g}" if len(report["fitted"]) > 1 else ""),
             f"  cost               {report['evaluations']} evaluations, {report['solves']} rolling solves, "
             f"{report['wall_time_s']:.1f} s"]
    label = "band centre F_R" if t["kind"] == "band" else "target F_R"
    for r in report["rows"]:
        lines.append(f"  F1 = {r['load_N']:7.0f} N: F_R = {r['F_R_N']:8.3f} N, F_R/F1 = {r['coefficient']:.5f} "
                     f"({label} {r['target_F_R_N']:.3f} N, residual {r['log_residual']:+.4f})")
    for note in report["notes"]:
        lines.append(f"  note               {note}")
    return lines

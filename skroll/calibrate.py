"""Calibration of the flow law: fit ε0 (and optionally B/ω) to a rolling-resistance target.

Command line::

    skroll calibrate [SCENE.toml] [--set section.key=value ...] [--loads 6000,8500,11500]
                     [--target 0.018 | --measured FILE.csv] [--fit-b-over-omega]
                     [--bounds 0.001:0.3] [--scan N] [--jobs N] [--out DIR] [--write FILE.toml]

The residual at load F1_i is r_i = ln(F_R,i / F_R,i^target), with F_R,i^target = c·F1_i for a
target coefficient c (default 0.018, the centre of the paper's measured band 0.017–0.019) or the
measured F_R of a CSV of (load_N, rolling_resistance_N) pairs (``--measured``; then its loads are
used).  ``scipy.optimize.least_squares`` minimises Σ r_i² over p = ln ε0 (and ln B/ω) within
bounds, with a forward-difference Jacobian (step ``DIFF_STEP`` in ln p); every evaluation is one
sweep over the loads (:func:`skroll.sweep.run_sweep`), cached in ``DIR/evaluations`` so that a
rerun solves nothing again.

F_R is NOT monotone in ε0: ε0 sets the relaxation rate of the viscous branch (f ∝ (B/ω)/(λ_ch − 1
+ ε0)), and the dissipation peaks where the relaxation time matches the time a particle takes to
cross the contact (as for a Maxwell element, ωτ ≈ 1).  Large ε0 → slow flow → the viscous branch
barely relaxes; small ε0 → fast flow → it is always relaxed; both dissipate little.  A target
coefficient above that peak cannot be met: the fit then ends on the peak with a non-zero residual
(reported).  Below the peak there are two solutions, one on each side; the fit finds the one on
the side of its start (the scene's ε0, or the best point of ``--scan``).  With m = n = 1 and
λ_ch − 1 ≪ ε0 only the ratio (B/ω)/ε0 matters, so fitting both parameters is nearly degenerate:
the report gives both sensitivities d ln F_R / d ln p (they nearly cancel) and the condition
number of the Jacobian.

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
DEFAULT_TARGET = 0.018
MEASURED_BAND = (0.017, 0.019)
COMPUTED_BAND = (0.015, 0.018)
DIFF_STEP = 0.02  # forward-difference step in ln p (2 %)
EPS0 = "rubber.epsilon0"
B_OMEGA = "rubber.b_over_omega"
DEFAULT_BOUNDS = {EPS0: (1e-4, 1.0), B_OMEGA: (1e-3, 10.0)}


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


class _Model:
    """Evaluations of F_R(loads; p), cached by the exact parameter values."""

    def __init__(self, base, names, loads, targets, jobs, work_dir, scheduler, executor, progress):
        self.base, self.names, self.loads, self.targets = base, names, list(loads), np.asarray(targets, float)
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
        """F_R at every load for the parameter values {name: value} (all of EPS0, B_OMEGA given)."""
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
        residual = np.log(F / self.targets)
        self.cache[key] = F
        self.history.append({**dict(key), "F_R_N": F.tolist(), "residual": residual.tolist(),
                             "rms": float(np.sqrt(np.mean(residual**2)))})
        if self.progress:
            vals = ", ".join(f"{k} = {v:.6g}" for k, v in dict(key).items())
            print(f"[calibrate] {len(self.history)}: {vals}: F_R/F1 = "
                  + ", ".join(f"{f / l:.5f}" for f, l in zip(F, self.loads))
                  + f", rms log residual {self.history[-1]['rms']:.4f}", file=sys.stderr, flush=True)
        return F


def calibrate(base_scene=None, loads=DEFAULT_LOADS, target=DEFAULT_TARGET, measured=None, fit_b_over_omega=False,
              bounds=None, scan=0, jobs=None, work_dir=None, scheduler=None, max_evaluations=20, xtol=1e-3,
              progress=True):
    """Fit ε0 (and B/ω if fit_b_over_omega) so that F_R/F1 at the loads matches the target.

    base_scene : resolved scene, TOML path or None (the paper's scene); its ε0 and B/ω are the start.
    loads : loads F1 (N) of the fit (ignored with measured).
    target : target coefficient F_R/F1 (default 0.018).
    measured : (loads, F_R) lists or a CSV path of measured pairs; overrides loads and target.
    bounds : {"rubber.epsilon0": (lo, hi), "rubber.b_over_omega": (lo, hi)} search ranges.
    scan : evaluate this many log-spaced ε0 values over its bounds first and start from the best.
    jobs, scheduler : as for :func:`skroll.sweep.run_sweep` (one local pool is kept for the fit).
    work_dir : cache of the evaluations (work_dir/evaluations); None keeps them in memory.
    max_evaluations : cap on the optimiser's function evaluations (Jacobian columns not counted).

    Returns the report dict (see the module docstring); ``report["scene"]`` is the fitted scene.
    """
    from scipy.optimize import least_squares

    t0 = time.perf_counter()
    if base_scene is None or isinstance(base_scene, (str, Path)):
        base_scene = load_scene(base_scene)
    if measured is not None:
        if isinstance(measured, (str, Path)):
            source = str(measured)
            loads, fr = read_measured(measured)
        else:
            source = "given"
            loads, fr = [float(v) for v in measured[0]], [float(v) for v in measured[1]]
        targets = np.asarray(fr, float)
        target_info = {"kind": "measured", "source": source, "F_R_N": list(fr)}
    else:
        loads = [float(v) for v in loads]
        if not target > 0:
            raise CalibrationError(f"target coefficient {target}: must be > 0")
        targets = float(target) * np.asarray(loads, float)
        target_info = {"kind": "coefficient", "coefficient": float(target), "measured_band": list(MEASURED_BAND)}
    if not loads:
        raise CalibrationError("no loads to fit")
    names = [EPS0] + ([B_OMEGA] if fit_b_over_omega else [])
    bounds = {**DEFAULT_BOUNDS, **(bounds or {})}
    start = {EPS0: base_scene["rubber"]["epsilon0"], B_OMEGA: base_scene["rubber"]["b_over_omega"]}
    if not start[B_OMEGA] > 0:
        raise CalibrationError("rubber.b_over_omega = 0: the rubber is elastic, there is nothing to fit")
    lo = np.log([bounds[n][0] for n in names])
    hi = np.log([bounds[n][1] for n in names])
    if not np.all(lo < hi):
        raise CalibrationError(f"bounds {bounds}: need lo < hi")

    pool = process_pool(jobs) if scheduler is None and (jobs or 2) > 1 and len(loads) > 1 else None
    with pool if pool is not None else contextlib.nullcontext():
        model = _Model(base_scene, names, loads, targets, jobs, work_dir, scheduler, pool, progress)

        def values(x):
            v = dict(start)
            # 10 significant digits: readable point names, far below any effect on F_R
            v.update({n: float(f"{np.exp(xi):.10g}") for n, xi in zip(names, x)})
            return v

        def fun(x):
            return np.log(model.F_R(values(x)) / targets)

        def jac_columns(x, which):
            f0 = np.log(model.F_R(values(x)))
            cols = []
            for name in which:
                v = values(x)
                v[name] = float(f"{v[name] * math.exp(DIFF_STEP):.10g}")
                cols.append((np.log(model.F_R(v)) - f0) / DIFF_STEP)
            return np.column_stack(cols)

        def jac(x):
            return jac_columns(x, names)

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
        residual = np.log(F / targets)
        sens = jac_columns(sol.x, [EPS0, B_OMEGA])  # both, fitted or not
    J = sens[:, :len(names)]
    cond = float(np.linalg.cond(J)) if J.shape[1] > 1 else 1.0
    at_bound = [n for n, xi, a, b in zip(names, sol.x, lo, hi) if xi - a < 1e-6 or b - xi < 1e-6]
    scene = model.scene(fitted)
    rows = []
    for k, load in enumerate(loads):
        c = F[k] / load
        rows.append({"load_N": load, "F_R_N": float(F[k]), "coefficient": float(c), "target_F_R_N": float(targets[k]),
                     "log_residual": float(residual[k]),
                     "in_measured_band": MEASURED_BAND[0] <= c <= MEASURED_BAND[1],
                     "in_computed_band": COMPUTED_BAND[0] <= c <= COMPUTED_BAND[1],
                     "dlnFR_dln_epsilon0": float(sens[k, 0]), "dlnFR_dln_b_over_omega": float(sens[k, 1])})
    report = {
        "fitted": {n: fitted[n] for n in names},
        "initial": {n: start[n] for n in names},
        "bounds": {n: list(bounds[n]) for n in names},
        "target": target_info,
        "loads_N": list(loads),
        "rows": rows,
        "residual_rms": float(np.sqrt(np.mean(residual**2))),
        "residual_max": float(np.abs(residual).max()),
        "sensitivity": {EPS0: float(np.mean(sens[:, 0])), B_OMEGA: float(np.mean(sens[:, 1]))},
        "jacobian_condition": cond,
        "at_bound": at_bound,
        "optimizer": {"status": int(sol.status), "message": sol.message, "nfev": int(sol.nfev),
                      "njev": int(sol.njev or 0)},
        "evaluations": len(model.history),
        "solves": model.solves,
        "history": model.history,
        "scan": [{"rubber.epsilon0": float(np.exp(x[0])), "sum_sq": s} for s, x in scanned],
        "mesh": {k: scene["mesh"][k] for k in ("n_fine", "n_radial", "n_axial")},
        "wall_time_s": time.perf_counter() - t0,
        "scene": scene,
    }
    report["notes"] = _notes(report)
    return report


def _notes(report):
    notes = []
    if report["residual_max"] > 0.01:
        if report["target"]["kind"] == "coefficient":
            notes.append("the target is not met at every load: with one flow-law parameter the computed F_R/F1 "
                         "keeps its own load dependence, and F_R has a maximum over ε0 (a target above it is "
                         "out of reach)")
        else:
            notes.append("the measured values are not met at every load (residual above 1 %)")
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


def _parse_bounds(text):
    parts = [parse_value(p) for p in text.split(":")]
    if len(parts) != 2 or not all(isinstance(p, (int, float)) and not isinstance(p, bool) and p > 0 for p in parts):
        raise SweepError(f"bounds {text!r}: expected LO:HI with 0 < LO < HI")
    return float(parts[0]), float(parts[1])


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(
        prog="skroll calibrate",
        description="Fit rubber.epsilon0 (and with --fit-b-over-omega rubber.b_over_omega) so that the "
                    "computed F_R/F1 over a load range matches a target coefficient or measured data.")
    parser.add_argument("scene", nargs="?", help="base scene TOML file (default: the paper's scene)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="override one field of the base scene (repeatable)")
    parser.add_argument("--loads", default=",".join(f"{v:g}" for v in DEFAULT_LOADS),
                        help="loads F1 of the fit, N (default 6000,8500,11500)")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--target", type=float, default=DEFAULT_TARGET,
                       help="target F_R/F1 (default 0.018, the paper's measured band 0.017-0.019)")
    group.add_argument("--measured", metavar="FILE.csv", help="CSV of measured (load_N, rolling_resistance_N)")
    parser.add_argument("--fit-b-over-omega", action="store_true", help="also fit rubber.b_over_omega")
    parser.add_argument("--bounds", default=None, metavar="LO:HI", help="range of epsilon0 (default 1e-4:1)")
    parser.add_argument("--bounds-b-over-omega", default=None, metavar="LO:HI",
                        help="range of b_over_omega (default 1e-3:10)")
    parser.add_argument("--scan", type=int, default=0, metavar="N",
                        help="first evaluate N log-spaced epsilon0 values over the bounds, start from the best")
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
        bounds = {}
        if args.bounds:
            bounds[EPS0] = _parse_bounds(args.bounds)
        if args.bounds_b_over_omega:
            bounds[B_OMEGA] = _parse_bounds(args.bounds_b_over_omega)
        loads = [float(parse_value(v)) for v in args.loads.split(",") if v.strip()]
        report = calibrate(base, loads=loads, target=args.target, measured=args.measured,
                           fit_b_over_omega=args.fit_b_over_omega, bounds=bounds, scan=args.scan, jobs=args.jobs,
                           work_dir=args.out, scheduler=args.scheduler, max_evaluations=args.max_evaluations,
                           progress=not args.quiet)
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
    what = (f"F_R/F1 = {t['coefficient']:g}" if t["kind"] == "coefficient" else f"measured F_R from {t['source']}")
    lines = [f"calibrated {fitted}",
             f"  target             {what}",
             f"  residual           rms {report['residual_rms']:.4f}, max {report['residual_max']:.4f} (ln F_R/F_R,target)",
             f"  sensitivity        d ln F_R/d ln eps0 = {report['sensitivity'][EPS0]:+.3f}, "
             f"d ln F_R/d ln(B/omega) = {report['sensitivity'][B_OMEGA]:+.3f}"
             + (f", Jacobian condition {report['jacobian_condition']:.3g}" if len(report["fitted"]) > 1 else ""),
             f"  cost               {report['evaluations']} evaluations, {report['solves']} rolling solves, "
             f"{report['wall_time_s']:.1f} s"]
    for r in report["rows"]:
        lines.append(f"  F1 = {r['load_N']:7.0f} N: F_R = {r['F_R_N']:8.3f} N, F_R/F1 = {r['coefficient']:.5f} "
                     f"(target F_R {r['target_F_R_N']:.3f} N, residual {r['log_residual']:+.4f})")
    for note in report["notes"]:
        lines.append(f"  note               {note}")
    return lines

"""``skroll calibrate``: fit rubber parameters to a rolling-resistance target.

Command line::

    skroll calibrate [SCENE.toml] [--set section.key=value ...] [--loads 6000,8500,11500]
                     [--band 0.017:0.019 | --target 0.018 | --measured FILE.csv]
                     [--fit epsilon0,viscous_shear_modulus] [--fit-b-over-omega]
                     [--bounds [NAME=]LO:HI ...] [--scan N] [--jobs N] [--out DIR] [--write FILE.toml]
                     [--tolerance T] [--write-anyway]

``--fit-b-over-omega`` is ``--fit ...,b_over_omega``.  Writes what
:func:`skroll.studies.calibrate.write_outputs` writes (the fitted scene ``DIR/calibrated.toml`` or
``--write``, ``DIR/calibration.json``, ``DIR/calibration.csv``; DIR, default ``calibrate``, also
caches the evaluations) and prints the report.  A fit that misses its target by more than the
tolerance writes ``"success": false`` and the reason in calibration.json and no fitted scene
(unless ``--write-anyway``).  Exit codes: 0 the target met, 1 an input file is missing, 2 bad input
or a failed evaluation, 3 the fit ran but did not meet its target, 4 an output cannot be written.
"""

import math
from pathlib import Path

from ..scene import parse_value
from ..studies.calibrate import (
    B_OMEGA,
    DEFAULT_BOUNDS,
    DEFAULT_LOADS,
    EPS0,
    TOLERANCE,
    calibrate,
    fit_names,
    write_outputs,
)
from ..studies.targets import CalibrationError, read_measured
from .common import add_scene_arguments, fail, guarded, held, not_regular, out_dir_value, read_scene

PROG = "skroll calibrate"
#: exit code of a fit that ran but did not meet its target
EXIT_MISSED = 3
DESCRIPTION = (
    "Fit flow-law parameters (default rubber.epsilon0) so that the computed F_R/F1 over a "
    "load range matches a target coefficient, a target band or measured data."
)
EPILOG = (
    "Exit codes: 0 the target met; 1 an input file is missing; 2 bad input or a failed evaluation; "
    "4 an output cannot be written; "
    f"3 the fit ran but did not meet its target (largest ln residual above --tolerance, default "
    f"{TOLERANCE['coefficient']:g} for --target and --measured, ln 1.01 = {TOLERANCE['band']:.4f} for a band): "
    'calibration.json then says "success": false and why, and no calibrated.toml is written unless --write-anyway.'
)


def add_arguments(parser):
    """The options of ``skroll calibrate``: scene, target, fit, then run and output."""
    parser.epilog = EPILOG
    add_scene_arguments(parser, base=True)
    _add_target_arguments(parser)
    _add_fit_arguments(parser)
    _add_run_arguments(parser)


def _add_target_arguments(parser):
    """--loads and the target: --target, --band or --measured (one of them)."""
    parser.add_argument(
        "--loads",
        default=",".join(f"{v:g}" for v in DEFAULT_LOADS),
        help="loads F1 of the fit, N (default 6000,8500,11500)",
    )
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--target", default=None, metavar="C", help="target F_R/F1, e.g. 0.018: fit the centre instead of a band"
    )
    group.add_argument(
        "--band",
        default=None,
        metavar="LO:HI",
        help="target band of F_R/F1, residual 0 inside (default 0.017:0.019, the measured band)",
    )
    group.add_argument("--measured", metavar="FILE.csv", help="CSV of measured (load_N, rolling_resistance_N)")


def _add_fit_arguments(parser):
    """What is fitted, in which ranges, how hard, and to which tolerance."""
    parser.add_argument(
        "--fit",
        default="epsilon0",
        metavar="NAME,...",
        help="rubber parameters to fit (default epsilon0); allowed: "
        + ", ".join(n.split(".")[1] for n in DEFAULT_BOUNDS),
    )
    parser.add_argument(
        "--fit-b-over-omega", action="store_true", help="also fit b_over_omega (= --fit ...,b_over_omega)"
    )
    parser.add_argument(
        "--bounds",
        action="append",
        default=[],
        metavar="[NAME=]LO:HI",
        help="search range of a fitted parameter (repeatable; no NAME: epsilon0, default 1e-4:1)",
    )
    parser.add_argument(
        "--bounds-b-over-omega",
        default=None,
        metavar="LO:HI",
        help="range of b_over_omega (default 1e-3:10; = --bounds b_over_omega=LO:HI)",
    )
    parser.add_argument(
        "--scan",
        type=int,
        default=0,
        metavar="N",
        help="first evaluate N log-spaced values of the first fitted parameter, start from the best",
    )
    parser.add_argument("--max-evaluations", default="20", metavar="N", help="optimiser evaluations (default 20)")
    parser.add_argument(
        "--tolerance",
        default=None,
        metavar="T",
        help="largest |ln residual| counted as meeting the target (default 0.05, about 5 %%, for --target and "
        "--measured; ln 1.01 for a band: inside it to 1 %%)",
    )


def _add_run_arguments(parser):
    """Where the evaluations run and where the outputs go."""
    parser.add_argument(
        "--write-anyway",
        action="store_true",
        help="write the fitted scene even if the fit missed its target (its first line says so)",
    )
    parser.add_argument(
        "--jobs",
        default=None,
        metavar="N",
        help="local worker processes (default: one per load, at least one per core)",
    )
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler (skroll[dask])")
    parser.add_argument(
        "--out", default="calibrate", type=out_dir_value, help="output and cache directory (default: calibrate)"
    )
    parser.add_argument(
        "--write", default=None, metavar="FILE.toml", help="fitted scene file (default: OUT/calibrated.toml)"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")


def _number(text):
    """A finite real number from text, or None."""
    try:
        value = parse_value(text.strip())
    except ValueError:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


def _parse_range(text, what):
    """``"LO:HI"`` -> (lo, hi), both numbers > 0; what names the option in the error."""
    parts = [_number(p) for p in text.split(":")]
    if len(parts) != 2 or not all(p is not None and p > 0 for p in parts) or not parts[0] < parts[1]:
        raise CalibrationError(f"{what} {text!r}: expected LO:HI with 0 < LO < HI")
    return parts[0], parts[1]


def _parse_bounds(specs):
    """--bounds values: ``NAME=LO:HI`` (short or full rubber.* name) or a bare ``LO:HI`` for ε0."""
    bounds = {}
    for spec in specs:
        name, sep, text = spec.rpartition("=")
        try:
            full = fit_names([name])[0] if sep else EPS0
        except CalibrationError as err:
            raise CalibrationError(f"--bounds {spec}: {err}") from None
        bounds[full] = _parse_range(text, f"--bounds {full}")
    return bounds


def _parse_loads(text):
    values = [_number(v) for v in text.split(",") if v.strip()]
    if not values or any(v is None for v in values):
        raise CalibrationError(f"--loads {text}: must be comma-separated numbers in N")
    if not all(v > 0 for v in values):
        raise CalibrationError(f"--loads {text}: every load must be > 0 N")
    return values


def _parse_count(text, option, least):
    """An integer option (given as text) >= least, or a CalibrationError naming the option."""
    value = _number(str(text)) if text is not None else None
    if value is None or value != int(value) or value < least:
        raise CalibrationError(f"{option} {text}: must be an integer >= {least}")
    return int(value)


def _parse_positive(text, option, what):
    value = _number(text)
    if value is None or not value > 0:
        raise CalibrationError(f"{option} {text}: must be {what} > 0")
    return value


def _check_measured(path):
    """--measured read once here to name the option in its errors (calibrate reads it again): a
    missing file is an OSError (exit 1, as a missing scene file), a FIFO, device or directory and a
    file that cannot be read or parsed a CalibrationError (exit 2)."""
    kind = not_regular(path)
    if kind is not None:
        raise CalibrationError(f"--measured {path}: is {kind}, not a regular file (a CSV file)")
    try:
        read_measured(path)
    except CalibrationError as err:
        raise CalibrationError(f"--measured {err}") from None
    except FileNotFoundError as err:
        raise FileNotFoundError(f"--measured {path}: cannot read it ({err.strerror or err})") from None
    except OSError as err:
        raise CalibrationError(f"--measured {path}: cannot read it ({err.strerror or err})") from None


def _options(args):
    """The calibrate() keyword arguments of the command line, each bad option named in its error."""
    bounds = _parse_bounds(args.bounds)
    if args.bounds_b_over_omega:
        bounds[B_OMEGA] = _parse_range(args.bounds_b_over_omega, "--bounds-b-over-omega")
    try:
        fit_names(args.fit, args.fit_b_over_omega)
    except CalibrationError as err:
        raise CalibrationError(f"--fit {args.fit}: {err}") from None
    if args.measured is not None:
        _check_measured(args.measured)
    return {
        "loads": _parse_loads(args.loads),
        "target": _parse_positive(args.target, "--target", "a coefficient F_R/F1") if args.target else None,
        "measured": args.measured,
        "band": _parse_range(args.band, "--band") if args.band else None,
        "fit": args.fit,
        "fit_b_over_omega": args.fit_b_over_omega,
        "bounds": bounds,
        "scan": _parse_count(args.scan, "--scan", 0),
        "jobs": _parse_count(args.jobs, "--jobs", 1) if args.jobs is not None else None,
        "max_evaluations": _parse_count(args.max_evaluations, "--max-evaluations", 1),
        "tolerance": _parse_positive(args.tolerance, "--tolerance", "a ln residual")
        if args.tolerance is not None
        else None,
    }


def run(args, parser):
    """Fit, write the outputs, print the report; return the exit code (3: the target was missed)."""
    return guarded(PROG, lambda: _calibrate(args), (CalibrationError, ValueError))


def _calibrate(args):
    options = _options(args)  # every option checked before the scene and any solve
    base = read_scene(args.scene, args.overrides)
    # the outputs of an earlier fit removed before this one solves (the cache DIR/evaluations is kept)
    outputs = ["calibration.json", "calibration.csv"] + (["calibrated.toml"] if args.write is None else [])
    return held(PROG, args.out, outputs, "calibrate", lambda out: _fit(args, options, base))


def _fit(args, options, base):
    report = calibrate(base, work_dir=args.out, scheduler=args.scheduler, progress=not args.quiet, **options)
    path = write_outputs(report, args.out, args.write, write_scene=report["success"] or args.write_anyway)
    print("\n".join(summary_lines(report)))
    json_path = Path(args.out) / "calibration.json"
    if path is not None:
        print(f"  written            {path} (skroll roll {path}), {json_path}")
    else:
        print(f"  written            {json_path} (no fitted scene: the target was missed; --write-anyway writes it)")
    if not report["success"]:
        return fail(PROG, f"the calibration did not meet its target: {report['failure']}", EXIT_MISSED)
    return 0


def summary_lines(report):
    """The printed report of :func:`skroll.studies.calibrate.calibrate` (forces in N, residuals in ln)."""
    fitted = ", ".join(f"{k} = {v:.5g} (start {report['initial'][k]:.4g})" for k, v in report["fitted"].items())
    t = report["target"]
    what = {
        "coefficient": lambda: f"F_R/F1 = {t['coefficient']:g}",
        "band": lambda: f"F_R/F1 in {t['band'][0]:g}-{t['band'][1]:g} (residual: ln distance outside)",
        "measured": lambda: f"measured F_R from {t['source']}",
    }[t["kind"]]()
    sens = ", ".join(f"d ln F_R/d ln {k.split('.')[1]} = {v:+.3f}" for k, v in report["sensitivity"].items())
    verdict = (
        f"met (largest ln residual {report['residual_max']:.4f} <= tolerance {report['tolerance']:.4g})"
        if report["success"]
        else f"MISSED: {report['failure']}"
    )
    lines = [
        f"calibrated {fitted}",
        f"  target             {what}",
        f"  result             {verdict}",
        f"  residual           rms {report['residual_rms']:.4f}, max {report['residual_max']:.4f} (ln)",
        f"  sensitivity        {sens}"
        + (f"; Jacobian condition {report['jacobian_condition']:.3g}" if len(report["fitted"]) > 1 else ""),
        f"  cost               {report['evaluations']} evaluations, {report['solves']} rolling solves, "
        f"{report['wall_time_s']:.1f} s",
    ]
    label = "band centre F_R" if t["kind"] == "band" else "target F_R"
    for r in report["rows"]:
        lines.append(
            f"  F1 = {r['load_N']:7.0f} N: F_R = {r['F_R_N']:8.3f} N, F_R/F1 = {r['coefficient']:.5f} "
            f"({label} {r['target_F_R_N']:.3f} N, residual {r['log_residual']:+.4f})"
        )
    for note in report["notes"]:
        lines.append(f"  note               {note}")
    return lines

"""``skroll calibrate``: fit rubber parameters to a rolling-resistance target.

Command line::

    skroll calibrate [SCENE.toml] [--set section.key=value ...] [--loads 6000,8500,11500]
                     [--band 0.017:0.019 | --target 0.018 | --measured FILE.csv]
                     [--fit epsilon0,viscous_shear_modulus] [--fit-b-over-omega]
                     [--bounds [NAME=]LO:HI ...] [--scan N] [--jobs N] [--out DIR] [--write FILE.toml]

``--fit-b-over-omega`` is ``--fit ...,b_over_omega``.  Writes what
:func:`skroll.calibrate.write_outputs` writes (the fitted scene ``DIR/calibrated.toml`` or
``--write``, ``DIR/calibration.json``, ``DIR/calibration.csv``; DIR, default ``calibrate``, also
caches the evaluations) and prints the report.  Exit codes: 0 done, 1 a file error, 2 bad input
or a failed evaluation.
"""

from pathlib import Path

from ..calibrate import B_OMEGA, DEFAULT_BOUNDS, DEFAULT_LOADS, EPS0, calibrate, fit_names, write_outputs
from ..scene import load_scene, parse_value
from ..targets import CalibrationError
from .common import add_scene_arguments, guarded

PROG = "skroll calibrate"
DESCRIPTION = (
    "Fit flow-law parameters (default rubber.epsilon0) so that the computed F_R/F1 over a "
    "load range matches a target coefficient, a target band or measured data."
)


def add_arguments(parser):
    add_scene_arguments(parser, base=True)
    parser.add_argument(
        "--loads",
        default=",".join(f"{v:g}" for v in DEFAULT_LOADS),
        help="loads F1 of the fit, N (default 6000,8500,11500)",
    )
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--target", type=float, default=None, help="target F_R/F1, e.g. 0.018: fit the centre instead of a band"
    )
    group.add_argument(
        "--band",
        default=None,
        metavar="LO:HI",
        help="target band of F_R/F1, residual 0 inside (default 0.017:0.019, the measured band)",
    )
    group.add_argument("--measured", metavar="FILE.csv", help="CSV of measured (load_N, rolling_resistance_N)")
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
    parser.add_argument("--max-evaluations", type=int, default=20, help="optimiser evaluations (default 20)")
    parser.add_argument("--jobs", type=int, default=None, help="local worker processes (default: all cores)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler (skroll[dask])")
    parser.add_argument("--out", default="calibrate", help="output and cache directory (default: calibrate)")
    parser.add_argument(
        "--write", default=None, metavar="FILE.toml", help="fitted scene file (default: OUT/calibrated.toml)"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")


def _parse_range(text, what):
    """``"LO:HI"`` -> (lo, hi), both numbers > 0; what names the option in the error."""
    parts = [parse_value(p) for p in text.split(":")]
    if len(parts) != 2 or not all(isinstance(p, (int, float)) and not isinstance(p, bool) and p > 0 for p in parts):
        raise CalibrationError(f"{what} {text!r}: expected LO:HI with 0 < LO < HI")
    return float(parts[0]), float(parts[1])


def _parse_bounds(specs):
    """--bounds values: ``NAME=LO:HI`` (short or full rubber.* name) or a bare ``LO:HI`` for ε0."""
    bounds = {}
    for spec in specs:
        name, sep, text = spec.rpartition("=")
        full = fit_names([name])[0] if sep else EPS0
        bounds[full] = _parse_range(text, f"--bounds {full}")
    return bounds


def run(args, parser):
    """Fit, write the outputs, print the report; return the exit code."""
    return guarded(PROG, lambda: _calibrate(args), (CalibrationError, ValueError))


def _calibrate(args):
    base = load_scene(args.scene, args.overrides)
    bounds = _parse_bounds(args.bounds)
    if args.bounds_b_over_omega:
        bounds[B_OMEGA] = _parse_range(args.bounds_b_over_omega, "--bounds-b-over-omega")
    loads = [float(parse_value(v)) for v in args.loads.split(",") if v.strip()]
    band = _parse_range(args.band, "--band") if args.band else None
    report = calibrate(
        base,
        loads=loads,
        target=args.target,
        measured=args.measured,
        band=band,
        fit=args.fit,
        fit_b_over_omega=args.fit_b_over_omega,
        bounds=bounds,
        scan=args.scan,
        jobs=args.jobs,
        work_dir=args.out,
        scheduler=args.scheduler,
        max_evaluations=args.max_evaluations,
        progress=not args.quiet,
    )
    path = write_outputs(report, args.out, args.write)
    print("\n".join(summary_lines(report)))
    print(f"  written            {path} (skroll roll {path}), {Path(args.out) / 'calibration.json'}")
    return 0


def summary_lines(report):
    """The printed report of :func:`skroll.calibrate.calibrate` (forces in N, residuals in ln)."""
    fitted = ", ".join(f"{k} = {v:.5g} (start {report['initial'][k]:.4g})" for k, v in report["fitted"].items())
    t = report["target"]
    what = {
        "coefficient": lambda: f"F_R/F1 = {t['coefficient']:g}",
        "band": lambda: f"F_R/F1 in {t['band'][0]:g}-{t['band'][1]:g} (residual: ln distance outside)",
        "measured": lambda: f"measured F_R from {t['source']}",
    }[t["kind"]]()
    sens = ", ".join(f"d ln F_R/d ln {k.split('.')[1]} = {v:+.3f}" for k, v in report["sensitivity"].items())
    lines = [
        f"calibrated {fitted}",
        f"  target             {what}",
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

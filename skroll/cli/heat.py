"""``skroll heat [SCENE.toml] [--set section.key=value ...] [--transient --minutes M] [--out DIR]``.

The coupled thermal steady state of a rolling tire (or, with ``--transient``, its warm-up from
ambient over M minutes): rolling solve → revolution-averaged heat source → conduction on the
section → shift factor a_T(T) into the rubber → rolling solve, until the temperature settles
(docs/model.md §10).  Writes ``DIR/results.json`` (the hot rolling result with a ``thermal``
object), ``DIR/fields.vtu``, ``DIR/thermal.vtu`` and, for ``--transient``, ``DIR/warmup.csv``, each
atomically.  Exit codes as ``skroll roll``: 0 done, 1 a solve or the coupling failed, 2 bad input,
4 output, 6 the hot rolling result failed its quality checks, 7 too large.
"""

from ..output import RESULT_FILES, OutputError
from .common import (
    EXIT_OK,
    EXIT_UNTRUSTED,
    EXIT_USAGE,
    EXIT_WRITE,
    add_scene_arguments,
    fail,
    held,
    out_dir_value,
    read_scene,
    solved,
)
from .solve import _log_to_stderr

PROG = "skroll heat"
DESCRIPTION = (
    "Self-heating of the rolling tire: the steady temperature of the cross-section with the rubber's "
    "flow coefficient shifted by a_T(T), or (--transient) the warm-up curve; scene section [thermal]."
)
#: the files of a heating run in DIR (removed before it solves)
OUTPUTS = (*RESULT_FILES, "thermal.vtu", "warmup.csv")


def add_arguments(parser):
    add_scene_arguments(parser)
    parser.add_argument("--transient", action="store_true", help="the warm-up from ambient instead of the steady state")
    parser.add_argument("--minutes", type=float, default=30.0, help="duration of the warm-up (default 30)")
    parser.add_argument("--out", default="out", type=out_dir_value, help="output directory (default: out)")
    parser.add_argument("--quiet", action="store_true", help="only warnings and the summary")
    parser.add_argument("--force", action="store_true", help="solve a mesh the size guard refuses")
    parser.add_argument("--accept-untrusted", action="store_true", help="exit 0 for an untrusted hot result")


def run(args, parser):
    """Solve and write the heating of the parsed arguments under the output policy
    (:func:`skroll.cli.common.held`); print its summary; return the exit code."""
    if args.transient and not args.minutes > 0:
        return fail(PROG, f"--minutes {args.minutes:g}: must be > 0", EXIT_USAGE)
    return held(PROG, args.out, OUTPUTS, "heat", lambda out: _heat(args, out))


def _heat(args, out):
    from ..thermal.heating import steady_heating, warm_up, write_heating

    with _log_to_stderr(args.quiet):

        def solve():
            scene = read_scene(args.scene, args.overrides)
            if args.transient:
                return warm_up(scene, args.minutes, force=args.force)
            return steady_heating(scene, force=args.force)

        heating, code = solved(PROG, solve)
    if code is not None:
        return code
    try:
        write_heating(heating, out)
    except OutputError as err:
        return fail(PROG, err, EXIT_WRITE)
    print("\n".join(summary_lines(heating)))
    files = ["results.json", "fields.vtu", "thermal.vtu"] + (["warmup.csv"] if heating.curve else [])
    print(f"  written            {', '.join(str(out / f) for f in files)}")
    trusted = heating.result.summary["quality"]["trusted"]
    return EXIT_OK if trusted or args.accept_untrusted else EXIT_UNTRUSTED


def summary_lines(heating):
    """The printed summary of a heating run (units in the lines)."""
    t = heating.thermal
    what = f"warm-up over {t['minutes']:g} min" if heating.curve else "steady state"
    h = t["film_coefficients_W_m2K"]
    rim = f"{h['rim']:.3g}" if h["rim"] is not None else "fixed T"
    lines = [
        f"heat {what}: {t['coupling_iterations']} "
        + ("rolling solves" if heating.curve else "coupling iterations")
        + f", {t['wall_time_s']:.1f} s",
        f"  peak temperature   {t['peak_temperature_C']:.2f} degC at r = {t['peak_r_mm']:.1f} mm, "
        f"x3 = {t['peak_x3_mm']:.1f} mm; mean {t['mean_temperature_C']:.2f} degC "
        f"(ambient {t['ambient_temperature_C']:g})",
        f"  rolling resistance cold {t['rolling_resistance_cold_N']:.5g} N, hot {t['rolling_resistance_hot_N']:.5g} N "
        f"(F_R/F1 = {t['coefficient_hot']:.5f})",
        f"  heat               P = {t['power_W']:.5g} W; out "
        + ", ".join(f"{k} {v:.4g}" for k, v in t["heat_out_W"].items())
        + (
            f" W, storing {t['storage_rate_W']:.4g} W"
            if heating.curve
            else f" W (balance {t['heat_balance_error']:.1e})"
        ),
        f"  film coefficients  tread {h['tread']:.3g}, side {h['side']:.3g}, rim {rim} W/(m2 K)",
    ]
    if heating.curve:
        lines.append(f"  stored heat        {t['stored_heat_J'] / 1e3:.4g} kJ")
    q = heating.result.summary["quality"]
    lines.append(f"  quality (hot)      {'trusted' if q['trusted'] else 'NOT TRUSTED'}")
    lines += [f"  UNTRUSTED          {reason}" for reason in q["reasons"]]
    return lines

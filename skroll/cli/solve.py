"""``skroll static|roll [SCENE.toml] [--set section.key=value ...] [--out DIR] [--quiet]``: one solve.

Checks DIR first (created, writable, the results of an earlier run removed), then solves, writes
``DIR/results.json`` and ``DIR/fields.vtu`` (each atomically) and prints a summary.  Exit codes: 0
converged, 3 written but not converged, 2 bad scene or out of the model's scope, 1 missing file or
failed solve, 4 DIR or a file in it cannot be written, 6 converged but not trusted, 7 the mesh is too
large for this machine (the rest: :mod:`skroll.cli`).
"""

import argparse
import contextlib
import logging

from ..output import RESULT_FILES, OutputError, write_results
from ..scene import SceneError
from .common import (
    EXIT_NOT_CONVERGED,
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

PROG = "skroll"


def add_arguments(parser):
    add_scene_arguments(parser)
    parser.add_argument("--out", default="out", type=out_dir_value, help="output directory (default: out)")
    parser.add_argument("--quiet", action="store_true", help="only warnings and the summary")
    parser.add_argument(
        "--force", action="store_true", help="solve a mesh the size guard refuses as too large for this machine"
    )
    parser.add_argument(
        "--accuracy",
        type=accuracy_value,
        default=None,
        metavar="TARGET",
        help="roll: estimated relative error of F_R wanted, e.g. 1%% or 0.01: a ladder of meshes with an error "
        "estimate instead of one solve (sets accuracy.target; docs/numerics.md#accuracy-on-request)",
    )
    parser.add_argument(
        "--accept-untrusted", action="store_true", help="exit 0 for a converged result that failed its quality checks"
    )


def accuracy_value(text):
    """``--accuracy``: "1%" or "0.01" as a fraction in (0, 1)."""
    raw = text.strip()
    try:
        value = float(raw[:-1]) / 100.0 if raw.endswith("%") else float(raw)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a relative error such as 1% or 0.01") from None
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"{text!r}: must be between 0 and 100 %")
    return value


@contextlib.contextmanager
def _log_to_stderr(quiet):
    """The solvers' "skroll" log lines on stderr for the duration (warnings only if quiet)."""
    logger = logging.getLogger("skroll")
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("%(message)s"))
    level = logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.WARNING if quiet else logging.INFO)
    try:
        yield
    finally:
        logger.removeHandler(handler)  # a second main() in this process must not print twice
        logger.setLevel(level)


def _solve(mode, scene, force):
    if mode == "roll" and scene["accuracy"]["target"] > 0:
        from ..studies.accuracy import solve_accurate

        return solve_accurate(scene, force=force)
    if mode == "static":
        from ..static import solve_static

        return solve_static(scene, force=force)
    from ..rolling import solve_rolling

    return solve_rolling(scene, force=force)


def run(args, parser):
    """Solve args.command ("static" or "roll") on the scene; write and print the results; the exit code.

    Under the output policy (:func:`skroll.cli.common.held`): --out checked and locked, the results
    of an earlier run removed before the solve (none beside a failure)."""
    return held(PROG, args.out, RESULT_FILES, args.command, lambda out: _run(args, out))


def _run(args, out):
    with _log_to_stderr(args.quiet):
        overrides = list(args.overrides)
        if args.accuracy is not None:
            if args.command != "roll":
                return fail(PROG, SceneError("--accuracy: only for skroll roll"), EXIT_USAGE)
            overrides.append(f"accuracy.target={args.accuracy!r}")
        result, code = solved(PROG, lambda: _solve(args.command, read_scene(args.scene, overrides), args.force))
    if code is not None:
        return code
    try:
        write_results(result, out)
    except OutputError as err:
        return fail(PROG, err, EXIT_WRITE)
    print("\n".join(summary_lines(result)))
    print(f"  written            {out / 'results.json'}, {out / 'fields.vtu'}")
    if not result.summary["converged"]:
        return EXIT_NOT_CONVERGED
    return EXIT_OK if result.summary["quality"]["trusted"] or args.accept_untrusted else EXIT_UNTRUSTED


def summary_lines(result):
    """The printed summary of a static or rolling result (units in the lines)."""
    s = result.summary
    c = s["contact"]
    m = s["mesh"]
    lines = [
        f"{s['mode']} solve {'converged' if s['converged'] else 'NOT CONVERGED'}: "
        f"{m['elements']} elements, {m['dofs']} dofs",
        f"  load F1            {s['load_N']:.6g} N",
        f"  approach u0        {s['approach_mm']:.5g} mm",
        f"  contact length     {c['length_mm']:.4g} mm, width {c['width_mm']:.4g} mm, area {c['area_mm2']:.5g} mm2",
        f"  peak pressure      {c['peak_pressure_MPa']:.4g} MPa at x2 = {c['peak_pressure_x2_mm']:.3g} mm",
        f"  solver             {s['solver']['iterations']} iterations, {s['solver']['linear_solves']} linear solves, "
        f"{s['solver']['wall_time_s']:.2f} s, {s['solver']['peak_memory_mb']:.0f} MB peak",
    ]
    if "rolling" in s:
        r = s["rolling"]
        lines += [
            f"  rolling resistance {r['rolling_resistance_N']:.5g} N (dissipation), "
            f"{r['rolling_resistance_drum_N']:.5g} N (drum torque), F_R/F1 = {r['coefficient']:.5f}",
            f"  energy balance     {100 * r['energy_balance_error']:.2f} % residual, "
            f"stored energy out {r['energy_out_N']:.3g} N",
            f"  slip               {r['slip_mm_per_rad']:.4g} mm/rad, omega {r['omega_rad_s']:.4g} rad/s, "
            f"power {r['dissipated_power_W']:.4g} W ({r['integrator']})",
        ]
        if "error_estimate" in s:
            from ..studies.accuracy import estimate_line

            e = s["error_estimate"]
            mesh = " x ".join(map(str, e["rungs"][-1]))
            lines.append(f"  {estimate_line(s)}: mesh {mesh} ({len(e['rungs'])} rungs), sector {e['sector']['chosen']}")
        if c.get("active_set_frozen"):
            lines.append(
                f"  WARNING            the contact set cycled and its flipping points were pinned: "
                f"{c['inconsistent_points']} points on the wrong side, "
                f"pressure error up to {c['inconsistent_pressure_MPa']:.3g} MPa there"
            )
    q = s["quality"]
    lines.append(f"  quality            {'trusted' if q['trusted'] else 'NOT TRUSTED'} ({len(q['checks'])} checks)")
    lines += [f"  UNTRUSTED          {reason}" for reason in q["reasons"]]
    return lines

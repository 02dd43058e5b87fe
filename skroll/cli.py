"""Command line: ``skroll static [SCENE.toml] [--set section.key=value ...] [--out DIR]``."""

import argparse
import logging
import sys

from .scene import SceneError, load_scene

log = logging.getLogger("skroll")


def _static(scene):
    from .static import solve_static

    return solve_static(scene)


def _roll(scene):
    from .rolling import solve_rolling

    return solve_rolling(scene)


COMMANDS = {
    "static": (_static, "static footprint of the immovable tire pressed on the drum"),
    "roll": (_roll, "free steady rolling on the drum: contact, rolling resistance, heat source"),
}


def _summary_lines(result):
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
        if c.get("active_set_frozen"):
            lines.append(f"  WARNING            the contact set cycled and was frozen: {c['inconsistent_points']} points "
                         f"on the wrong side, pressure error up to {c['inconsistent_pressure_MPa']:.3g} MPa there")
        if r["rk4_stability_exceeded"]:
            lines.append("  WARNING            rk4 steps exceeded their stability limit: the result may be wrong")
    return lines


# Commands whose arguments are not a single scene live in their own modules.
MODULE_COMMANDS = {"sweep": "skroll.sweep", "calibrate": "skroll.calibrate"}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] in MODULE_COMMANDS:
        import importlib

        return importlib.import_module(MODULE_COMMANDS[argv[0]]).main(argv[1:])
    parser = argparse.ArgumentParser(prog="skroll", description="Steady rolling contact of solid-rubber tires.")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (_, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text)
        p.add_argument("scene", nargs="?", help="scene TOML file (default: the paper's scene)")
        p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                       help="override one scene field (repeatable), e.g. --set drum.radius=inf")
        p.add_argument("--out", default="out", help="output directory (default: out)")
        p.add_argument("--quiet", action="store_true", help="only warnings and the summary")
    args = parser.parse_args(argv)
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("%(message)s"))
    log.addHandler(handler)
    log.setLevel(logging.WARNING if args.quiet else logging.INFO)
    try:
        scene = load_scene(args.scene, args.overrides)
        result = COMMANDS[args.command][0](scene)
    except SceneError as err:
        print(f"skroll: error: {err}", file=sys.stderr)
        return 2
    except (FileNotFoundError, RuntimeError) as err:
        print(f"skroll: error: {err}", file=sys.stderr)
        for h in getattr(err, "history", [])[-5:]:
            print(f"  iteration {h['iteration']}: displacement change {h['displacement_change']:.2e}, "
                  f"|F1 - target| {abs(h['load_error_N']):.2e} N, |M_t| {abs(h['axle_torque_Nmm']):.2e} Nmm",
                  file=sys.stderr)
        return 1
    from .results import write_results

    out = write_results(result, args.out)
    print("\n".join(_summary_lines(result)))
    print(f"  written            {out / 'results.json'}, {out / 'fields.vtu'}")
    return 0 if result.summary["converged"] else 3


if __name__ == "__main__":
    sys.exit(main())

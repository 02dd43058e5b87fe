"""Mesh ladder of the static footprint (paper's tire, 11.5 kN, flat plate, relaxed modulus).

Prints a Markdown table: mesh, dofs, u0, peak pressure, contact length, wall time, peak memory,
and the deviation of u0 from the finest mesh.  Each rung runs in its own process so the memory
figure is that rung's.

    python benchmarks/static_ladder.py [--set section.key=value ...] [--rungs 4]
"""

import argparse
import json
import subprocess
import sys

RUNGS = [(24, 4, 3), (36, 6, 4), (48, 8, 6), (72, 12, 9), (96, 16, 12)]  # (n_fine, n_radial, n_axial)


def run_rung(n_fine, n_radial, n_axial, extra):
    code = (
        "import json, sys\n"
        "from skroll.scene import load_scene\n"
        "from skroll.static import solve_static\n"
        "r = solve_static(load_scene(overrides=sys.argv[1:]))\n"
        "print(json.dumps({k: r[k] for k in ('mesh', 'approach_mm', 'contact', 'solver', 'converged')}))\n"
    )
    overrides = [
        "drum.radius=inf",
        f"mesh.n_fine={n_fine}",
        f"mesh.n_radial={n_radial}",
        f"mesh.n_axial={n_axial}",
        *extra,
    ]
    out = subprocess.run([sys.executable, "-c", code, *overrides], check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--set", dest="extra", action="append", default=[])
    parser.add_argument("--rungs", type=int, default=len(RUNGS))
    args = parser.parse_args()
    rows = [(rung, run_rung(*rung, args.extra)) for rung in RUNGS[: args.rungs]]
    finest = rows[-1][1]["approach_mm"]
    print(f"static ladder, overrides: {['drum.radius=inf', *args.extra]}\n")
    print(
        "| n_fine × n_radial × n_axial | elements | dofs | u0 (mm) | u0 − finest | peak p (MPa) | length (mm) "
        "| active-set its | wall (s) | peak mem (MB) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for (nf, nr, na), r in rows:
        c, s = r["contact"], r["solver"]
        print(
            f"| {nf} × {nr} × {na} | {r['mesh']['elements']} | {r['mesh']['dofs']} | {r['approach_mm']:.4f} "
            f"| {100 * (r['approach_mm'] / finest - 1):+.2f} % | {c['peak_pressure_MPa']:.4f} "
            f"| {c['length_mm']:.2f} | {s['iterations']} | {s['wall_time_s']:.2f} | {s['peak_memory_mb']:.0f} |"
        )


if __name__ == "__main__":
    main()

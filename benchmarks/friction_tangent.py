"""Which linearization of the Coulomb march the friction stage converges with, case by case.

    python benchmarks/friction_tangent.py [--write]

For each case and each linearization of ``traction.FRICTION_TANGENTS`` ("initial": kt everywhere, q lagged;
"consistent": the local tangent of the return mapping with the upstream coupling of the sticking
points; "secant": kt μ p_n/|p*| at the sliding points with the same coupling) one rolling solve
on the default mesh: converged or not, outer iterations, F_R, F2, F3, sliding fraction, the
Coulomb residual, whether the stick/slip partition was frozen, and the wall time.  Writes
benchmarks/results/friction_tangent.md with --write.
"""

import argparse
import logging
import time
from pathlib import Path

from skroll.numerics import traction
from skroll.rolling import RollingNotConverged, solve_rolling
from skroll.scene import load_scene

CASES = {
    "free, mu = 1.0": ["contact.friction_coefficient=1.0"],
    "free, mu = 0.3": ["contact.friction_coefficient=0.3"],
    "free, mu = 0.1": ["contact.friction_coefficient=0.1"],
    "slip ratio 0.03, mu = 1.0": [
        "contact.friction_coefficient=1.0",
        'operation.drive="slip_ratio"',
        "operation.slip_ratio=0.03",
    ],
    "slip ratio -0.03, mu = 1.0": [
        "contact.friction_coefficient=1.0",
        'operation.drive="slip_ratio"',
        "operation.slip_ratio=-0.03",
    ],
    "slip angle 2 deg, mu = 1.0": [
        "contact.friction_coefficient=1.0",
        "operation.slip_angle=2",
        "mesh.half_model=false",
    ],
}
TANGENTS = ("initial", "consistent", "secant")


def run(overrides, tangent):
    traction.FRICTION_TANGENTS = (tangent,)
    scene = load_scene(overrides=overrides)
    t = time.perf_counter()
    try:
        r = solve_rolling(scene)
    except RollingNotConverged as err:
        return {"converged": False, "seconds": time.perf_counter() - t, "reason": str(err)[:90]}
    tr, ro = r["traction"], r["rolling"]
    return {
        "converged": True,
        "seconds": time.perf_counter() - t,
        "iterations": r["solver"]["iterations"],
        "F_R": ro["rolling_resistance_N"],
        "F2": tr["longitudinal_force_N"],
        "F3": tr["lateral_force_N"],
        "sliding": tr["sliding_fraction"],
        "residual": tr.get("coulomb_residual", float("nan")),
        "frozen": tr.get("slip_partition_frozen", False),
        "violation": tr.get("coulomb_violation", float("nan")),
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--tangents", nargs="*", default=list(TANGENTS))
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    lines = [
        "# Friction stage: convergence by linearization",
        "",
        "`python benchmarks/friction_tangent.py --write` (default mesh 48 × 8 × 6, paper's scene, 2 shared cores)",
        "",
        "| case | tangent | converged | iterations | F_R (N) | F2 (N) | F3 (N) | sliding | Coulomb residual "
        "| frozen (violation) | time (s) |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---|---:|",
    ]
    for name in args.cases:
        for tangent in args.tangents:
            r = run(CASES[name], tangent)
            if r["converged"]:
                row = (
                    f"| {name} | {tangent} | yes | {r['iterations']} | {r['F_R']:.3f} | {r['F2']:.1f} | "
                    f"{r['F3']:.1f} | {r['sliding']:.3f} | {r['residual']:.1e} | {r['frozen']} "
                    f"({r['violation']:.1e}) | {r['seconds']:.1f} |"
                )
            else:
                row = f"| {name} | {tangent} | **no** | | | | | | | | {r['seconds']:.1f} |"
            print(row, flush=True)
            lines.append(row)
    if args.write:
        Path(__file__).parent.joinpath("results", "friction_tangent.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

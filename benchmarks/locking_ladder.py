"""Volumetric locking of the fully integrated trilinear hex, measured against a converged reference.

The static footprint (paper's tire, 11.5 kN, flat plate, relaxed modulus, half model) on a mesh ladder,
once with mean-dilatation B̄ (the default) and once with full 2×2×2 integration (the paper's element).
The reference u0,∞ is the finest B̄ rung, checked against the Richardson extrapolation of the three
finest full-integration rungs (two element formulations converging to one value); each rung's error is
taken against it, and the observed order of the full integration's error between neighbouring rungs
(mesh size h ∝ 1/n_fine, every direction refined together).  Writes
benchmarks/results/locking_ladder.md and .json.

    python benchmarks/locking_ladder.py [--rungs 5]
"""

import argparse
import math
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

from static_ladder import RUNGS, run_rung  # noqa: E402

from skroll.output import write_json, write_text_atomic  # noqa: E402
from skroll.studies.accuracy import richardson  # noqa: E402

COMMAND = "python benchmarks/locking_ladder.py"


def solve_ladder(rungs):
    """(one row per rung, u0 per formulation): the static footprint with B̄ and with full integration."""
    rows, u = [], {"bbar": [], "full": []}
    for rung in rungs:
        row = {"mesh": "×".join(map(str, rung))}
        for vol in ("bbar", "full"):
            r = run_rung(*rung, [f"mesh.volumetric={vol}"])
            row[vol] = {"u0_mm": r["approach_mm"], "dofs": r["mesh"]["dofs"], "wall_s": r["solver"]["wall_time_s"]}
            u[vol].append(r["approach_mm"])
            print(f"{row['mesh']} {vol}: u0 = {r['approach_mm']:.5f} mm", flush=True)
        rows.append(row)
    return rows, u


def errors_against_reference(rungs, u):
    """The reference u0,∞ (finest B̄ rung), both Richardson checks and each rung's error against it."""
    h = [1.0 / r[0] for r in rungs]
    ref = u["bbar"][-1]
    order_b, ext_b = richardson(h[-3:], u["bbar"][-3:])
    order_f, ext_f = richardson(h[-3:], u["full"][-3:])
    errors = [abs(f / ref - 1) for f in u["full"]]
    pairwise = [math.log(errors[k] / errors[k + 1]) / math.log(h[k] / h[k + 1]) for k in range(len(errors) - 1)]
    return dict(
        reference_u0_mm=ref,
        bbar_richardson_order=order_b,
        bbar_extrapolated_u0_mm=ext_b,
        full_order_richardson=order_f,
        full_extrapolated_u0_mm=ext_f,
        full_error_vs_reference=errors,
        full_pairwise_order=pairwise,
        bbar_error_vs_reference=[abs(b / ref - 1) for b in u["bbar"]],
    )


def report_lines(data):
    ref, pairwise = data["reference_u0_mm"], data["full_pairwise_order"]
    order_b, order_f, ext_f = (
        data["bbar_richardson_order"],
        data["full_order_richardson"],
        data["full_extrapolated_u0_mm"],
    )
    lines = [
        "# Volumetric locking of full integration, against a converged reference",
        "",
        f"`{COMMAND}` ({data['wall_time_s']:.0f} s, {data['cpus']} cores). Static footprint, paper's tire, "
        "11.5 kN, flat plate, half model. Reference u0,∞ = "
        f"{ref:.5f} mm, the finest B̄ rung"
        + (
            f"; the Richardson extrapolation of the three finest full-integration rungs (order {order_f:.2f}) "
            f"is {ext_f:.5f} mm, {100 * (ext_f / ref - 1):+.3f} % from it"
            if order_f
            else ""
        )
        + (
            f". (B̄'s own three finest rungs change by under 0.1 %, too little for a Richardson order: "
            f"{order_b:.2f}, not asymptotic.)"
            if order_b
            else "."
        ),
        "",
        "| mesh | DOFs | u0 B̄ (mm) | B̄ − u0,∞ | u0 full (mm) | full − u0,∞ | observed order of the full error |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for k, row in enumerate(data["rungs"]):
        b, f = row["bbar"]["u0_mm"], row["full"]["u0_mm"]
        order = f"{pairwise[k - 1]:.2f}" if k > 0 else ""
        lines.append(
            f"| {row['mesh']} | {row['bbar']['dofs']} | {b:.5f} | {100 * (b / ref - 1):+.3f} % | {f:.5f} | "
            f"{100 * (f / ref - 1):+.3f} % | {order} |"
        )
    return lines + [
        "",
        "Observed order: between a rung and the one before, ln(err_k−1/err_k)/ln(h_k−1/h_k), h ∝ 1/n_fine, "
        "the errors against u0,∞.",
        "",
    ]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rungs", type=int, default=len(RUNGS))
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    rungs = RUNGS[: args.rungs]
    rows, u = solve_ladder(rungs)
    data = {"command": COMMAND, "rungs": rows, "cpus": os.cpu_count()}
    data.update(errors_against_reference(rungs, u), wall_time_s=time.perf_counter() - t0)
    lines = report_lines(data)
    write_json(HERE / "results" / "locking_ladder.json", data, indent=1)
    write_text_atomic(HERE / "results" / "locking_ladder.md", "\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())

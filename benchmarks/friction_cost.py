"""Friction in free rolling: F_R, friction force, sliding, energy balance, iterations and time against adhesion.

    python benchmarks/friction_cost.py [--write] [--fine]

Paper's scene, default mesh 48 × 8 × 6 (and with --fine 72 × 12 × 9): adhesion (μ = inf), μ = 1.0,
0.8, 0.5 and 0.3, each a fresh solve in this process, alternated so that the machine's drift hits
all alike; a solve that does not converge is kept and marked (its iterations the ones it took).
Writes benchmarks/results/friction_cost.md with --write.
"""

import argparse
import logging
import time
from pathlib import Path

from skroll.rolling import solve_rolling
from skroll.scene import load_scene

MESHES = {"48 × 8 × 6": [], "72 × 12 × 9": ["mesh.n_fine=72", "mesh.n_radial=12", "mesh.n_axial=9"]}
MUS = ("inf", "1.0", "0.8", "0.5", "0.3")


def solve(mesh, mu):
    scene = load_scene(overrides=MESHES[mesh] + [f"contact.friction_coefficient={mu}", "rolling.keep_unconverged=true"])
    t = time.perf_counter()
    r = solve_rolling(scene)
    return r, time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--fine", action="store_true")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    lines = [
        "# Friction in free rolling: cost and effect",
        "",
        f"`python benchmarks/friction_cost.py --write{' --fine' if args.fine else ''}` (paper's scene, 2 shared cores; "
        f"time: median of {args.repeats} alternated solves; ratio against the adhesion solve of the same round)",
        "",
        "| mesh | μ | F_R (N) | F_friction (N) | sliding | energy balance | outer iterations | time (s) "
        "| time / adhesion | converged |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for mesh in MESHES if args.fine else list(MESHES)[:1]:
        times = {mu: [] for mu in MUS}
        results = {}
        for _ in range(args.repeats):
            for mu in MUS:
                results[mu], t = solve(mesh, mu)
                times[mu].append(t)
        median = {mu: sorted(v)[len(v) // 2] for mu, v in times.items()}
        ratios = {mu: sorted(a / b for a, b in zip(times[mu], times["inf"]))[args.repeats // 2] for mu in MUS}
        for mu in MUS:
            r = results[mu]
            tr, ro = r["traction"], r["rolling"]
            trusted = r["converged"] and r["quality"]["trusted"]
            ok = "yes" if trusted else "no: " + "; ".join(r["quality"]["reasons"])[:120]
            row = (
                f"| {mesh} | {mu} | {ro['rolling_resistance_N']:.3f} | {tr['friction_force_N']:.3f} | "
                f"{tr['sliding_fraction']:.3f} | {100 * ro['energy_balance_error']:.2f} % | "
                f"{r['solver']['iterations']} | {median[mu]:.2f} | {ratios[mu]:.2f} | "
                f"{ok} |"
            )
            print(row, flush=True)
            lines.append(row)
    if args.write:
        Path(__file__).parent.joinpath("results", "friction_cost.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

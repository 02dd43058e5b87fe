"""Warm against cold where the adhesion law leaves a line's exit point two consistent states.

    python benchmarks/warm_exit_states.py [--write]

The calibrated rubber of the paper figures (ε0 = 0.003221740075, G* = 4.849771667 MPa), 1000 mm
drum, default mesh: 8 kN solved cold, and warm at the end of the load chain 5 → 6 → 7 → 8 kN (fig5's
chain), in adhesion (μ = inf) and with μ = 1. For each: F_R, the energy balance, the contact-set
points where the two differ and, at each, the overlap g° + u0 − u_n (mm) and the membership in both
solutions. Writes benchmarks/results/warm_exit_states.md with --write.
"""

import argparse
import logging
from pathlib import Path

import numpy as np

from skroll.rolling import solve_rolling
from skroll.scene import load_scene

RUBBER = ["rubber.epsilon0=0.003221740075", "rubber.viscous_shear_modulus=4.849771667"]
CHAIN = [5000.0, 6000.0, 7000.0, 8000.0]


def scene(mu, load):
    return load_scene(overrides=RUBBER + [f"operation.load={load}", f"contact.friction_coefficient={mu}"])


def overlap(result):
    s = result.start
    disc = s.disc
    return disc.tread.gap_shape + s.x[disc.n_dofs] - disc.normal @ s.x[: disc.n_dofs]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    lines = [
        "# Warm against cold at a bistable exit point",
        "",
        "`python benchmarks/warm_exit_states.py --write` (calibrated rubber, 1000 mm drum, default mesh; warm: "
        "the chain 5 → 6 → 7 → 8 kN, each load started from the one before)",
        "",
        "| μ | F_R cold (N) | F_R warm (N) | relative difference | energy balance cold / warm | contact points "
        "that differ (line, index along it: overlap cold / warm, mm) |",
        "|---|---:|---:|---:|---|---|",
    ]
    for mu in ("inf", "1.0"):
        cold = solve_rolling(scene(mu, CHAIN[-1]))
        warm = None
        for load in CHAIN:
            warm = solve_rolling(scene(mu, load), start=warm)
        a, b = cold["rolling"]["rolling_resistance_N"], warm["rolling"]["rolling_resistance_N"]
        n_along = cold.start.disc.tread.phi.shape[1]
        differ = np.flatnonzero(cold.start.active != warm.start.active)
        oc, ow = overlap(cold), overlap(warm)
        where = "; ".join(
            f"({i // n_along}, {i % n_along}: {oc[i]:.2e} / {ow[i]:.2e}, in contact {bool(cold.start.active[i])} / "
            f"{bool(warm.start.active[i])})"
            for i in differ
        )
        row = (
            f"| {mu} | {a:.6f} | {b:.6f} | {abs(b / a - 1):.1e} | "
            f"{100 * cold['rolling']['energy_balance_error']:.2f} % / "
            f"{100 * warm['rolling']['energy_balance_error']:.2f} % | {where or 'none'} |"
        )
        print(row, flush=True)
        lines.append(row)
    if args.write:
        Path(__file__).parent.joinpath("results", "warm_exit_states.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

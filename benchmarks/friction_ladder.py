"""The friction effect on F_R under mesh refinement: is ΔF_R = F_R(μ) − F_R(∞) mesh-converging?

    python benchmarks/friction_ladder.py [--mus 1.0,0.5] [--rungs 24x4x3,48x8x6,72x12x9,96x16x12]
                                         [--resume JSON] [--write]

Paper's scene, free rolling, each mesh n_fine × n_radial × n_axial (half model) solved in adhesion
(μ = inf) and at every μ given, cold, in this process. For every rung: F_R, its friction part
F_friction = P_friction / V, the viscous part F_R − F_friction, the sliding fraction, the energy
balance, outer iterations, time and whether the result is trusted. Then ΔF_R, ΔF_viscous and
F_friction against the mesh size h ∝ 1/n_fine, with the observed order of the last three rungs
p of f = f0 + C h^p (h = 1/n_fine) through the three finest rungs and the extrapolated f0, only where
the differences keep their sign (a ladder that is not yet asymptotic says so instead of an order).
``--resume JSON`` takes the rungs a run before solved (the JSON it wrote) and solves the rest.
Writes the table to stdout and, with --write, to benchmarks/results/friction_ladder.md (+ .json).
"""

import argparse
import json
import logging
import time
from pathlib import Path

from skroll.rolling import solve_rolling
from skroll.scene import load_scene

HERE = Path(__file__).resolve().parent


def solve(rung, mu):
    nf, nr, na = rung
    overrides = [f"mesh.n_fine={nf}", f"mesh.n_radial={nr}", f"mesh.n_axial={na}"]
    scene = load_scene(overrides=overrides + [f"contact.friction_coefficient={mu}", "rolling.keep_unconverged=true"])
    t = time.perf_counter()
    r = solve_rolling(scene)
    s = time.perf_counter() - t
    tr, ro = r["traction"], r["rolling"]
    return {
        "mesh": "x".join(map(str, rung)),
        "mu": mu,
        "F_R": ro["rolling_resistance_N"],
        "F_friction": tr["friction_force_N"],
        "sliding": tr["sliding_fraction"],
        "balance": ro["energy_balance_error"],
        "iterations": r["solver"]["iterations"],
        "s": s,
        "converged": bool(r["converged"]),
        "trusted": bool(r["converged"] and r["quality"]["trusted"]),
        "reasons": r["quality"]["reasons"],
    }


def observed_order(f, n):
    """p of f = f0 + C h^p through the last three rungs (h = 1/n, any ratios), None where the differences
    change sign (not asymptotic) or no p in (0, 8] fits."""
    if len(f) < 3:
        return None
    (f1, f2, f3), (h1, h2, h3) = f[-3:], [1.0 / v for v in n[-3:]]
    d1, d2 = f1 - f2, f2 - f3
    if d1 == 0 or d2 == 0 or (d1 > 0) != (d2 > 0):
        return None
    target = d1 / d2

    def ratio(p):
        return (h1**p - h2**p) / (h2**p - h3**p)

    lo, hi = 1e-6, 8.0  # ratio(p) grows with p
    if not ratio(lo) <= target <= ratio(hi):
        return None
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ratio(mid) < target else (lo, mid)
    return 0.5 * (lo + hi)


def extrapolated(f, n, p):
    """f0 of f = f0 + C h^p from the last two rungs."""
    (f2, f3), (h2, h3) = f[-2:], [1.0 / v for v in n[-2:]]
    return f3 + (f3 - f2) * h3**p / (h2**p - h3**p)


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mus", default="1.0,0.5")
    ap.add_argument("--rungs", default="24x4x3,48x8x6,72x12x9,96x16x12")
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--resume", default=None, help="a JSON this script wrote: its rungs are taken, not solved again")
    return ap.parse_args()


def solve_ladder(rungs, mus, kept):
    """Every (rung, μ), taken from kept (a run before) where it is there, else solved now."""
    rows = []
    for rung in rungs:
        for mu in mus:
            old = [r for r in kept if r["mesh"] == "x".join(map(str, rung)) and r["mu"] == mu]
            rows.append(old[0] if old else solve(rung, mu))
            r = rows[-1]
            print(
                f"{r['mesh']} mu={mu}: F_R {r['F_R']:.4f} N, friction {r['F_friction']:.4f} N, "
                f"{r['iterations']} its, {r['s']:.1f} s, trusted {r['trusted']}",
                flush=True,
            )
    return rows


def ladder_table(args, by, meshes, mus):
    lines = [
        "# The friction effect on F_R under mesh refinement",
        "",
        f"`python benchmarks/friction_ladder.py --mus {args.mus} --rungs {args.rungs}` (paper's scene, free "
        "rolling, half model, cold solves one after the other; ΔF_R = F_R(μ) − F_R(∞) on the same mesh, "
        "F_friction = P_friction / V, ΔF_viscous = ΔF_R − F_friction)",
        "",
        "| mesh | μ | F_R (N) | ΔF_R (N) | F_friction (N) | ΔF_viscous (N) | sliding | energy balance "
        "| iterations | time (s) | trusted |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for m in meshes:
        for mu in mus:
            r, a = by[(m, mu)], by[(m, "inf")]
            d = r["F_R"] - a["F_R"]
            ok = "yes" if r["trusted"] else "no: " + "; ".join(r["reasons"])[:100]
            lines.append(
                f"| {m} | {mu} | {r['F_R']:.4f} | {d:+.4f} | {r['F_friction']:.4f} | {d - r['F_friction']:+.4f} | "
                f"{r['sliding']:.3f} | {100 * r['balance']:.2f} % | {r['iterations']} | {r['s']:.1f} | {ok} |"
            )
    return lines


def order_lines(by, meshes, mus, n):
    """Observed order, extrapolated f0 and the steps from rung to rung of F_R, ΔF_R and F_friction per μ."""
    lines = [
        "",
        f"Observed order p of f = f0 + C h^p (h = 1/n_fine) through the three finest rungs "
        f"({', '.join(meshes[-3:])}), and f0 (no order where the differences change sign: not monotone), "
        "and the changes from rung to rung:",
        "",
    ]
    for mu in mus[1:]:
        series = {
            "F_R": [by[(m, mu)]["F_R"] for m in meshes],
            "ΔF_R": [by[(m, mu)]["F_R"] - by[(m, "inf")]["F_R"] for m in meshes],
            "F_friction": [by[(m, mu)]["F_friction"] for m in meshes],
        }
        for name, f in series.items():
            p = observed_order(f, n)
            steps = ", ".join(f"{b - a:+.4f}" for a, b in zip(f, f[1:]))
            lines.append(
                f"- μ = {mu}, {name}: "
                + (f"p = {p:.2f}, f0 = {extrapolated(f, n, p):.4f} N" if p else "no order")
                + f"; changes from rung to rung {steps} N"
            )
    return lines


def main():
    args = parse_args()
    logging.basicConfig(level=logging.WARNING)
    rungs = [tuple(int(v) for v in r.split("x")) for r in args.rungs.split(",")]
    mus = ["inf"] + args.mus.split(",")
    kept = json.loads(Path(args.resume).read_text()) if args.resume else []
    rows = solve_ladder(rungs, mus, kept)
    by = {(r["mesh"], r["mu"]): r for r in rows}
    meshes = [r["mesh"] for r in rows if r["mu"] == "inf"]
    lines = ladder_table(args, by, meshes, mus) + order_lines(by, meshes, mus, [r[0] for r in rungs])
    text = "\n".join(lines)
    print(text)
    if args.write:
        (HERE / "results" / "friction_ladder.md").write_text(text + "\n")
        (HERE / "results" / "friction_ladder.json").write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()

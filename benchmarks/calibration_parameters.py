"""Which material value, fitted together with ε0, puts F_R/F1 in the paper's computed band at every load?

With the paper's values (G = 3.9, G* = 3.2 MPa, m = n = 1, B/ω = 0.147) F_R has a maximum over ε0
and at that maximum F_R/F1 rises with the load by about 20 % from 6 to 11.5 kN, so no ε0 puts all
loads inside the computed band 0.015–0.018 (docs/model.md §7).  This study varies one more material
value p (G* = rubber.viscous_shear_modulus, m = rubber.flow_exponent_m or n =
rubber.flow_exponent_n) over a few values and, for each, chooses ε0 by maximising the band margin

    margin(ε0) = min over loads F1_i of min(ln(c_i / 0.015), ln(0.018 / c_i)),   c_i = F_R,i / F1_i,

(positive: every load inside the band, by that much in ln; negative: the worst violation).  The
search in ln ε0 is a grid of factor-2 steps, extended until the best point is interior, then a
bounded scalar minimisation (``xatol`` 0.01 in ln ε0).  Reported per value: ε0, c_i at every load,
the margin, the distance to the MEASURED band 0.017–0.019 (rms over loads of the ln distance
outside it; 0 inside) and the wall time.  Stage 2 repeats the search at the default mesh 48×8×6,
started from the coarse optimum, for the values in :data:`CONFIRM`.

    python benchmarks/calibration_parameters.py              # coarse 36×6×4 scan, then default-mesh check
    python benchmarks/calibration_parameters.py --quick      # coarse scan only
    python benchmarks/calibration_parameters.py --param rubber.viscous_shear_modulus=3.4,3.6

One solve at a time (jobs = 1); the solves are cached in --cache (resumable; the table's solve
times are those recorded by the solves, so a rerun from the cache reports the same numbers).  The output of a
full run is kept in benchmarks/results/calibration_parameters.md.
"""

import argparse
import math
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

from skroll.scene import load_scene
from skroll.studies.sweep import run_sweep

LOADS = (5000.0, 6000.0, 8500.0, 11500.0)
COMPUTED_BAND = (0.015, 0.018)
MEASURED_BAND = (0.017, 0.019)
COARSE_MESH = (36, 6, 4)
DEFAULT_MESH = (48, 8, 6)
EPS0 = "rubber.epsilon0"
#: (field, values); the paper's value of each is included so that every block has its reference row
PARAMETERS = [
    ("rubber.viscous_shear_modulus", [2.6, 3.2, 3.8, 4.0, 4.4, 5.0, 6.0]),
    ("rubber.flow_exponent_m", [0.5, 1.0, 1.5, 2.0]),
    ("rubber.flow_exponent_n", [0.5, 1.0, 1.5, 2.0]),
]
#: checked at the default mesh: the paper's value, the lowest G* with a clear coarse margin, the flattest
CONFIRM = [
    ("rubber.viscous_shear_modulus", 3.2),
    ("rubber.viscous_shear_modulus", 4.0),
    ("rubber.viscous_shear_modulus", 5.0),
]


METHOD = (
    "For each value of one extra material value (the others at the paper's), ε0 is chosen to maximise "
    "the band margin min_i min(ln(c_i/0.015), ln(0.018/c_i)), c_i = F_R/F1 at load i (> 0: every load "
    "inside the computed band 0.015–0.018). The last-but-two column is the rms over the loads of the ln "
    "distance of c_i outside the measured band 0.017–0.019 (0 inside). Paper's scene otherwise "
    "(B/ω = 0.147, G = 3.9 MPa, 60 km/h, drum 1000 mm); the paper's row (G* = 3.2, m = n = 1) is solved "
    "once and shown in every block."
)


def mesh_overrides(mesh):
    return [f"mesh.n_fine={mesh[0]}", f"mesh.n_radial={mesh[1]}", f"mesh.n_axial={mesh[2]}"]


class Evaluator:
    """c_i = F_R/F1 at LOADS for {field: value}; every solve is one run_sweep point cached under cache/."""

    def __init__(self, mesh, cache, loads=LOADS):
        self.base = load_scene(None, mesh_overrides(mesh))
        self.cache, self.loads = Path(cache) / "x".join(map(str, mesh)), list(loads)
        self.solves, self.solve_time = 0, 0.0  # solve_time: of every point used, cached ones included

    def __call__(self, values):
        # a field at its base value is left out of the point, so that the paper's row is solved once
        values = {k: v for k, v in values.items() if self.base[k.split(".")[0]][k.split(".")[1]] != v}
        points = [{**values, "operation.load": load} for load in self.loads]
        rows = run_sweep(self.base, points, jobs=1, out=self.cache, progress=False)
        self.solves += len(rows)
        self.solve_time += sum(r["wall_time_s"] or 0.0 for r in rows)
        bad = [r["error"] for r in rows if r["status"] != "ok"]
        if bad:
            raise RuntimeError(f"{values}: {bad[0]}")
        return np.array([r["F_R"] / r["load_N"] for r in rows])


def band_distance(c, band):
    """ln distance of each c outside [lo, hi] (0 inside)."""
    lo, hi = band
    return np.maximum(0.0, np.maximum(np.log(lo / c), np.log(c / hi)))


def margin(c, band=COMPUTED_BAND):
    return float(np.min(np.minimum(np.log(c / band[0]), np.log(band[1] / c))))


LOG2 = math.log(2.0)


def best_epsilon0(evaluate, values, start, step=LOG2, xatol=0.01):
    """ε0 maximising margin(c(ε0)) for the other values fixed: (ε0, c) of the best point."""
    seen = {}

    def objective(x):
        x = round(float(x), 6)
        if x not in seen:
            seen[x] = evaluate({**values, EPS0: float(f"{math.exp(x):.8g}")})
        return -margin(seen[x])

    grid = [math.log(start) + k * step for k in (-1, 0, 1)]
    for _ in range(12):  # extend the grid until its best point is interior
        best = min(grid, key=objective)
        if best == grid[0]:
            grid.insert(0, grid[0] - step)
        elif best == grid[-1]:
            grid.append(grid[-1] + step)
        else:
            break
    minimize_scalar(objective, bounds=(best - step, best + step), method="bounded", options={"xatol": xatol})
    x = min(seen, key=objective)
    return math.exp(x), seen[x]


def study(mesh, configs, cache, starts=None):
    """One row per (field, value): the best ε0, c_i, margin, measured-band distance, solves, time."""
    evaluate = Evaluator(mesh, cache)
    rows = []
    for field, value in configs:
        t0, n0 = evaluate.solve_time, evaluate.solves
        values = {field: float(value)}
        start = (starts or {}).get((field, value)) or 0.007 ** (1.0 / value if field.endswith("_n") else 1.0)
        # a restart from a coarse optimum needs only a narrow bracket
        step = math.log(1.3) if starts else math.log(2.0)
        eps0, c = best_epsilon0(evaluate, values, start, step=step)
        rows.append(
            {
                "field": field,
                "value": value,
                "epsilon0": eps0,
                "c": c.tolist(),
                "margin": margin(c),
                "measured_distance": float(np.sqrt(np.mean(band_distance(c, MEASURED_BAND) ** 2))),
                "solves": evaluate.solves - n0,
                "time_s": evaluate.solve_time - t0,
            }
        )
        print(markdown_row(rows[-1]), flush=True)
    return rows


HEADER = (
    ["parameter", "value", "ε0 (best)"]
    + [f"F_R/F1 @ {load / 1000:g} kN" for load in LOADS]
    + ["band margin (ln)", "all in 0.015–0.018", "rms ln distance to 0.017–0.019", "solves", "solve time (s)"]
)


def markdown_row(r):
    return (
        "| "
        + " | ".join(
            [r["field"].split(".")[1], f"{r['value']:g}", f"{r['epsilon0']:.4g}"]
            + [f"{c:.5f}" for c in r["c"]]
            + [
                f"{r['margin']:+.4f}",
                "yes" if r["margin"] >= 0 else "no",
                f"{r['measured_distance']:.4f}",
                str(r["solves"]),
                f"{r['time_s']:.0f}",
            ]
        )
        + " |"
    )


def table(rows):
    return "\n".join(["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)] + [markdown_row(r) for r in rows])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="FIELD=V1,V2",
        help="values of one field (repeatable; default: G*, m and n at four values each)",
    )
    parser.add_argument("--quick", action="store_true", help="coarse mesh only")
    parser.add_argument("--cache", default="/tmp/skroll-calibration-parameters", help="solve cache directory")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "calibration_parameters.md"))
    args = parser.parse_args()
    params = [(s.split("=")[0], [float(v) for v in s.split("=")[1].split(",")]) for s in args.param] or PARAMETERS
    configs = [(f, v) for f, vals in params for v in vals]
    t0 = time.perf_counter()
    text = [
        f"# F_R/F1 over loads with ε0 and one more material value (loads {', '.join(f'{v:g}' for v in LOADS)} N)",
        "",
        "`python benchmarks/calibration_parameters.py`. " + METHOD,
        "",
        f"## Coarse mesh {'×'.join(map(str, COARSE_MESH))}",
        "",
    ]
    print("\n".join(text + [table([])]), flush=True)
    coarse = study(COARSE_MESH, configs, args.cache)
    text += [table(coarse), ""]
    if not args.quick:
        confirm = [c for c in CONFIRM if c in configs]
        starts = {(r["field"], r["value"]): r["epsilon0"] for r in coarse}
        header = [
            f"## Default mesh {'×'.join(map(str, DEFAULT_MESH))}: the paper's G*, the lowest G* with a clear "
            "coarse margin and the flattest, started from the coarse ε0",
            "",
        ]
        print("\n".join(header + [table([])]), flush=True)
        default = study(DEFAULT_MESH, confirm, args.cache, starts=starts)
        text += header + [table(default), ""]
    text.append(
        f"_solves: rolling solves of the ε0 search (4 loads per ε0); solve time: their summed wall time "
        f"as recorded by each solve (also for solves read back from the cache); one solve at a time, "
        f"OMP/MKL threads = 1; this invocation {time.perf_counter() - t0:.0f} s_"
    )
    Path(args.out).write_text("\n".join(text) + "\n")
    print(f"written {args.out}")


if __name__ == "__main__":
    main()

"""Break-even rank of a Woodbury update (skroll.numerics.lowrank) against a PARDISO refactorization.

After the contact set changes by k points, the rolling solve needs 2 + 2 L right-hand sides
(the closure columns, L tread lines in contact) and then one per outer iteration, ~5 until
the next change.  Two ways to serve them, timed alternately in one run (the machine's speed
drifts), medians of --repeat:

- refactorize: ``linear_solver(A', "pardiso", reuse=previous)`` (numerical factorization on
  the kept pattern) + the solves, each checked against A' (what ``ContactSystem`` does now);
- Woodbury: ``UpdatedSolve(base, X, dw, A=A')`` (r = rank ≤ 3k solves for Y and the r × r
  capacitance LU) + the same solves, each checked against A'.

The matrix is the rolling one, K(G + G*) + Cᵀ Wn C + T2ᵀ Wt T2 + T3ᵀ Wt T3, with the contact
set of the rigid approach u0 = 2.44 mm (the default run's: docs/numerics.md#the-default-run);
the k changed points are the k nearest the edge of the patch (|g°| smallest), so some enter
and some leave.  PARDISO runs on one thread below ``rolling.SINGLE_THREAD_MAX_DOFS``, as in
the rolling solve.  Run from the repository root::

    python benchmarks/lowrank_break_even.py            # the three meshes, ~2 min
    python benchmarks/lowrank_break_even.py --quick    # the coarse mesh only

Writes the tables to benchmarks/results/lowrank_break_even.md (``--out``).
"""

import argparse
import contextlib
import os
import statistics
import time
from pathlib import Path

import numpy as np

from skroll.model import resolve
from skroll.numerics.assembly import weighted_gram
from skroll.numerics.discretize import discretize
from skroll.numerics.linsolve import linear_solver, pardiso_threads
from skroll.numerics.lowrank import UpdatedSolve, set_change
from skroll.rolling import SINGLE_THREAD_MAX_DOFS
from skroll.scene import load_scene

MESHES = {
    "24 × 4 × 3": ["mesh.n_fine=24", "mesh.n_radial=4", "mesh.n_axial=3"],
    "48 × 8 × 6": [],
    "72 × 12 × 9": ["mesh.n_fine=72", "mesh.n_radial=12", "mesh.n_axial=9"],
}
POINTS = (1, 2, 4, 8, 16, 32, 64)
APPROACH = 2.44  # mm
ITERATIONS = 5  # single right-hand sides after the closure columns


def problem(overrides):
    scene = load_scene(overrides=overrides)
    disc = discretize(resolve(scene).geometry)
    rubber = resolve(scene).rubber
    K = disc.stiffness(rubber.shear_modulus + rubber.viscous_shear_modulus, rubber.bulk_modulus)
    tread = disc.tread
    ops = [disc.normal, tread.T2, tread.T3]
    assemble = weighted_gram(K, ops)
    kn, kt = scene["contact"]["normal_penalty"], scene["contact"]["tangential_penalty"]

    def weights(active):
        return kn * tread.w * active, kt * tread.w * active, kt * tread.w * active

    gap = tread.gap_shape + APPROACH
    return disc, ops, assemble, weights, gap > 0, np.argsort(np.abs(gap)), tread.line


def measure(label, overrides, repeat, rng):
    disc, ops, assemble, weights, active, edge, line = problem(overrides)
    n = disc.n_dofs
    m = 2 + 2 * len(np.unique(line[active]))
    A = assemble(*weights(active))
    threads = pardiso_threads(1) if n < SINGLE_THREAD_MAX_DOFS else contextlib.nullcontext()
    rows = []
    with threads:
        base = linear_solver(A, "pardiso")
        refactor = linear_solver(A, "pardiso")
        for k in POINTS:
            changed = active.copy()
            changed[edge[:k]] = ~changed[edge[:k]]
            A2 = assemble(*weights(changed))
            X, dw, keys = set_change(ops, weights(active), weights(changed))
            B, bs = rng.standard_normal((n, m)), rng.standard_normal((ITERATIONS, n))
            t_ref, t_wb, t_fac, t_y, c_ref, c_wb = [], [], [], [], [], []
            for rep in range(repeat):
                for which in ("refactorize", "woodbury")[:: 1 if rep % 2 == 0 else -1]:  # ABBA order
                    t, c = time.perf_counter(), time.process_time()
                    if which == "refactorize":
                        refactor = linear_solver(A2, "pardiso", reuse=refactor)
                        t_fac.append(time.perf_counter() - t)
                        solve = refactor
                    else:
                        solve = update = UpdatedSolve(base, X, dw, keys=keys, A=A2)
                        t_y.append(time.perf_counter() - t)
                    solve(B)
                    for b in bs:
                        solve(b)
                    wall, cpu = time.perf_counter() - t, time.process_time() - c
                    (t_ref if which == "refactorize" else t_wb).append(wall)
                    (c_ref if which == "refactorize" else c_wb).append(cpu)
            rows.append(
                {
                    "mesh": label,
                    "dofs": n,
                    "rhs": m,
                    "points": k,
                    "entering": int((~active[edge[:k]]).sum()),
                    "rank": update.rank,
                    "refactorize_ms": 1e3 * statistics.median(t_ref),
                    "factorization_ms": 1e3 * statistics.median(t_fac),
                    "woodbury_ms": 1e3 * statistics.median(t_wb),
                    "update_ms": 1e3 * statistics.median(t_y),
                    "refactorize_cpu_ms": 1e3 * statistics.median(c_ref),
                    "woodbury_cpu_ms": 1e3 * statistics.median(c_wb),
                }
            )
            print(rows[-1], flush=True)
        del base, refactor, update
    return rows


def break_even(rows, kind=""):
    """The rank r* where Woodbury's cost a + b r (least squares over the ranks) meets the refactorization's median.

    A fit rather than the first crossing: single medians on this machine still scatter by ±30 %.
    """
    r = np.array([row["rank"] for row in rows], dtype=float)
    wood = np.array([row[f"woodbury{kind}_ms"] for row in rows])
    refactor = float(np.median([row[f"refactorize{kind}_ms"] for row in rows]))
    slope, intercept = np.polyfit(r, wood, 1)
    return max(0.0, (refactor - intercept) / slope), refactor, intercept, slope


def markdown(rows_by_mesh, repeat):
    lines = [
        "# Woodbury update against PARDISO refactorization: break-even rank",
        "",
        f"`python benchmarks/lowrank_break_even.py --repeat {repeat}`: medians of {repeat}, the two methods "
        "alternated (ABBA) in one run; one set change of k points followed by 2 + 2 L checked right-hand sides "
        f"in one block and {ITERATIONS} single ones. Wall and process CPU time (ms). "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}.",
        "",
        "| mesh | DOFs | RHS | k | entering | rank r | refactorize | of which factorization "
        "| Woodbury | of which update (Y, LU) | ratio | refactorize CPU | Woodbury CPU | ratio CPU |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    summary = []
    for label, rows in rows_by_mesh.items():
        for row in rows:
            lines.append(
                f"| {label} | {row['dofs']:,} | {row['rhs']} | {row['points']} | {row['entering']} | {row['rank']} "
                f"| {row['refactorize_ms']:.1f} | {row['factorization_ms']:.1f} | {row['woodbury_ms']:.1f} "
                f"| {row['update_ms']:.1f} | {row['woodbury_ms'] / row['refactorize_ms']:.2f} "
                f"| {row['refactorize_cpu_ms']:.1f} | {row['woodbury_cpu_ms']:.1f} "
                f"| {row['woodbury_cpu_ms'] / row['refactorize_cpu_ms']:.2f} |"
            )
        (r, R, a, b), (rc, *_) = break_even(rows), break_even(rows, "_cpu")
        summary.append(
            f"| {label} | {rows[0]['dofs']:,} | {R:.0f} | {a:.0f} + {b:.2f} r | {r:.0f} | {r / 3:.1f} "
            f"| {rc:.0f} | {rc / 3:.1f} |"
        )
    lines += [
        "",
        "Break-even: Woodbury's median cost fitted as a + b r (ms) against the median refactorization R (ms).",
        "",
        "| mesh | DOFs | R | Woodbury | r* (wall) | k* = r*/3 | r* (CPU) | k* (CPU) |",
        "|---|---:|---:|---|---:|---:|---:|---:|",
        *summary,
        "",
    ]
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="the coarse mesh only")
    parser.add_argument("--only", choices=list(MESHES), help="one mesh")
    parser.add_argument("--out", default="benchmarks/results/lowrank_break_even.md")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    meshes = dict(list(MESHES.items())[:1]) if args.quick else MESHES
    meshes = {args.only: MESHES[args.only]} if args.only else meshes
    rows = {label: measure(label, overrides, args.repeat, rng) for label, overrides in meshes.items()}
    text = markdown(rows, args.repeat)
    print(text)
    if args.out:
        Path(args.out).write_text(text, encoding="utf-8")


if __name__ == "__main__":
    main()

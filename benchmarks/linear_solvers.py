"""Benchmark of the linear solvers of skroll.numerics.linsolve on a tire-like mesh.

A ring sector of 8-node hexes (r in [272.8, 312.8] mm, phi in [-pi/3, pi/3],
z in [0, 78] mm, the half width), rubber-like linear elasticity (K = 108 MPa,
G = 3.9 MPa), the rim and both sector ends clamped, u3 = 0 on the symmetry
plane z = 0, and a penalty spring kn * (nodal area) on u1 at the outer-surface
nodes with |phi| < 0.2, lumped on the diagonal as the contact penalty is.
The load is a unit pressure on the same nodes (first right-hand side) and a
unit circumferential traction (second right-hand side, the "re-solve").

Run from the repository root::

    python benchmarks/linear_solvers.py          # ~30k and ~114k DOFs
    python benchmarks/linear_solvers.py --small  # ~30k DOFs only

Prints Markdown tables: setup and solve times per method, and the AMG-CG
iterations against kn.  Times are wall-clock (time.perf_counter), the
fastest of --repeat runs (default 2); MKL (pardiso) and OpenBLAS use all cores unless OMP_NUM_THREADS /
MKL_NUM_THREADS say otherwise, cholespy (simplicial CHOLMOD), SuperLU and
pyamg run on one.
"""

import argparse
import os
import time

import numpy as np
import scipy.sparse as sp
from skfem import Basis, ElementHex1, ElementVector, FacetBasis, LinearForm, MeshHex, asm
from skfem.models.elasticity import linear_elasticity

from skroll.numerics.linsolve import LinearSolveError, available_methods, linear_solver, rigid_body_modes

R_INNER, R_OUTER, HALF_WIDTH = 272.8, 312.8, 78.0
BULK, SHEAR = 108.0, 3.9
CONTACT_PHI = 0.2
KN = 2000.0  # MPa/mm, for the method table
KN_SWEEP = (20.0, 200.0, 2000.0, 20000.0)
RTOL = 1e-10

# (n_r, n_phi, n_z) elements: 29 799 and 114 075 DOFs
SIZES = {"small": (6, 128, 10), "large": (12, 224, 12)}


def ring_sector(n_r, n_phi, n_z):
    """Assemble the unconstrained problem on an (n_r, n_phi, n_z) sector.

    Returns the stiffness K, the penalty diagonal per unit kn, the fixed-DOF
    mask, the two load vectors and the Cartesian nodal coordinates (n, 3).
    """
    mesh0 = MeshHex.init_tensor(
        np.linspace(R_INNER, R_OUTER, n_r + 1),
        np.linspace(-np.pi / 3, np.pi / 3, n_phi + 1),
        np.linspace(0.0, HALF_WIDTH, n_z + 1),
    ).with_defaults()
    # Boundaries are named in tensor coordinates before the mapping: 'left'
    # is the rim, 'bottom'/'top' the sector ends, 'front' the plane z = 0,
    # 'right' the tread surface.
    mesh = mesh0.morphed(lambda p: p[0] * np.cos(p[1]), lambda p: p[0] * np.sin(p[1]), None)
    basis = Basis(mesh, ElementVector(ElementHex1()), intorder=3)
    K = asm(linear_elasticity(BULK - 2 * SHEAR / 3, SHEAR), basis).tocsr()

    tread = FacetBasis(mesh, ElementHex1(), facets=mesh.boundaries["right"], intorder=3)
    area = asm(LinearForm(lambda v, w: v), tread)
    area[np.abs(mesh0.p[1]) >= CONTACT_PHI] = 0.0

    d = basis.nodal_dofs
    penalty = np.zeros(K.shape[0])
    penalty[d[0]] = area
    pressure = np.zeros(K.shape[0])
    pressure[d[0]] = -area
    traction = np.zeros(K.shape[0])
    traction[d[1]] = area

    fixed = np.zeros(K.shape[0], dtype=bool)
    fixed[basis.get_dofs(["left", "bottom", "top"]).all()] = True
    fixed[basis.get_dofs("front").nodal["u^3"]] = True
    pressure[fixed] = traction[fixed] = 0.0
    return K, penalty, fixed, np.column_stack([pressure, traction]), mesh.p.T


def constrained(K, penalty, fixed):
    """K + diag(penalty) with zero rows/columns and unit diagonal at fixed DOFs."""
    free = sp.diags((~fixed).astype(float))
    return (free @ (K + sp.diags(penalty)) @ free + sp.diags(fixed.astype(float))).tocsr()


def residual(A, b, x):
    return np.linalg.norm(b - A @ x) / np.linalg.norm(b)


def measure(A, loads, method, modes, repeat):
    """Setup, first solve and re-solve (second load) of one method, each the
    fastest of `repeat` runs: the machine is shared, and the minimum is the
    least disturbed figure."""
    times = []
    for _ in range(repeat):
        solve = linear_solver(A, method, rtol=RTOL, near_nullspace=modes)
        start = time.perf_counter()
        x = solve(loads[:, 0])
        middle = time.perf_counter()
        y = solve(loads[:, 1])
        times.append((solve.setup_time_s, middle - start, time.perf_counter() - middle))
        iterations = "/".join(map(str, solve.iterations)) or "-"
        del solve  # frees the factorization before the next one is built
    setup, first, second = np.min(times, axis=0)
    return {
        "setup": setup,
        "solve": first,
        "resolve": second,
        "iterations": iterations,
        "residual": max(residual(A, loads[:, 0], x), residual(A, loads[:, 1], y)),
    }


def warm_up():
    """Solve a tiny problem with every method, so import and first-call costs
    do not land in the first timed row."""
    K, penalty, fixed, loads, coords = ring_sector(2, 8, 2)
    A = constrained(K, KN * penalty, fixed)
    for method in available_methods():
        linear_solver(A, method, near_nullspace=rigid_body_modes(coords, fixed))(loads[:, 0])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", action="store_true", help="only the ~30k DOF mesh")
    parser.add_argument("--repeat", type=int, default=2, help="runs per figure (fastest kept)")
    args = parser.parse_args()
    sizes = {"small": SIZES["small"]} if args.small else SIZES

    threads = {k: os.environ.get(k, "unset") for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    print(f"cores: {os.cpu_count()}, " + ", ".join(f"{k}={v}" for k, v in threads.items()))
    print(f"methods here: {', '.join(available_methods())}; rtol = {RTOL:g}\n")
    warm_up()

    methods, sweep = [], []
    for name, shape in sizes.items():
        start = time.perf_counter()
        K, penalty, fixed, loads, coords = ring_sector(*shape)
        modes = rigid_body_modes(coords, fixed)
        label = f"{name} {shape[0]}x{shape[1]}x{shape[2]}, {K.shape[0]} DOFs"
        print(f"{label}: assembled in {time.perf_counter() - start:.1f} s", flush=True)

        A = constrained(K, KN * penalty, fixed)
        for method in available_methods():
            try:
                row = measure(A, loads, method, modes, args.repeat)
            except (LinearSolveError, MemoryError) as err:
                row = {"error": str(err)}
            methods.append((label, method, row))
            print(f"  {method}: {row}", flush=True)

        for kn in KN_SWEEP:
            A = constrained(K, kn * penalty, fixed)
            with_modes = measure(A, loads, "amg", modes, args.repeat)
            without = measure(A, loads, "amg", None, args.repeat)
            sweep.append((label, kn, with_modes, without))
            print(f"  kn={kn:g}: {with_modes['iterations']} / {without['iterations']}", flush=True)

    print(f"\n### Methods (kn = {KN:g} MPa/mm; re-solve = second load, same setup)\n")
    print("| mesh | method | setup [s] | solve [s] | re-solve [s] | CG iterations | residual |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for label, method, row in methods:
        if "error" in row:
            print(f"| {label} | {method} | failed: {row['error']} | | | | |")
        else:
            print(
                f"| {label} | {method} | {row['setup']:.2f} | {row['solve']:.2f} "
                f"| {row['resolve']:.2f} | {row['iterations']} | {row['residual']:.1e} |"
            )

    print(f"\n### AMG-CG against the contact penalty (rtol = {RTOL:g}; iterations first/re-solve)\n")
    print(
        "| mesh | kn [MPa/mm] | iterations, rigid-body modes | setup + solve [s] "
        "| iterations, constant modes | setup + solve [s] |"
    )
    print("|---|---:|---:|---:|---:|---:|")
    for label, kn, a, b in sweep:
        print(
            f"| {label} | {kn:g} | {a['iterations']} | {a['setup'] + a['solve']:.2f} "
            f"| {b['iterations']} | {b['setup'] + b['solve']:.2f} |"
        )


if __name__ == "__main__":
    main()

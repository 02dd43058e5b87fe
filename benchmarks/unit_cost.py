"""The unit cost the rolling solve is measured against: one stiffness assembly, one
factorization (or AMG setup) and one solve of a rolling-like matrix on the same mesh.

The matrix is the instantaneous stiffness plus the normal and circumferential contact penalties
on about the converged patch of the paper's scene (a rigid approach of 2.4 mm).
"""

import time

import scipy.sparse as sp

from skroll.model import resolve
from skroll.numerics.contact import initial_penetration
from skroll.numerics.discretize import discretize
from skroll.numerics.linsolve import linear_solver

PATCH_APPROACH_MM = 2.4


def unit_cost(scene):
    """Times (s) of discretization, assembly, factorization and one solve, and the method used."""
    t = time.perf_counter()
    disc = discretize(resolve(scene).geometry)
    t_disc = time.perf_counter() - t
    rub, con = scene["rubber"], scene["contact"]
    t = time.perf_counter()
    K = disc.stiffness(rub["shear_modulus"] + rub["viscous_shear_modulus"], rub["bulk_modulus"])
    t_asm = time.perf_counter() - t
    g = initial_penetration(
        disc.surface.x[1].ravel(), PATCH_APPROACH_MM, scene["tire"]["outer_radius"], scene["drum"]["radius"]
    )
    w = disc.surface.weight.ravel() * (g > 0)
    n = disc.surface.n_points
    T2 = disc.interpolation[n : 2 * n]
    C = disc.normal
    A = (
        K + C.T @ sp.diags(con["normal_penalty"] * w) @ C + T2.T @ sp.diags(con["tangential_penalty"] * w) @ T2
    ).tocsr()
    t = time.perf_counter()
    solve = linear_solver(
        A,
        scene["solver"]["linear"],
        rtol=scene["solver"]["rtol"],
        maxiter=scene["solver"]["max_cg_iterations"],
        near_nullspace=disc.rigid_modes,
    )
    t_fact = time.perf_counter() - t
    b = C.T @ (con["normal_penalty"] * w * g)
    t = time.perf_counter()
    solve(b)
    t_solve = time.perf_counter() - t
    return {
        "ok": True,
        "dofs": int(disc.n_dofs),
        "discretize_s": t_disc,
        "assembly_s": t_asm,
        "factorization_s": t_fact,
        "solve_s": t_solve,
        "method": solve.method,
        "nnz": int(A.nnz),
    }

"""Static footprint: the immovable tire pressed on the drum (or a flat plate).

For a frozen active set Ω_c the penalty problem is linear and u is affine in
the approach u0:

    (K + Cᵀ W C) u = Cᵀ W (g_shape + u0),   W = diag(kn · w · [point ∈ Ω_c]),

with C the map u ↦ u_n at the tread points and g_shape = −x2²/(2R0) − x2²/(2Rd).
Two right-hand sides give u = u_a + u0 u_b, and the load condition
F1 = Σ W (g_shape + u0 − C u) = target fixes u0 exactly in every iteration.
The active set is then updated to the points of positive overlap, until it
stops changing.  "stick" adds a tangential penalty kt tying each contact
point to the tangential displacement it had when it first touched, over
``static.load_steps`` load increments.
"""

import logging
import time

import numpy as np
from .assembly import weighted_gram
from .contact import initial_penetration, normal_pressure
from .linsolve import linear_solver
from .results import Result, ScopeError, check_scope, contact_summary, elastic_stress_fields, peak_memory_mb

log = logging.getLogger("skroll")


class ContactNotConverged(RuntimeError):
    """The active set did not settle within solver.max_iterations."""


def solve_static(scene, disc=None):
    """Static footprint of a validated scene; returns a ``Result``."""
    from .discretize import discretize

    t_start = time.perf_counter()
    disc = disc or discretize(scene)
    rubber, contact = scene["rubber"], scene["contact"]
    G = rubber["shear_modulus"]
    if scene["static"]["modulus"] == "instantaneous":
        G = G + rubber["viscous_shear_modulus"]
    if G <= 0.0:
        raise ScopeError(
            f"rubber.shear_modulus = {rubber['shear_modulus']:g}: the relaxed static footprint needs G > 0 "
            "(or static.modulus = \"instantaneous\")"
        )
    K = disc.stiffness(G)
    stats = {"iterations": 0, "linear_solves": 0, "factorizations": 0, "cg_iterations": [], "setup_time_s": 0.0,
             "solve_time_s": 0.0}
    stick = contact["static_tangential"] == "stick"
    steps = scene["static"]["load_steps"] if stick else 1
    target = scene["operation"]["load"]
    n = disc.surface.n_points
    anchor = np.full((2, n), np.nan)  # tangential displacement (u2, u3) at first touch
    u = np.zeros(disc.n_dofs)
    approach = 0.0
    tangential = [disc.interpolation[c * n:(c + 1) * n] for c in (1, 2)] if stick else []
    assemble = weighted_gram(K, [disc.normal] + tangential)
    converged, reason = False, None
    for step in range(1, steps + 1):
        u_prev = u
        u, approach, active, reason = _active_set_loop(disc, assemble, tangential, target * step / steps, anchor, stats)
        if stick:
            touched = active & np.isnan(anchor[0])
            moved = (disc.interpolation @ u_prev).reshape(3, n)[1:]
            anchor[:, touched] = moved[:, touched]
            anchor[:, ~active] = np.nan
        converged = reason is None
        if not converged:
            log.warning("static solve not converged: %s", reason)
            break
    overlap = initial_penetration(disc.surface.x[1].ravel(), approach, scene["tire"]["outer_radius"],
                                  scene["drum"]["radius"], disc.surface.x[0].ravel()) - disc.normal @ u
    pressure = normal_pressure(overlap, contact["normal_penalty"])
    check_scope(scene, approach, overlap, disc)
    stats["wall_time_s"] = time.perf_counter() - t_start
    stats["peak_memory_mb"] = peak_memory_mb()
    contact_measures, profile = contact_summary(disc, overlap, pressure)
    summary = {
        "mode": "static",
        "converged": bool(converged),
        **({} if converged else {"reason": reason}),
        "load_N": disc.mirror * float(np.dot(disc.surface.weight.ravel(), pressure)),
        "approach_mm": float(approach),
        "contact": contact_measures,
        "profile": profile,
        "solver": stats,
    }
    return Result.of(scene, disc, summary, u, pressure, elastic_stress_fields(disc, u, G))


def _active_set_loop(disc, assemble, tangential, target, anchor, stats):
    """Active-set iteration at one load; ``tangential`` = [T2, T3] under "stick", else []."""
    scene = disc.scene
    kn, kt = scene["contact"]["normal_penalty"], scene["contact"]["tangential_penalty"]
    w = disc.surface.weight.ravel()
    g_shape = initial_penetration(disc.surface.x[1].ravel(), 0.0, scene["tire"]["outer_radius"],
                                  scene["drum"]["radius"], disc.surface.x[0].ravel())
    C = disc.normal
    # Start from the points that a rigid approach of 1 % of the thickness would close.
    thickness = scene["tire"]["outer_radius"] - scene["tire"]["inner_radius"]
    active = g_shape + 0.01 * thickness > 0
    history = set()
    solver_opts = scene["solver"]
    solve = None
    for it in range(1, solver_opts["max_iterations"] + 1):
        Wn = kn * w * active
        rhs = np.column_stack([C.T @ (Wn * g_shape), C.T @ Wn])
        if tangential:
            held = active & ~np.isnan(anchor[0])
            Wt = kt * w * held
            A = assemble(Wn, Wt, Wt)
            for Tc, a in zip(tangential, anchor):
                rhs[:, 0] += Tc.T @ (Wt * np.nan_to_num(a))
        else:
            A = assemble(Wn)
        # same pattern for every set: PARDISO redoes only the numerical factorization
        solve = linear_solver(A, solver_opts["linear"], rtol=solver_opts["rtol"],
                              maxiter=solver_opts["max_cg_iterations"], near_nullspace=disc.rigid_modes,
                              reuse=solve)
        X = solve(rhs)
        _account(stats, solve)
        ua, ub = X[:, 0], X[:, 1]
        force_a = disc.mirror * np.dot(Wn, g_shape - C @ ua)
        force_b = disc.mirror * np.dot(Wn, 1.0 - C @ ub)
        approach = (target - force_a) / force_b
        u = ua + approach * ub
        overlap = g_shape + approach - C @ u
        new_active = overlap > 0
        changes = int((new_active != active).sum())
        stats["iterations"] += 1
        log.info("active set %2d: u0 = %.6f mm, contact points %d, changes %d", it, approach,
                 int(new_active.sum()), changes)
        if changes == 0:
            return u, approach, active, None
        key = new_active.tobytes()
        if key in history:
            return u, approach, active, f"the active set cycles (iteration {it}, {changes} points flip)"
        history.add(key)
        active = new_active
    return u, approach, active, (f"the active set still changed by {changes} points after "
                                 f"solver.max_iterations = {solver_opts['max_iterations']} iterations")


def _account(stats, solve):
    stats["linear_solves"] += solve.solves
    stats["factorizations"] += 1
    stats["linear_method"] = solve.method
    stats["cg_iterations"] += list(solve.iterations)
    stats["setup_time_s"] += solve.setup_time_s
    stats["solve_time_s"] += solve.solve_time_s

"""Static footprint: the immovable tire pressed on the drum (or a flat plate) (docs/model.md §5.6, §8.1).

For a frozen active set Ω_c the penalty problem is linear and u is affine in the
approach u0:

    (K + Cᵀ W C) u = Cᵀ W (g_shape + u0),   W = diag(kn · w · [point ∈ Ω_c]),

with C the map u ↦ u_n at the tread points and g_shape = −x2²/(2R0) − x2²/(2Rd).
Two right-hand sides give u = u_a + u0 u_b, and the load condition
F1 = Σ W (g_shape + u0 − C u) = target fixes u0 exactly in every iteration.
The active set is then updated to the points of positive overlap, until it
stops changing.  "stick" adds a tangential penalty kt tying each contact
point to the tangential displacement it had when it first touched, over
``static.load_steps`` load increments.  The rubber is relaxed (e^v = e, shear
modulus G) or instantaneous (e^v = 0, G + G*), ``static.modulus``.
"""

import logging
import time

import numpy as np

from .checks.scope import ScopeError, check_contact, check_penalties, check_scope
from .checks.size import discretization
from .model import Model, overflow_named, resolve
from .numerics import material
from .numerics.active_set import (
    ContactNotConverged,
    ContactSystem,
    SetHistory,
    Start,
    initial_active_set,
    load_row,
    not_converged,
    rubber_key,
    stiffness_and_assembly,
    usable_start,
)
from .numerics.closure import bordered_solve
from .numerics.contact import normal_pressure
from .numerics.discretize import Discretization
from .post import contact_summary, finished, peak_memory_mb, stress_fields
from .result import StaticResult, check_solve_arguments
from .scene import SceneError

log = logging.getLogger(__name__)

#: the most load steps of a "stick" static solve without ``force`` (each is a contact solve; 4 are the default)
MAX_LOAD_STEPS = 1000


def solve_static(
    scene: dict | Model,
    disc: Discretization | None = None,
    start: StaticResult | Start | None = None,
    force: bool = False,
) -> StaticResult:
    """Static footprint of a scene (a dict, validated here, or a ``skroll.model.Model``); a ``StaticResult``.

    ``start``: an earlier static result (or its ``.start``) on the same geometry: the
    active-set iteration starts from its contact set, with its stiffness when the
    modulus is the same and its factorization's symbolic analysis (not under "stick",
    whose anchors depend on the load path).  ``force``: build a mesh the size guard
    (``skroll.checks.size``) would refuse, or step a "stick" load more than ``MAX_LOAD_STEPS`` times.
    A ``start`` or ``disc`` of another type is a TypeError naming it.
    """
    t_start = time.perf_counter()
    model = resolve(scene)  # a scene edited after load_scene is checked again
    check_solve_arguments(start, disc, force)
    check_penalties(model)
    stick = model.contact.static_tangential == "stick"
    _check_load_steps(model, stick, force)
    with overflow_named(model, "static solve"):  # an overflow is a SceneError naming the scaling fields
        return _solve(model, disc, start, force, stick, t_start)


def _solve(model, disc, start, force, stick, t_start):
    """The static solve of solve_static once its arguments are checked."""
    start = None if stick else usable_start(start, model.geometry, "static")
    disc = discretization(model, start.disc if start is not None and disc is None else disc, "static", force)
    G = _static_shear_modulus(model)
    tangential = [disc.tread.T2, disc.tread.T3] if stick else []
    K, assemble = stiffness_and_assembly(disc, model.rubber.bulk_modulus, G, tangential, start)
    system = ContactSystem(disc, model.solver, None if start is None else start.system)
    first = initial_active_set(disc) if start is None else start.active  # each load step starts here
    u, approach, active, reason, history = _load_steps(model, disc, assemble, system, tangential, first)
    overlap = disc.tread.gap_shape + approach - disc.normal @ u
    pressure = normal_pressure(overlap, model.contact.normal_penalty)
    check_scope(model, approach, overlap, disc)
    stats = {
        "iterations": len(history),
        **system.stats,
        "setup_time_s": system.setup_s,
        "solve_time_s": system.solve_s,
        "wall_time_s": time.perf_counter() - t_start,
        "peak_memory_mb": peak_memory_mb(),
    }
    contact_measures, profile = contact_summary(model, disc, overlap, pressure)
    summary = {
        "mode": "static",
        "converged": reason is None,
        **({} if reason is None else {"reason": reason}),
        "load_N": disc.mirror * float(np.dot(disc.surface.weight.ravel(), pressure)),
        "approach_mm": float(approach),
        "contact": contact_measures,
        "profile": profile,
        "solver": stats,
    }
    result = finished(model, disc, summary, u, pressure, _static_stress(model, disc, u))
    operators = (rubber_key((model.rubber.bulk_modulus, G)), K, assemble) if not stick else ()
    return result.but(start=Start("static", disc, operators, system.handover(), active, np.append(u, approach)))


def _check_load_steps(model, stick, force):
    """A SceneError before any solve when a "stick" solve would take more than MAX_LOAD_STEPS load steps
    (each an active-set iteration of solves), unless ``force``."""
    steps = model.static.load_steps
    if stick and steps > MAX_LOAD_STEPS and not force:
        raise SceneError(
            f"static.load_steps = {steps}: must be <= {MAX_LOAD_STEPS} (each step is an active-set iteration of "
            f"linear solves, the stick anchors settle in a few): lower it, or pass force=True (--force) to solve anyway"
        )


def _static_shear_modulus(model):
    """G of the immovable tire: relaxed (G, e^v = e) or instantaneous (G + G*, e^v = 0), static.modulus."""
    rubber = model.rubber
    if model.static.modulus == "instantaneous":
        return material.instantaneous_shear_modulus(rubber)
    if rubber.shear_modulus <= 0.0:
        raise ScopeError(
            f"rubber.shear_modulus = {rubber.shear_modulus:g}: the relaxed static footprint needs G > 0 "
            '(or static.modulus = "instantaneous")'
        )
    return rubber.shear_modulus


def _static_stress(model, disc, u):
    """The stress field of u with the static modulus: e^v = e (relaxed) or e^v = 0 (instantaneous)."""
    eps = disc.strain(u)
    relaxed = material.deviator(eps) if model.static.modulus != "instantaneous" else np.zeros_like(eps)
    return stress_fields(disc, material.stress(eps, relaxed, model.rubber))


def _load_steps(model, disc, assemble, system, tangential, first):
    """The active-set iteration at each load step (one, or static.load_steps under "stick", whose anchors
    are the tangential displacements at first touch): (u, u0, the set, None or the reason, the history)."""
    stick = bool(tangential)
    steps = model.static.load_steps if stick else 1
    n = disc.surface.n_points
    anchor = np.full((2, n), np.nan)  # tangential displacement (u2, u3) at first touch
    u, approach, history, reason = np.zeros(disc.n_dofs), 0.0, [], None
    for step in range(1, steps + 1):
        u_prev = u
        u, approach, active, reason = _active_set_loop(
            model, disc, assemble, system, tangential, model.operation.load * step / steps, anchor, history, first
        )
        if stick:
            touched = active & np.isnan(anchor[0])
            moved = (disc.interpolation @ u_prev).reshape(3, n)[1:]
            anchor[:, touched] = moved[:, touched]
            anchor[:, ~active] = np.nan
        if reason is not None:
            not_converged(ContactNotConverged, f"static solve failed: {reason}", history, model.static.keep_unconverged)
            break
    return u, approach, active, reason, history


def _active_set_loop(model, disc, assemble, system, tangential, target, anchor, history, active):
    """Active-set iteration at one load; ``tangential`` = [T2, T3] under "stick", else [].

    Returns (u, u0, active set, None) or, when the set does not settle, the last
    iterate and the reason.
    """
    kn, kt = model.contact.normal_penalty, model.contact.tangential_penalty
    tread, C = disc.tread, disc.normal
    sets = SetHistory()
    max_iterations = model.solver.max_iterations
    for it in range(1, max_iterations + 1):
        check_contact(disc, active)
        Wn = kn * tread.w * active
        rhs = np.column_stack([C.T @ (Wn * tread.gap_shape), C.T @ Wn])
        if tangential:
            held = active & ~np.isnan(anchor[0])
            Wt = kt * tread.w * held
            system.factorize(assemble(Wn, Wt, Wt), (Wn, Wt, Wt), [C] + tangential)
            for Tc, a in zip(tangential, anchor):
                rhs[:, 0] += Tc.T @ (Wt * np.nan_to_num(a))
        else:
            system.factorize(assemble(Wn), (Wn,), [C])  # an update, or a numerical refactorization
        X = system(rhs)
        a, b_u0, c = load_row(disc, Wn, target)
        approach = float(bordered_solve(X[:, 0], X[:, 1:], [(a, np.array([b_u0]), c)])[0])
        u = X[:, 0] + approach * X[:, 1]
        new_active = tread.gap_shape + approach - C @ u > 0
        changes = int((new_active != active).sum())
        history.append(
            {
                "iteration": len(history) + 1,
                "approach_mm": approach,
                "contact_points": int(new_active.sum()),
                "active_set_changes": changes,
            }
        )
        log.info(
            "active set %2d: u0 = %.6f mm, contact points %d, changes %d", it, approach, int(new_active.sum()), changes
        )
        if changes == 0:
            return u, approach, active, None
        if sets.repeats(new_active):
            return u, approach, active, f"the active set cycles (iteration {it}, {changes} points flip)"
        active = new_active
    return (
        u,
        approach,
        active,
        (f"the active set still changed by {changes} points after solver.max_iterations = {max_iterations} iterations"),
    )

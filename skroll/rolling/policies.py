"""The named policies of the outer iteration (docs/model.md §8): the continuation stage, the integrator,
the pinning of a cycling contact set, and when the iteration has diverged or met its conditions."""

import logging

import numpy as np

from ..checks.scope import check_approach
from ..numerics import friction
from ..numerics.active_set import ContactPinning, SetHistory

log = logging.getLogger("skroll.rolling")


def next_stage(state, stages, it):
    """Move to the next continuation stage: friction from the converged state of the last; its first iteration."""
    log.info("rolling %2d: stage mu = %g converged; mu = %g from here", it, state.friction.mu, stages[0])
    state.friction.mu = stages.pop(0)
    state.friction.slip, state.friction.sliding = friction.SlipState(), None
    # implicit throughout: with rk4 iterations a warm step in κ ended 1.2 % off its Coulomb march
    state.march.rk4_allowed = False
    # the contact set decides afresh: a point with no consistent state under adhesion (a cornering
    # edge's exit) has one under Coulomb, and a pinning kept from adhesion would hold it on the wrong side
    state.contact.pinning, state.contact.history = ContactPinning(), SetHistory()
    return it


def repin(ops, state, out):
    """At a converged state with pinned points: True if another pinning is to be solved for
    (``ContactPinning.retry`` with the wrong-side pressure of the state, docs/model.md §8.4)."""
    overlap = ops.disc.tread.gap_shape + out.z[0] - ops.disc.normal @ out.u
    kn = ops.model.contact.normal_penalty
    return state.contact.pinning.retry(out.active, overlap, kn / max(out.p_n.max(), 1e-300))


def pin_cycles(state, out, it):
    """A few points flip in and out for ever: pin them, the others go on deciding; report what it costs."""
    members = state.contact.history.cycle_members(out.active) if out.changes else None
    if members is not None and members.any():
        state.contact.pinning.pin(members, out.active)
        log.warning("rolling %2d: the contact set cycles (%d points flip); pinned from here", it, members.sum())


def choose_integrator(march, rel, opts):
    """rk4 while far from convergence and stable; once rk4 has handed over, implicit to the end (on a coarse
    mesh the two integrators' answers differ by more than explicit_until, and switching back would cycle).
    A warm start marches implicitly first and may still hand to rk4 if it lands far away; where rk4 is not
    allowed (a friction stage, a warm step in κ: ``iteration.start_loop``, ``next_stage``) the march is
    implicit throughout.  ``opts``: the ``RollingOptions``."""
    explicit = opts.integrator == "implicit" and rel > opts.explicit_until > 0 and march.rk4_allowed
    if not explicit and march.next_integrator == "rk4":
        march.rk4_allowed = False  # rk4 hands over once
    march.next_integrator = "rk4" if explicit else opts.integrator


def balanced(model, out, law):
    """The load, the axle torque (unless a slip is prescribed) and a ring's periodicity met at ``out``."""
    target = model.operation.load
    torque_met = law.slip is not None or abs(out.torque - law.torque) < 1e-6 * target * model.tire.outer_radius
    return (
        abs(out.load_error) < 1e-6 * target
        and torque_met
        and out.info.get("periodicity_error", 0.0) < model.rolling.tolerance
    )


def diverged(model, out, it):
    """The reason the iteration diverged at ``out`` (not finite, or moved past the rubber's thickness), or None."""
    thickness = model.tire.outer_radius - model.tire.inner_radius
    largest = np.abs(out.u).max()
    if np.all(np.isfinite(out.z)) and largest <= thickness:  # (a NaN fails the comparison)
        return None
    if np.isfinite(out.z[0]) and not out.info.get("rk4_stability_exceeded"):
        check_approach(model, float(out.z[0]))  # a load that bottoms the tire out is named as such
    return (
        f"the iteration diverged at iteration {it}: displacement {largest:.3g} mm against a rubber "
        f"thickness of {thickness:g} mm"
    )

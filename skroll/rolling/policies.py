"""The named policies of the outer iteration (docs/model.md §8): the continuation stage, the integrator,
the pinning of a cycling contact set, and when the iteration has diverged or met its conditions."""

import logging
from dataclasses import replace

import numpy as np

from ..checks.scope import check_approach
from ..numerics import friction
from ..numerics.accelerate import ROUNDOFF
from ..numerics.active_set import ContactPinning, SetHistory
from ..numerics.material import relaxation_rate
from ..numerics.rows import RK4_STABILITY_LIMIT
from ..numerics.tensor import deviator, to_cylindrical

log = logging.getLogger("skroll.rolling")

# rk4 starts only where the step stiffness h·λ estimated before the march, the material entering at rest
# (``rk4_step_stiffness``), is at most this multiple of rk4's limit.  The estimate is exact for a linear flow
# (m = n = 0) and 2.6–3.6 times the march's own h·λ on the paper's rubber (3.24 against 0.89 on the default
# scene, 6.02 against 2.3 on its 16 × 3 × 2 ring), so there rk4 is still tried near its limit and judged by
# its own flag; a linear flow's rk4 march past the limit is redone, and left a finite ring state up to
# h·λ = 12 (overflow from 20: "residual nan") (docs/numerics.md#outer-iteration-rk4-start-and-stop-rule)
RK4_START_FACTOR = 2.5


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


def choose_integrator(march, rel, opts, u=None):
    """rk4 while far from convergence and stable; once rk4 has handed over, implicit to the end (on a coarse
    mesh the two integrators' answers differ by more than explicit_until, and switching back would cycle).
    A warm start marches implicitly first and may still hand to rk4 if it lands far away; where rk4 is not
    allowed (a friction stage, a warm step in κ: ``iteration.start_loop``, ``next_stage``) the march is
    implicit throughout.  ``opts``: the ``RollingOptions``.  Before the first march, at the displacement
    ``u``, the start is chosen from the flow stiffness: an estimated h·λ (``rk4_step_stiffness``) past
    ``RK4_START_FACTOR`` times rk4's limit starts implicitly (such a march amplifies, and an overflowed one
    poisons what it hands on: a ring's end state); later rk4 marches are judged by their own flag."""
    explicit = opts.integrator == "implicit" and rel > opts.explicit_until > 0 and march.rk4_allowed
    if explicit and u is not None and not any(march.counts.values()):
        stiffness = rk4_step_stiffness(march, u)
        if not stiffness <= RK4_START_FACTOR * RK4_STABILITY_LIMIT:  # (NaN too)
            log.info("rolling: the flow is too stiff for rk4 steps (h·λ up to %.3g > %.4g): implicit from the "
                     "start", stiffness, RK4_START_FACTOR * RK4_STABILITY_LIMIT)  # fmt: skip
            explicit = march.rk4_allowed = False
    if not explicit and march.next_integrator == "rk4":
        march.rk4_allowed = False  # rk4 hands over once
    march.next_integrator = "rk4" if explicit else opts.integrator


def rk4_step_stiffness(march, u):
    """max h·λ of an rk4 march at the displacement u with the material entering at rest: the flow stiffness λ
    (``material.relaxation_rate``) at the strain of u and e^v = 0, times the longer step next to each point
    (the measure ``rows.march`` reports).  6 ms on the default mesh."""
    disc = march.disc
    pts = disc.points
    e = to_cylindrical(deviator(disc.strain(u)), pts.phi)[:, pts.rows]
    h = np.diff(pts.phi[pts.rows], axis=1)
    step = np.maximum(np.concatenate([h[:, :1], h], axis=1), np.concatenate([h, h[:, -1:]], axis=1))
    rubber, b = march.rubber, np.asarray(march.rubber.b_over_omega)
    if b.ndim:  # one B/ω per row
        rubber = replace(rubber, b_over_omega=b[:, None])
    with np.errstate(all="ignore"):
        return float(np.max(step * relaxation_rate(e, np.zeros_like(e), rubber)))


def balanced(model, out, law):
    """The load, the axle torque (unless a slip is prescribed) and a ring's periodicity met at ``out``."""
    target = model.operation.load
    torque_met = law.slip is not None or abs(out.torque - law.torque) < 1e-6 * target * model.tire.outer_radius
    return abs(out.load_error) < 1e-6 * target and torque_met and periodic(out, model.rolling.tolerance)


def periodic(out, tolerance):
    """A ring's viscous strain periodic at ``out``: its end-state mismatch (relative to max |e^v|) below the
    tolerance, or, absolute, at rounding level of the strain (an elastic rubber's e^v is rounding noise,
    1e-16, and so is its relative mismatch, 0.05–0.1: docs/numerics.md#outer-iteration-rk4-start-and-stop-rule)."""
    mismatch = out.info.get("periodicity_error", 0.0)
    if mismatch < tolerance:
        return True
    return mismatch * np.abs(out.ev).max() <= ROUNDOFF * np.abs(out.e).max()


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

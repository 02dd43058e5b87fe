"""The outer fixed point of a rolling solve (docs/model.md §8): iterate, accelerate, stop.

``outer_iteration`` runs the continuation stages (adhesion, then μ) of one attempt from one start:
each iteration marches e^v and solves the frozen set (``step.iterate``), is accelerated by
Anderson while the map holds (``accelerate``), and stops on the estimated error once the contact set
and the stick/slip partition hold and the conditions are met (``policies``).
"""

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..numerics import traction
from ..numerics.accelerate import Anderson, contraction_bound, estimated_error, small_enough
from ..numerics.active_set import NotConverged, Start, not_converged, rubber_key
from ..numerics.material import instantaneous_shear_modulus
from ..numerics.traction import final_march, friction_stages
from ..post import rolling_result
from .policies import balanced, choose_integrator, diverged, next_stage, pin_cycles, repin
from .state import ALONG_SLIDING, Iterate, setup
from .step import iterate

log = logging.getLogger("skroll.rolling")


class RollingNotConverged(NotConverged):
    """The rolling fixed point did not converge; ``history`` holds its residuals."""


@dataclass
class Loop:
    """The outer iteration's bookkeeping: the iterate x, the last ``Iterate``, its relative change and
    estimated error, whether the map held, the stages left and where this one started.  A struct."""

    x: np.ndarray | None
    stages: list
    anderson: Anderson
    rel: float
    history: list = field(default_factory=list)
    out: Iterate = None
    remaining: float = math.inf
    same_map: bool = False
    stage_start: int = 0


def outer_iteration(model, disc, start, t_start, law, flow_factor=None, tangent=None, along=ALONG_SLIDING[0]):
    """One attempt of the rolling solve of ``model`` on ``disc`` from ``start`` (a ``Start`` or None), with
    the friction ``tangent`` and the share ``along`` of the tire's stiffness along a slide; a ``Result``."""
    ops, state = setup(model, disc, start, law, flow_factor)
    state.friction.tangent, state.friction.along = tangent or traction.FRICTION_TANGENTS[0], along
    opts = model.rolling
    loop = start_loop(state, start, law, opts)
    converged, reason = False, None
    for it in range(1, opts.max_iterations * (1 + len(loop.stages)) + 1):
        if it - loop.stage_start > opts.max_iterations:
            reason = (
                f"not converged after rolling.max_iterations = {opts.max_iterations} iterations at "
                f"contact.friction_coefficient = {state.friction.mu:g} (last relative displacement change "
                f"{loop.history[-1]['displacement_change']:.2e}, stick/slip changes {loop.out.slip_changes})"
            )
            break
        advance(ops, state, loop, it)
        reason = diverged(model, loop.out, it)
        if reason and math.isfinite(state.friction.mu) and state.friction.along < ALONG_SLIDING[-1]:
            # the near-Newton step of a sliding patch overshot: again from the start, damped along the slide
            log.warning("rolling %2d: the friction stage diverged; solving again from the start with the tire's "
                        "full stiffness along the sliding direction", it)  # fmt: skip
            return outer_iteration(model, disc, start, t_start, law, flow_factor, tangent, ALONG_SLIDING[-1])
        if reason:
            break
        verdict = settle(ops, state, loop, it)
        if verdict == "converged":
            converged = True
            break
        if verdict != "next stage":
            go_on(state, loop, it)
    else:
        reason = (
            f"not converged after rolling.max_iterations = {opts.max_iterations} iterations "
            f"(last relative displacement change {loop.history[-1]['displacement_change']:.2e})"
        )
    if not converged:
        reason = failure(reason, loop.out, opts, loop.history)
    return finish(ops, state, loop.out, converged, reason, loop.history, it, t_start)


def start_loop(state, start, law, opts):
    """The bookkeeping of a new attempt, its first stage set on ``state``; a warm start marches implicitly first."""
    loop = Loop(x=None if start is None else start.x, stages=friction_stages(law.mu),  # adhesion first, then μ
                anderson=Anderson(opts.anderson_depth), rel=1.0 if start is None else 0.0)  # fmt: skip
    if start is not None:  # near its answer: implicit from its first march (an rk4 march would jump off it)
        state.march.next_integrator = opts.integrator
        # a step in κ implicit throughout: in adhesion its exit is bistable, and rk4 iterations changed the state met
        state.march.rk4_allowed = law.slip is None
    if start is not None and law.slip is not None:  # a step in κ from a friction state: friction alone
        loop.stages = loop.stages[-1:]
    state.friction.mu = loop.stages.pop(0)
    return loop


def advance(ops, state, loop, it):
    """One iteration from ``loop.x``: the integrator, the new iterate, its change and estimated error, logged."""
    opts, x = ops.model.rolling, loop.x
    choose_integrator(state.march, loop.rel, opts, None if x is None else x[: ops.disc.n_dofs])
    previous_map = loop.out.info.get("integrator") if loop.out is not None else None
    out = iterate(ops, state, x)
    rel_prev, loop.rel = loop.rel, relative_change(out.u, x, ops.disc.n_dofs)
    loop.same_map = it > 1 and not (
        out.changes
        or out.slip_changes
        or x.size != out.x.size
        or (previous_map is not None and out.info.get("integrator") != previous_map)
    )
    loop.remaining = estimated_error(loop.rel, rel_prev, loop.same_map)[1]
    loop.out = out
    loop.history.append(record(it, loop.rel, loop.remaining, out, opts.integrator))


def settle(ops, state, loop, it):
    """ "converged", "next stage" (the stage met, the next one set up) or "" (go on) after an iteration."""
    out, opts = loop.out, ops.model.rolling
    # no contraction measured: the a-priori bound, where it is exact (0: an elastic or non-flowing rubber, the
    # map constant); G*/(G + G*) for a flowing one let warm starts stop short (a heat solve's flow factor
    # 2.6e-3 off its fixed point against 1.9e-4, a warm calibration off its cold fit)
    bound = contraction_bound(ops.rubber)
    prior = 0.0 if not loop.same_map and bound == 0.0 else None
    converged = (
        loop.x is not None
        and out.changes == 0
        and out.slip_changes == 0
        and small_enough(loop.rel, loop.remaining, opts.tolerance, prior)
    )
    if converged and state.contact.pinning.pinned is not None and repin(ops, state, out):
        return ""  # the pinned points had the wrong member of their cycle: on with another
    if converged and balanced(ops.model, out, ops.law) and out.info["integrator"] == opts.integrator:
        if not loop.stages:
            return "converged"
        loop.stage_start, loop.x, loop.rel = next_stage(state, loop.stages, it), out.x, 1.0
        loop.anderson.reset()
        return "next stage"
    return ""


def go_on(state, loop, it):
    """The next x: the new iterate where the map changed (active set, tread lines, integrator), else Anderson's."""
    out = loop.out
    pin_cycles(state, out, it)
    if not loop.same_map:
        loop.anderson.reset()
        loop.x = out.x
    else:
        loop.x = loop.anderson.update(loop.x, out.x) if loop.x is not None else out.x


def finish(ops, state, out, converged, reason, history, iterations, t_start):
    """The result of the last iterate, with its timings and what a later solve can start from."""
    state.timing.update(
        row_integration_s=state.march.seconds,
        setup_s=state.contact.system.setup_s,
        solve_s=state.contact.system.solve_s,
        total_s=time.perf_counter() - t_start,
    )
    if ops.law.friction:
        out.friction = final_march(ops, state, out)
    result = rolling_result(ops, state, out, converged, reason, history, iterations)
    r = ops.rubber
    operators = (rubber_key((r.bulk_modulus, instantaneous_shear_modulus(r))), ops.K, ops.assemble)
    system = state.contact.system.handover()
    return result.but(
        start=Start("rolling", ops.disc, operators, system, state.contact.active, out.x, state.march.ev_last)
    )


def failure(reason, out, opts, history):
    """The reason a solve failed, with the rk4 diagnosis; raised, or returned when the result is kept."""
    if opts.integrator == "rk4" and out.info.get("rk4_stability_exceeded"):
        reason += (
            f"; rk4 steps exceeded their stability limit (max h·λ = {out.info['max_step_stiffness']:.3g}"
            ' near or past 2.785): use rolling.integrator = "implicit" or a finer φ mesh'
        )
    not_converged(RollingNotConverged, f"rolling solve failed: {reason}", history, opts.keep_unconverged)
    return reason


def relative_change(u, x, n):
    """max |u − u(x)| / max |u| (x None: from rest)."""
    change = np.abs(u - (x[:n] if x is not None else 0.0)).max()
    return change / max(np.abs(u).max(), 1e-300)


def record(it, rel, remaining, out, integrator):
    """The history row of an iteration (results.json ``solver.history``), logged."""
    log.info(
        "rolling %2d: du %.2e, |F1 - target| %.2e N, |M_t| %.2e Nmm, active changes %d, stick/slip changes %d, "
        "F_R %.6g N%s",
        it, rel, abs(out.load_error), abs(out.torque), out.changes, out.slip_changes, out.rolling_resistance,
        " (rk4 march)" if out.info.get("integrator", integrator) != integrator else "",
    )  # fmt: skip
    return {
        "iteration": it,
        "displacement_change": float(rel),
        "estimated_error": float(remaining) if math.isfinite(remaining) else None,
        "load_error_N": out.load_error,
        "axle_torque_Nmm": out.torque,
        "active_set_changes": out.changes,
        "stick_slip_changes": out.slip_changes,
        "rolling_resistance_N": out.rolling_resistance,
    }

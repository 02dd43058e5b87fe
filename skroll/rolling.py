"""Free steady rolling of the viscoelastic tire on the drum (docs/model.md §2–§6, the algorithm §8).

One outer iteration, for the state x = (u, z) of the previous one, z = (u0, s, c_l, d_l):

1. strains at the points, in cylindrical components, marched along the point rows
   to the viscous strain e^v (``rows``);
2. the active set Ω_c = {g° − u_n > 0} and, per tread line, the entry angle φ0
   (``closure.entry_points``);
3. with Ω_c and e^v frozen the problem is linear, A u = r_a + Σ_j z_j r_j with

       A   = K(G + G*) + Cᵀ Wn C + T2ᵀ Wt T2 + T3ᵀ Wt T3,
       r_a = Cᵀ Wn g_shape + Bᵀ (dx 2G* e^v),  r_u0 = Cᵀ Wn,
       r_s = T2ᵀ Wt (φ − φ0),  r_c_l = T2ᵀ Wt 1_l,  r_d_l = T3ᵀ Wt 1_l,

   so u = u_a + U z, and z meets the load F1 = target, the torque M_t = 0 (lever
   arms of the previous iterate) and the closures c_l = u2(φ0_l), d_l = u3(φ0_l)
   (``closure.bordered_solve``).  A changes only with Ω_c, on one sparsity pattern;
   while Ω_c holds, the columns of U are reused (u_s = A⁻¹ T2ᵀ Wt φ − Σ_l φ0_l u_c_l)
   and an iteration costs one solve.  The start (u = 0, e^v = 0) takes c = d = 0 and
   solves for u0 and s only;
4. Anderson acceleration of x, stopped on its estimated error (``accelerate``).

With the implicit integrator, the iterations far from convergence (relative change
above ``rolling.explicit_until``) march with rk4 while rk4 stays inside its stability
interval (else the march is redone implicitly, and implicit it stays); the iterations
that decide convergence are implicit, so the converged state is the implicit one.
"""

import contextlib
import logging
import math
import time
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from .checks.scope import ScopeError, check_approach, check_contact, check_penalties
from .numerics import energy, friction, traction
from .numerics.accelerate import Anderson, estimated_error, small_enough
from .numerics.active_set import (
    ContactPinning,
    ContactSystem,
    NotConverged,
    SetHistory,
    Start,
    initial_active_set,
    not_converged,
    rubber_key,
    stiffness_and_assembly,
    usable_start,
)
from .numerics.closure import bordered_solve, entry_points, rolling_conditions
from .numerics.discretize import Discretization, for_scene
from .numerics.linsolve import pardiso_threads
from .numerics.material import Rubber
from .numerics.tensor import to_cartesian
from .numerics.traction import TangentialLaw, final_march, friction_stages, friction_weights, tractions
from .numerics.viscous import ViscousMarch
from .post import Result, rolling_result
from .scene import validate

log = logging.getLogger(__name__)

# PARDISO on one thread below this size (docs/numerics.md#pardiso-threads)
SINGLE_THREAD_MAX_DOFS = 30_000
# the share of the tire's own stiffness (diag K) a sliding point's tangent gets along its sliding
# direction: the first (a near-Newton step); if that diverges, the solve again with the last (damped)
# (docs/model.md §9.3, benchmarks/results/friction_tangent.md)
ALONG_SLIDING = (0.25, 1.0)
# the largest step in slip ratio between two solves of a prescribed κ (docs/model.md §9.7)
SLIP_RATIO_STEP = 0.02
SLIP_RATIO_MAX_STEP = 0.05


class RollingNotConverged(NotConverged):
    """The rolling fixed point did not converge; ``history`` holds its residuals."""


@dataclass(frozen=True)
class RollingOperators:
    """What stays fixed through the outer iteration: the scene's rubber, K(G + G*) and the penalty assembly."""

    scene: dict
    disc: object
    rubber: Rubber
    K: object
    assemble: object  # weights (Wn, Wt[, Wt]) → A, on one sparsity pattern
    axial_closure: bool  # d_l = u3(φ0_l) too (not in plane strain)
    law: "TangentialLaw" = None  # friction, slip angle and the longitudinal condition (docs/model.md §9)

    @cached_property
    def stacked_tangential(self):
        """The tangential operators stacked as the friction coupling's gaps are: (T2; T3), or T2 in plane strain."""
        tread = self.disc.tread
        return sp.vstack([tread.T2, tread.T3]).tocsr() if self.axial_closure else tread.T2

    @cached_property
    def tread_stiffness(self):
        """The tire's own stiffness under each tread point along e2, diag(K) there per unit area (MPa/mm)."""
        tread = self.disc.tread
        k = abs(tread.T2).power(2) @ self.K.diagonal()
        with np.errstate(divide="ignore"):
            return np.where(tread.w > 0, k / np.maximum(tread.w, 1e-300), np.inf).reshape(tread.phi.shape)


@dataclass
class RollingState:
    """What the outer iteration changes: contact set, factorization, closure columns, the march, timings."""

    active: np.ndarray
    system: ContactSystem
    history: SetHistory = field(default_factory=SetHistory)
    lines: np.ndarray = None  # tread lines in contact, for which ``columns`` hold
    columns: np.ndarray = None  # A⁻¹ [r_u0, T2ᵀ Wt φ, r_c_l, r_d_l] of the current set
    pinning: ContactPinning = field(default_factory=ContactPinning)  # the points of the set's cycles, kept
    slip: friction.SlipState = field(default_factory=friction.SlipState)  # stick/slip partitions met
    sliding: np.ndarray = None  # the last march's partition
    coupling: tuple = None  # (Q2, Q3) the upstream coupling of the friction tangent, or None
    solve: object = None  # A⁻¹ of the current matrix with its coupling
    weights: tuple = None  # (W2, W3) the current matrix was factorized with (friction)
    tangent: str = "consistent"  # the friction stage's linearization (traction.FRICTION_TANGENTS)
    along: float = ALONG_SLIDING[0]  # of the tire's stiffness, a sliding point's tangent along its direction
    linearization: tuple = None  # (partition, W2, W3, Q) of the friction stage, kept while it holds
    slide_direction: np.ndarray = None  # the last march's sliding directions (2, n_lines, n_along)
    reversed: np.ndarray = None  # the points whose sliding direction reversed at the last march
    mu: float = math.inf  # the friction coefficient of the current continuation stage
    march: ViscousMarch = None  # e^v(u), with its integrator choice and the ring's end state
    timing: dict = field(default_factory=dict)


@dataclass
class Iterate:
    """One outer iteration's new (u, z) and what was seen on the way."""

    u: np.ndarray
    z: np.ndarray
    changes: int
    active: np.ndarray
    e: np.ndarray
    ev: np.ndarray
    info: dict
    p_n: np.ndarray
    p_t2: np.ndarray
    load_error: float
    torque: float
    rolling_resistance: float
    p_t3: np.ndarray = None
    slip_changes: int = 0
    friction: dict = None  # the final Coulomb march and its zones (``final_march``)

    @property
    def x(self):
        return np.concatenate([self.u, self.z])


def solve_rolling(
    scene: dict,
    disc: Discretization | None = None,
    start: Result | Start | None = None,
    force: bool = False,
    flow_factor: np.ndarray | None = None,
) -> Result:
    """Free steady rolling of a validated scene; returns a ``Result``.

    ``start``: an earlier result (or its ``.start``) on the same geometry to start from:
    its displacement, approach, slip and contact set, its stiffness when the moduli are
    the same, and its factorization's symbolic analysis.  The answer is the cold
    solve's to the rolling tolerance; a warm start that fails is redone cold (logged).
    ``force``: build a mesh the size guard (``skroll.checks.size``) would refuse.  ``flow_factor``:
    (n_points,) factors of B/ω at the quadrature points, constant along each point row (the
    thermal coupling's 1/a_T(T) at the rows' (r, x3)); None: 1.
    """
    t_start = time.perf_counter()
    scene = validate(scene)  # a scene edited after load_scene is checked again
    check_penalties(scene)
    if scene["operation"]["drive"] == "slip_ratio":
        return _solve_slip_ratio(scene, disc, start, t_start, flow_factor)
    return _solve_prescribed(scene, disc, start, t_start, TangentialLaw.from_scene(scene), force, flow_factor)


def _solve_prescribed(scene, disc, start, t_start, law, force=False, flow_factor=None):
    start = usable_start(start, scene, "rolling")
    disc = for_scene(scene, start.disc if start is not None and disc is None else disc, "roll", force)
    with _threads_for(disc):
        return _solve_warm_or_cold(scene, disc, start, t_start, law, flow_factor)


def _threads_for(disc):
    """PARDISO single-threaded below ``SINGLE_THREAD_MAX_DOFS``: its idle OpenMP worker would slow the march
    (linsolve.pardiso_threads)."""
    return pardiso_threads(1) if disc.n_dofs < SINGLE_THREAD_MAX_DOFS else contextlib.nullcontext()


def _solve_slip_ratio(scene, disc, start, t_start, flow_factor):
    """A prescribed slip ratio κ (docs/model.md §9.5, §9.7): free rolling of the same scene gives
    R_e = R0 + s_free, then s = R_e/(1 + κ) − R0 is prescribed, reached from free rolling in steps
    in κ (``SLIP_RATIO_STEP`` first, grown by half after a step that converges, halved after one
    that does not), each warm-started from the last, friction on."""
    R0, kappa = scene["tire"]["outer_radius"], scene["operation"]["slip_ratio"]
    along = _same_but_slip_ratio(start, scene, flow_factor)
    if along is not None:  # a point of the same slip curve: go on from its κ and R_e
        reached, result = along["traction"]["slip_ratio"], along
        effective, free_F_R = (along["traction"][k] for k in ("effective_radius_mm", "free_rolling_resistance_N"))
    else:
        free_scene = {k: dict(v) for k, v in scene.items()}
        free_scene["operation"].update(drive="free", slip_ratio=0.0)
        result = solve_rolling(free_scene, disc, start, flow_factor=flow_factor)
        reached, effective = 0.0, R0 + result["rolling"]["slip_mm_per_rad"]
        free_F_R = result["rolling"]["rolling_resistance_N"]
    step, kept = SLIP_RATIO_STEP, None  # kept: an unconverged solve at κ itself (rolling.keep_unconverged)
    while reached != kappa:
        k = kappa if abs(kappa - reached) <= step else reached + math.copysign(step, kappa)
        step_scene = {key: dict(v) for key, v in scene.items()}
        step_scene["operation"]["slip_ratio"] = k
        law = TangentialLaw.from_scene(step_scene, slip=effective / (1.0 + k) - R0)
        try:
            with _threads_for(result.start.disc):
                trial = _solve(step_scene, result.start.disc, result.start, t_start, law, flow_factor)
            if not trial["converged"]:  # the last step too: smaller steps may get there
                kept = trial if k == kappa else kept
                raise RollingNotConverged(trial["reason"])
        except (NotConverged, ScopeError) as err:
            step = min(step, abs(k - reached)) / 2  # (a step longer than the one tried would try it again)
            if step < SLIP_RATIO_STEP / 16 and kept is not None:
                result = kept  # returned unconverged and marked, as asked
                break
            if step < SLIP_RATIO_STEP / 16:
                raise RollingNotConverged(
                    f"rolling solve failed: operation.slip_ratio = {kappa:g} not reached: the step from "
                    f"{reached:.4g} to {k:.4g} did not converge ({err})"
                ) from err
            log.warning("rolling: slip ratio %.4g not reached from %.4g; a smaller step", k, reached)
            continue
        log.info("rolling: slip ratio %.4g of %.4g reached", k, kappa)
        reached, result, step = k, trial, min(1.5 * step, SLIP_RATIO_MAX_STEP)
    result.summary["traction"]["effective_radius_mm"] = effective
    result.summary["traction"]["free_rolling_resistance_N"] = free_F_R
    return result


def _same_but_slip_ratio(start, scene, flow_factor):
    """``start`` if it is a converged slip-ratio result of this scene but for operation.slip_ratio, else None."""
    summary = getattr(start, "summary", None)
    if flow_factor is not None or not summary or not summary.get("converged") or "scene" not in summary:
        return None
    if "effective_radius_mm" not in summary.get("traction", {}):
        return None

    def masked(sc):
        return {k: ({**v, "slip_ratio": None} if k == "operation" else v) for k, v in sc.items()}

    return start if masked(summary["scene"]) == masked(scene) else None


def _solve_warm_or_cold(scene, disc, start, t_start, law, flow_factor):
    """The solve from ``start``, else from rest; with friction, with each linearization in turn until one converges.

    An attempt that does not converge, raised or returned marked (``rolling.keep_unconverged``), hands over
    to the next: the warm start to a cold one, the consistent linearization to the initial one.  When all
    fail, the last one's error is raised, or its result returned marked.
    """
    tangents = traction.FRICTION_TANGENTS if law.friction else traction.FRICTION_TANGENTS[:1]
    attempts = ([(start, tangents[0])] if start is not None else []) + [(None, t) for t in tangents]
    for i, (begin, tangent) in enumerate(attempts):
        last = i == len(attempts) - 1
        try:
            result = _solve(scene, disc, begin, t_start, law, flow_factor, tangent)
        except (NotConverged, ScopeError) as err:
            if last or (isinstance(err, ScopeError) and begin is None):
                raise
            reason = err
        else:
            if result["converged"] or last:
                return result
            reason = result["reason"]
        if begin is not None:
            log.warning("rolling: the warm start did not converge (%s); solving again from rest", reason)
        else:
            log.warning(
                "rolling: the friction stage did not converge with the %s linearization (%s); again with %s",
                tangent, reason, attempts[i + 1][1],
            )  # fmt: skip


def rubber_of(scene, disc, flow_factor=None):
    """The scene's rubber, its B/ω scaled point by point by flow_factor ((n_points,), > 0, row-wise constant)."""
    rubber = Rubber.from_scene(scene)
    if flow_factor is None:
        return rubber
    f = np.asarray(flow_factor, dtype=float)
    rows = disc.points.rows
    if f.shape != disc.points.phi.shape or not np.all(f > 0) or not np.all(f[rows] == f[rows[:, :1]]):
        raise ValueError("flow_factor must be positive, one value per quadrature point, constant along each point row")
    return replace(rubber, b_over_omega=rubber.b_over_omega * f)


def _setup(scene, disc, start, law, flow_factor=None):
    t = time.perf_counter()
    rubber = rubber_of(scene, disc, flow_factor)
    G = rubber.shear_modulus + rubber.viscous_shear_modulus
    axial = not disc.sector.plane_strain
    K, assemble = stiffness_and_assembly(disc, rubber.bulk_modulus, G, [disc.tread.T2] + [disc.tread.T3] * axial, start)
    t_asm = time.perf_counter()
    disc.strain(np.zeros(disc.n_dofs))  # the shape-function gradients, once
    ops = RollingOperators(scene, disc, rubber, K, assemble, axial, law)
    state = RollingState(
        active=initial_active_set(disc) if start is None else start.active,
        system=ContactSystem(disc, scene, None if start is None else start.system),
        march=ViscousMarch(disc, rubber, scene["rolling"]["integrator"]),
    )
    if start is not None:
        state.march.ev_last = start.ev_last
    state.timing = {
        "assembly_s": t_asm - t,
        "operators_s": time.perf_counter() - t_asm,
        "setup_s": 0.0,
        "solve_s": 0.0,
        "row_integration_s": 0.0,
    }
    return ops, state


def _solve(scene, disc, start, t_start, law, flow_factor=None, tangent=None, along=ALONG_SLIDING[0]):
    ops, state = _setup(scene, disc, start, law, flow_factor)
    state.tangent, state.along = tangent or traction.FRICTION_TANGENTS[0], along
    opts = scene["rolling"]
    anderson, history = Anderson(opts["anderson_depth"]), []
    x = None if start is None else start.x
    out, rel, converged, reason = None, 1.0 if start is None else 0.0, False, None
    if start is not None:  # near its answer: implicit from its first march (an rk4 march would jump off it)
        state.march.next_integrator = opts["integrator"]
        # a step in κ implicit throughout: in adhesion its exit is bistable, and rk4 iterations changed the state met
        state.march.rk4_allowed = law.slip is None
    stages = friction_stages(law.mu)  # adhesion first, then μ (docs/model.md §9.6)
    if start is not None and law.slip is not None:  # a step in κ from a friction state: friction alone
        stages = stages[-1:]
    state.mu = stages.pop(0)
    stage_start = 0
    for it in range(1, opts["max_iterations"] * (1 + len(stages)) + 1):
        if it - stage_start > opts["max_iterations"]:
            reason = (
                f"not converged after rolling.max_iterations = {opts['max_iterations']} iterations at "
                f"contact.friction_coefficient = {state.mu:g} (last relative displacement change "
                f"{history[-1]['displacement_change']:.2e}, stick/slip changes {out.slip_changes})"
            )
            break
        _choose_integrator(state.march, rel, opts)
        previous_map = out.info.get("integrator") if out is not None else None
        out = _iterate(ops, state, x)
        rel_prev, rel = rel, _relative_change(out.u, x, disc.n_dofs)
        same_map = it > 1 and not (
            out.changes
            or out.slip_changes
            or x.size != out.x.size
            or (previous_map is not None and out.info.get("integrator") != previous_map)
        )
        remaining = estimated_error(rel, rel_prev, same_map)[1]
        history.append(_record(it, rel, remaining, out, opts["integrator"]))
        reason = _diverged(out, it, scene)
        if reason and math.isfinite(state.mu) and state.along < ALONG_SLIDING[-1]:
            # the near-Newton step of a sliding patch overshot: again from the start, damped along the slide
            log.warning("rolling %2d: the friction stage diverged; solving again from the start with the tire's "
                        "full stiffness along the sliding direction", it)  # fmt: skip
            return _solve(scene, disc, start, t_start, law, flow_factor, tangent, ALONG_SLIDING[-1])
        if reason:
            break
        converged = (
            x is not None
            and out.changes == 0
            and out.slip_changes == 0
            and small_enough(rel, remaining, opts["tolerance"])
        )
        if converged and state.pinning.pinned is not None and _repin(ops, state, out):
            converged = False  # the pinned points had the wrong member of their cycle: on with another
        elif converged and _balanced(out, scene, law) and out.info["integrator"] == opts["integrator"]:
            if not stages:
                break
            stage_start, x, rel, converged = _next_stage(state, stages, it), out.x, 1.0, False
            anderson.reset()
            continue
        converged = False
        members = state.history.cycle_members(out.active) if out.changes else None
        if members is not None and members.any():
            # a few points flip in and out for ever: pin them, the others go on deciding; report what it costs
            state.pinning.pin(members, out.active)
            log.warning("rolling %2d: the contact set cycles (%d points flip); pinned from here", it, members.sum())
        if not same_map:  # the map changed (active set, tread lines, integrator): restart the acceleration
            anderson.reset()
            x = out.x
        else:
            x = anderson.update(x, out.x) if x is not None else out.x
    else:
        reason = (
            f"not converged after rolling.max_iterations = {opts['max_iterations']} iterations "
            f"(last relative displacement change {history[-1]['displacement_change']:.2e})"
        )
    if not converged:
        reason = _failure(reason, out, opts, history)
    return _finish(ops, state, out, converged, reason, history, it, t_start)


def _finish(ops, state, out, converged, reason, history, iterations, t_start):
    """The result of the last iterate, with its timings and what a later solve can start from."""
    state.timing.update(
        row_integration_s=state.march.seconds,
        setup_s=state.system.setup_s,
        solve_s=state.system.solve_s,
        total_s=time.perf_counter() - t_start,
    )
    if ops.law.friction:
        out.friction = final_march(ops, state, out)
    result = rolling_result(ops, state, out, converged, reason, history, iterations)
    r = ops.rubber
    operators = (rubber_key((r.bulk_modulus, r.shear_modulus + r.viscous_shear_modulus)), ops.K, ops.assemble)
    system = state.system.handover()
    result.start = Start("rolling", ops.disc, operators, system, state.active, out.x, state.march.ev_last)
    return result


def _next_stage(state, stages, it):
    """Move to the next continuation stage: friction from the converged state of the last; its first iteration."""
    log.info("rolling %2d: stage mu = %g converged; mu = %g from here", it, state.mu, stages[0])
    state.mu = stages.pop(0)
    state.slip, state.sliding = friction.SlipState(), None
    # implicit throughout: with rk4 iterations a warm step in κ ended 1.2 % off its Coulomb march
    state.march.rk4_allowed = False
    # the contact set decides afresh: a point with no consistent state under adhesion (a cornering
    # edge's exit) has one under Coulomb, and a pinning kept from adhesion would hold it on the wrong side
    state.pinning, state.history = ContactPinning(), SetHistory()
    return it


def _repin(ops, state, out):
    """At a converged state with pinned points: True if another pinning is to be solved for
    (``ContactPinning.retry`` with the wrong-side pressure of the state, docs/model.md §8.4)."""
    overlap = ops.disc.tread.gap_shape + out.z[0] - ops.disc.normal @ out.u
    kn = ops.scene["contact"]["normal_penalty"]
    return state.pinning.retry(out.active, overlap, kn / max(out.p_n.max(), 1e-300))


def _choose_integrator(march, rel, opts):
    """rk4 while far from convergence and stable; once rk4 has handed over, implicit to the end (on a coarse
    mesh the two integrators' answers differ by more than explicit_until, and switching back would cycle).
    A warm start marches implicitly first and may still hand to rk4 if it lands far away; where rk4 is not
    allowed (a friction stage, a warm step in κ: ``_solve``, ``_next_stage``) the march is implicit throughout."""
    explicit = opts["integrator"] == "implicit" and rel > opts["explicit_until"] > 0 and march.rk4_allowed
    if not explicit and march.next_integrator == "rk4":
        march.rk4_allowed = False  # rk4 hands over once
    march.next_integrator = "rk4" if explicit else opts["integrator"]


def _failure(reason, out, opts, history):
    """The reason a solve failed, with the rk4 diagnosis; raised, or returned when the result is kept."""
    if opts["integrator"] == "rk4" and out.info.get("rk4_stability_exceeded"):
        reason += (
            f"; rk4 steps exceeded their stability limit (max h·λ = {out.info['max_step_stiffness']:.3g}"
            ' near or past 2.785): use rolling.integrator = "implicit" or a finer φ mesh'
        )
    not_converged(RollingNotConverged, f"rolling solve failed: {reason}", history, opts["keep_unconverged"])
    return reason


def _relative_change(u, x, n):
    change = np.abs(u - (x[:n] if x is not None else 0.0)).max()
    return change / max(np.abs(u).max(), 1e-300)


def _balanced(out, scene, law):
    target = scene["operation"]["load"]
    torque_met = law.slip is not None or abs(out.torque - law.torque) < 1e-6 * target * scene["tire"]["outer_radius"]
    return (
        abs(out.load_error) < 1e-6 * target
        and torque_met
        and out.info.get("periodicity_error", 0.0) < scene["rolling"]["tolerance"]
    )


def _diverged(out, it, scene):
    thickness = scene["tire"]["outer_radius"] - scene["tire"]["inner_radius"]
    largest = np.abs(out.u).max()
    if np.all(np.isfinite(out.z)) and largest <= thickness:  # (a NaN fails the comparison)
        return None
    if np.isfinite(out.z[0]) and not out.info.get("rk4_stability_exceeded"):
        check_approach(scene, float(out.z[0]))  # a load that bottoms the tire out is named as such
    return (
        f"the iteration diverged at iteration {it}: displacement {largest:.3g} mm against a rubber "
        f"thickness of {thickness:g} mm"
    )


def _record(it, rel, remaining, out, integrator):
    log.info(
        "rolling %2d: du %.2e, |F1 - target| %.2e N, |M_t| %.2e Nmm, active changes %d, stick/slip changes %d, "
        "F_R %.6g N%s",
        it,
        rel,
        abs(out.load_error),
        abs(out.torque),
        out.changes,
        out.slip_changes,
        out.rolling_resistance,
        " (rk4 march)" if out.info.get("integrator", integrator) != integrator else "",
    )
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


def _iterate(ops, state, x):
    """One outer iteration from x = (u, z) (None: the start, u = 0, e^v = 0)."""
    disc, scene, law = ops.disc, ops.scene, ops.law
    kt = scene["contact"]["tangential_penalty"]
    R0 = scene["tire"]["outer_radius"]
    tread, C = disc.tread, disc.normal
    start = x is None
    u, e, ev, info, active, changes, phi0, E, lines, Wn, phi_rel = _frozen_contact(ops, state, x)
    W2, W3, P2, P3, Q, slip_changes = _frozen_tangential(ops, state, x, active, changes, lines, Wn, E, phi_rel)
    r_a = C.T @ (Wn * tread.gap_shape)
    if not start:
        r_a = r_a + disc.internal_force(2.0 * ops.rubber.viscous_shear_modulus * to_cartesian(ev, disc.points.phi))
    if P2 is not None:
        r_a = r_a + tread.T2.T @ P2 + (tread.T3.T @ P3 if ops.axial_closure else 0.0)
    ua, U = _frozen_set_solves(ops, state, r_a, Wn, W2, W3, phi0, phi_rel, start)
    conditions = rolling_conditions(
        disc, scene["operation"]["load"], u, Wn, W2, phi_rel, E, lines[: 0 if start else None], ops.axial_closure,
        offset=P2, torque=law.torque, slip=law.slip, coupling=Q, drift=law.tan_alpha,
    )  # fmt: skip
    z = bordered_solve(ua, U, conditions)
    if start:
        z = np.concatenate([z, np.zeros((1 + ops.axial_closure) * len(lines))])
    u_new = ua + U @ z[: U.shape[1]]
    # diagnostics from the new state, with the e^v it was solved for
    p_n = Wn * (tread.gap_shape + z[0] - C @ u_new) / np.maximum(tread.w, 1e-300)
    c_of = np.zeros(len(phi0))
    c_of[lines] = z[2 : 2 + len(lines)]
    p_t3 = None
    if P2 is None and law.tan_alpha == 0:
        p_t2 = kt * active * (z[1] * phi_rel + c_of[tread.line] - tread.T2 @ u_new)
    else:
        p_t2, p_t3 = tractions(ops, W2, W3, P2, P3, z, phi_rel, c_of, lines, u_new, Q)
    forces = energy.contact_forces(disc, p_n, p_t2, u_new)
    F_R = energy.dissipated_power(disc, info["dissipation"]) / law.travel(R0, z[1]) if not start else 0.0
    load_error = forces["load"] - scene["operation"]["load"]
    return Iterate(u_new, z, changes, active, e, ev, info, p_n, p_t2, load_error, float(forces["torque"]), F_R,
                   p_t3, slip_changes)  # fmt: skip


def _frozen_contact(ops, state, x):
    """The march of e^v at x, the contact set, the entry points and the normal weights of this iteration."""
    disc, scene = ops.disc, ops.scene
    tread, C = disc.tread, disc.normal
    start = x is None
    if start:
        u, u0 = np.zeros(disc.n_dofs), 0.01 * (scene["tire"]["outer_radius"] - scene["tire"]["inner_radius"])
        e = ev = np.zeros((6, disc.points.dx.size))
        info, active, changes = {}, state.active, 0
    else:
        u, u0 = x[: disc.n_dofs], x[disc.n_dofs]
        e, ev, info = state.march(u)
        active = tread.gap_shape + u0 - C @ u > 0
        active = state.pinning.apply(active)
        changes = int((active != state.active).sum())
    overlap = tread.gap_shape + u0 - C @ u
    if start:
        overlap = np.where(active, np.maximum(overlap, 1e-12), -1.0)
    elif state.pinning.pinned is not None:  # the entry points of the set used, pinned points included
        overlap = np.where(active, np.maximum(overlap, 1e-12), np.minimum(overlap, -1e-12))
    phi0, E = entry_points(overlap, tread.phi)
    lines = np.flatnonzero(np.isfinite(phi0))
    check_contact(disc, active)
    Wn = scene["contact"]["normal_penalty"] * tread.w * active
    phi_rel = np.where(active, tread.phi.ravel() - phi0[tread.line], 0.0)
    return u, e, ev, info, active, changes, phi0, E, lines, Wn, phi_rel


def _frozen_tangential(ops, state, x, active, changes, lines, Wn, E, phi_rel):
    """Tangential weights and offsets (adhesion, or the Coulomb march at x), and the matrix factorized for them."""
    disc, tread = ops.disc, ops.disc.tread
    start = x is None
    Wt = ops.scene["contact"]["tangential_penalty"] * tread.w * active
    W2, W3, P2, P3, Q, slip_changes = Wt, Wt, None, None, None, 0
    friction_on = math.isfinite(state.mu) and not start
    if friction_on:  # the return mapping at x, linearised (docs/model.md §9.3)
        overlap = tread.gap_shape + x[disc.n_dofs] - disc.normal @ x[: disc.n_dofs]
        W2, W3, P2, P3, Q, slip_changes = friction_weights(ops, state, x, active, overlap, E, phi_rel)
    refactor = state.lines is None or changes
    if friction_on and not refactor:
        refactor = not (np.array_equal(W2, state.weights[0]) and np.array_equal(W3, state.weights[1]))
    if refactor:  # the first iteration, a new set, or new friction weights: an update or a refactorization
        weights = (Wn, W2, W3) if ops.axial_closure else (Wn, W2)
        state.system.factorize(ops.assemble(*weights), weights, [disc.normal, tread.T2, tread.T3][: len(weights)])
        state.active, state.columns, state.weights = active, None, (W2, W3)
        if state.lines is None or changes:
            state.lines = lines
    if refactor or not _same_coupling(Q, state.coupling):
        state.columns, state.coupling, state.solve = None, Q, _coupled_solve(ops, state.system, Q)
    if not np.array_equal(lines, state.lines):
        raise ScopeError("a tread line entered or left the contact patch at a frozen active set")
    return W2, W3, P2, P3, Q, slip_changes


def _same_coupling(a, b):
    if a is b:
        return True
    if a is None or b is None:
        return a is b
    return (a != b).nnz == 0


def _coupled_solve(ops, system, Q):
    """A⁻¹ for A = A_s + Tᵀ Q T, T = (T2; T3): the upstream coupling of the friction tangent (not symmetric).

    A_s is the factorized symmetric matrix; the coupling has one column per sliding point that
    points stick after (a few per line), so Woodbury: A⁻¹ b = y − Z (I + V Z)⁻¹ V y with
    y = A_s⁻¹ b, Z = A_s⁻¹ U, U = Tᵀ Q (its nonzero columns), V = those rows of T.
    """
    if Q is None:
        return system
    T = ops.stacked_tangential
    Qc = Q[: T.shape[0], : T.shape[0]].tocsc()
    cols = np.flatnonzero(np.diff(Qc.indptr))
    U, V = (T.T @ Qc[:, cols]).toarray(), T[cols]
    Z = system(U)
    S = np.eye(U.shape[1]) + V @ Z

    def solve(b):
        y = system(b)
        return y - Z @ np.linalg.solve(S, V @ y)

    return solve


def _tangential_forces(ops, state, W2, W3):
    """f2(v), f3(v): the nodal forces Tᵀ (W g + Q g) of a gap v in e2 (or in e3) alone (N)."""
    tread, Q = ops.disc.tread, state.coupling
    T = None if Q is None else ops.stacked_tangential
    Qm = None if Q is None else Q[: T.shape[0], : T.shape[0]]  # the gaps T has (g2 alone in plane strain)
    n = tread.w.size

    def force(v, W, Top, part):
        f = Top.T @ (W * v)
        if Q is None:
            return f
        g = np.zeros(T.shape[0])
        g[part * n : (part + 1) * n] = v
        return f + T.T @ (Qm @ g)

    return (lambda v: force(v, W2, tread.T2, 0)), (lambda v: force(v, W3, tread.T3, 1))


def _frozen_set_solves(ops, state, r_a, Wn, W2, W3, phi0, phi_rel, start):
    """(u_a, U) of u = u_a + U z for the current set; U's columns are solved once per matrix.

    W2, W3: the circumferential and axial tangential weights (kt·w in adhesion).  A slip
    angle adds the drift (R0 + s) tan α φ_rel to the axial gap: tan α A⁻¹ T3ᵀ W3 φ_rel
    to the column of s and R0 times it to u_a.
    """
    C, tread = ops.disc.normal, ops.disc.tread
    system = state.solve or state.system
    f2, f3 = _tangential_forces(ops, state, W2, W3)
    tan_a, R0 = ops.law.tan_alpha, ops.scene["tire"]["outer_radius"]
    lines = state.lines
    if start:  # 3 right-hand sides instead of 2 + 2 n_lines (same iterates after it, to 1e-3 in the first change)
        r_s = f2(phi_rel)
        if tan_a:
            drift = f3(phi_rel)
            r_a, r_s = r_a + R0 * tan_a * drift, r_s + tan_a * drift
        X = system(np.column_stack([r_a, C.T @ Wn, r_s]))
        return X[:, 0], X[:, 1:]
    if state.columns is None:
        cols = [C.T @ Wn, f2(tread.phi.ravel())] + [f2((tread.line == k).astype(float)) for k in lines]
        if ops.axial_closure:
            cols += [f3((tread.line == k).astype(float)) for k in lines]
        if tan_a:
            cols.append(f3(tread.phi.ravel()))
        state.columns = system(np.column_stack(cols))
    columns, nl = state.columns, len(lines)
    us = columns[:, 1] - columns[:, 2 : 2 + nl] @ phi0[lines]
    ua = system(r_a)
    if tan_a:  # A⁻¹ T3ᵀ W3 φ_rel = A⁻¹ T3ᵀ W3 φ − Σ_l φ0_l A⁻¹ r_d_l
        drift = columns[:, -1] - columns[:, 2 + nl : 2 + 2 * nl] @ phi0[lines]
        columns = columns[:, :-1]
        us, ua = us + tan_a * drift, ua + R0 * tan_a * drift
    return ua, np.column_stack([columns[:, 0], us, columns[:, 2:]])

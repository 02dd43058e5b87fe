"""The drivers of a rolling solve: the scene resolved, the longitudinal condition (a prescribed slip ratio
reached by steps in κ from free rolling, docs/model.md §9.7) and the attempts (warm, cold, each friction
linearization in turn) of ``iteration.outer_iteration``."""

import contextlib
import logging
import math
import time
from dataclasses import replace

import numpy as np

from ..checks.scope import ScopeError, check_penalties
from ..checks.size import discretization
from ..model import Model, overflow_named, resolve
from ..numerics import traction
from ..numerics.active_set import NotConverged, Start, usable_start
from ..numerics.discretize import Discretization
from ..numerics.linsolve import pardiso_threads
from ..numerics.traction import TangentialLaw
from ..result import RollingResult, check_solve_arguments
from ..scene import check_argument
from . import iteration
from .iteration import RollingNotConverged

log = logging.getLogger("skroll.rolling")

# PARDISO on one thread below this size (docs/numerics.md#pardiso-threads)
SINGLE_THREAD_MAX_DOFS = 30_000
# the largest step in slip ratio between two solves of a prescribed κ (docs/model.md §9.7)
SLIP_RATIO_STEP = 0.02
SLIP_RATIO_MAX_STEP = 0.05


def solve_rolling(
    scene: dict | Model,
    disc: Discretization | None = None,
    start: RollingResult | Start | None = None,
    force: bool = False,
    flow_factor: np.ndarray | None = None,
) -> RollingResult:
    """Steady rolling of a scene (a dict, validated here, or a ``skroll.model.Model``); a ``RollingResult``.

    ``start``: an earlier result (or its ``.start``) on the same geometry to start from:
    its displacement, approach, slip and contact set, its stiffness when the moduli are
    the same, and its factorization's symbolic analysis.  The answer is the cold
    solve's to the rolling tolerance; a warm start that fails is redone cold (logged).
    ``force``: build a mesh the size guard (``skroll.checks.size``) would refuse.  ``flow_factor``:
    (n_points,) factors of B/ω at the quadrature points, constant along each point row (the
    thermal coupling's 1/a_T(T) at the rows' (r, x3)); None: 1.  A ``start`` or ``disc`` of another type
    is a TypeError naming it.
    """
    t_start = time.perf_counter()
    model = resolve(scene)  # a scene edited after load_scene is checked again
    check_solve_arguments(start, disc, force)
    check_argument("flow_factor", flow_factor, np.ndarray, "a numpy array of B/ω factors, one per quadrature point")
    check_penalties(model)
    with overflow_named(model, "rolling solve"):  # an overflow is a SceneError naming the scaling fields
        if model.operation.drive == "slip_ratio":
            return _solve_slip_ratio(model, disc, start, t_start, flow_factor)
        law = TangentialLaw.of(model.operation, model.contact)
        return _solve_prescribed(model, disc, start, t_start, law, force, flow_factor)


def _solve_prescribed(model, disc, start, t_start, law, force=False, flow_factor=None):
    start = usable_start(start, model.geometry, "rolling")
    disc = discretization(model, start.disc if start is not None and disc is None else disc, "roll", force)
    with _threads_for(disc):
        return _solve_warm_or_cold(model, disc, start, t_start, law, flow_factor)


def _threads_for(disc):
    """PARDISO single-threaded below ``SINGLE_THREAD_MAX_DOFS``: its idle OpenMP worker would slow the march
    (linsolve.pardiso_threads)."""
    return pardiso_threads(1) if disc.n_dofs < SINGLE_THREAD_MAX_DOFS else contextlib.nullcontext()


def _solve_slip_ratio(model, disc, start, t_start, flow_factor):
    """A prescribed slip ratio κ (docs/model.md §9.5, §9.7): free rolling of the same scene gives
    R_e = R0 + s_free, then s = R_e/(1 + κ) − R0 is prescribed, reached from free rolling in steps
    in κ (``SLIP_RATIO_STEP`` first, grown by half after a step that converges, halved after one
    that does not), each warm-started from the last, friction on."""
    R0, kappa = model.tire.outer_radius, model.operation.slip_ratio
    along = _same_but_slip_ratio(start, model, flow_factor)
    if along is not None:  # a point of the same slip curve: go on from its κ and R_e
        reached, result = along.traction.slip_ratio, along
        effective, free_F_R = along.traction.effective_radius_mm, along.traction.free_rolling_resistance_N
    else:
        free = replace(model, operation=replace(model.operation, drive="free", slip_ratio=0.0))
        result = solve_rolling(free, disc, start, flow_factor=flow_factor)
        reached, effective = 0.0, R0 + result.rolling.slip_mm_per_rad
        free_F_R = result.rolling.rolling_resistance_N
    step, kept = SLIP_RATIO_STEP, None  # kept: an unconverged solve at κ itself (rolling.keep_unconverged)
    while reached != kappa:
        k = kappa if abs(kappa - reached) <= step else reached + math.copysign(step, kappa)
        at_k = replace(model, operation=replace(model.operation, slip_ratio=k))
        law = TangentialLaw.of(at_k.operation, at_k.contact, slip=effective / (1.0 + k) - R0)
        try:
            with _threads_for(result.start.disc):
                trial = iteration.outer_iteration(at_k, result.start.disc, result.start, t_start, law, flow_factor)
            if not trial.converged:  # the last step too: smaller steps may get there
                kept = trial if k == kappa else kept
                raise RollingNotConverged(trial.reason)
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
    return result.but(
        traction=replace(result.traction, effective_radius_mm=effective, free_rolling_resistance_N=free_F_R)
    )


def _same_but_slip_ratio(start, model, flow_factor):
    """``start`` if it is a converged slip-ratio result of this model but for operation.slip_ratio, else None."""
    if flow_factor is not None or not isinstance(start, RollingResult) or not start.converged:
        return None
    if start.traction.effective_radius_mm is None:
        return None

    def masked(sc):
        return {k: ({**v, "slip_ratio": None} if k == "operation" else v) for k, v in sc.items()}

    return start if masked(start.scene) == masked(model.scene) else None


def _solve_warm_or_cold(model, disc, start, t_start, law, flow_factor):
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
            result = iteration.outer_iteration(model, disc, begin, t_start, law, flow_factor, tangent)
        except (NotConverged, ScopeError) as err:
            if last or (isinstance(err, ScopeError) and begin is None):
                raise
            reason = err
        else:
            if result.converged or last:
                return result
            reason = result.reason
        if begin is not None:
            log.warning("rolling: the warm start did not converge (%s); solving again from rest", reason)
        else:
            log.warning(
                "rolling: the friction stage did not converge with the %s linearization (%s); again with %s",
                tangent, reason, attempts[i + 1][1],
            )  # fmt: skip

"""Self-heating: the rolling solve's dissipation as the source of the section's heat problem, and the
temperature back into the rubber (docs/model.md §10).

- ``FrozenSource``: q̄(r, x3) = (1/2π) ∮ q dφ on every 3D element row, from a rolling result:
  the power the row dissipates in the sector plus the stored energy it carries out through φ+
  (which the rest of the revolution dissipates), over the row's ring volume.  Its integral is the
  whole tire's heat, P = (F_R + E_out) V (W), exactly.  At the result's displacement it is also a
  cheap model of the heat at another temperature (one viscous march, no rolling solve).
- ``steady_heating``: the fixed point T → 1/a_T(T) at the point rows → ``solve_rolling(start=
  previous, flow_factor=...)`` → q̄ → T, until T changes by less than ``thermal.tolerance``; each
  step is the fixed point of the frozen-displacement model (``model_step``, Newton).
- ``warm_up``: the implicit transient from ambient, the source refreshed by a rolling solve when
  the temperature has moved by more than ``thermal.refresh`` since the last one.

The pieces: ``skroll.thermal.film`` (film coefficients, boundary), ``skroll.thermal.coupling``
(``Coupling``), ``skroll.thermal.source`` (``FrozenSource``, ``model_step``), ``skroll.thermal.files``
(``write_heating``); this module holds the two drivers and re-exports the others' public names.

Units: the rolling side mm, N, MPa, s; the heat side SI (W, W/m³, m) and °C (``skroll.thermal.conduction``).
"""

import logging
import time
from dataclasses import dataclass

import numpy as np

from ..model import resolve
from ..result import RollingResult, check_solve_arguments
from ..scene import check_argument
from .coupling import Coupling, section_of
from .files import write_heating
from .film import boundary_of, film_coefficients, mcadams_h
from .quality import check_heat_path, warm_up_steps, with_heat_quality
from .source import MODEL_DIFFERENCE_K, MODEL_ITERATIONS, FrozenSource, model_step

#: the public names of the self-heating modules, importable from here
__all__ = [
    "CONTRACTION_GUESS",
    "INNER_TOLERANCE_MAX",
    "INNER_TOLERANCE_TRANSIENT",
    "MODEL_DIFFERENCE_K",
    "MODEL_ITERATIONS",
    "Coupling",
    "FrozenSource",
    "Heating",
    "HeatingNotConverged",
    "boundary_of",
    "film_coefficients",
    "inner_tolerance",
    "mcadams_h",
    "model_step",
    "section_of",
    "steady_heating",
    "warm_up",
    "write_heating",
]

log = logging.getLogger(__name__)

# loosest rolling tolerance of an inner solve of the steady coupling, and of a transient refresh
# (docs/model.md#104-coupling)
INNER_TOLERANCE_MAX = 1e-3
INNER_TOLERANCE_TRANSIENT = 1e-4
# contraction of the coupling assumed before one is observed (to choose the first solves' tolerance)
CONTRACTION_GUESS = 0.5


class HeatingNotConverged(RuntimeError):
    """The thermal fixed point did not converge; ``history`` holds its iterations."""

    def __init__(self, message, history):
        super().__init__(message)
        self.history = history


def _summary(c, T, q, figures, hot, cold, iterations, seconds):
    """The ``thermal`` object of results.json."""
    sec, cond = c.section, c.conduction
    k = int(np.argmax(T))
    out, source = cond.heat_out(T, q)
    P = figures["power_W"]
    return {
        "peak_temperature_C": float(T[k]),
        "peak_r_mm": float(sec.mesh.p[0, k] * 1e3),
        "peak_x3_mm": float(sec.mesh.p[1, k] * 1e3),
        "mean_temperature_C": cond.mean(T),
        "ambient_temperature_C": c.ambient,
        "heat_out_W": out,
        "heat_out_total_W": float(sum(out.values())),
        **figures,
        "source_error": abs(figures["source_integral_W"] - P) / P if P > 0 else 0.0,
        "heat_balance_error": abs(sum(out.values()) - source) / source if source > 0 else 0.0,
        "film_coefficients_W_m2K": film_coefficients(c.model),
        "rolling_resistance_cold_N": cold.rolling.rolling_resistance_N,
        "rolling_resistance_hot_N": hot.rolling.rolling_resistance_N,
        "coefficient_hot": hot.rolling.coefficient,
        "coupling_iterations": iterations,
        "wall_time_s": seconds,
        "section": {"nodes": int(sec.mesh.p.shape[1]), "cells": int(sec.mesh.nelements)},
    }


@dataclass
class Heating:
    """Outcome of ``steady_heating`` / ``warm_up``: the hot rolling result, the section temperature
    (nodal, °C), the source q̄ (W/m³ per cell), the ``thermal`` summary, the transient curve."""

    result: object
    cold: object
    T: np.ndarray
    q: np.ndarray
    thermal: dict
    coupling: Coupling
    curve: list = None


def inner_tolerance(model, change, rise):
    """The rolling tolerance worth an inner solve of the coupling: a tenth of the temperature change
    left, relative to the temperature rise (a relative error ε in F_R moves T by about ε · rise), between
    the scene's rolling.tolerance and INNER_TOLERANCE_MAX."""
    wanted = 0.1 * change / max(rise, 1.0)
    return min(max(wanted, model.rolling.tolerance), INNER_TOLERANCE_MAX)


def _checked(scene, disc, cold, force, order=2):
    """The model of the scene after the arguments' checks (TypeError naming disc=, cold=, force= or order=)."""
    model = resolve(scene)
    check_solve_arguments(disc=disc, force=force)
    check_argument("cold", cold, RollingResult, "the cold skroll.result.RollingResult of the scene")
    if isinstance(order, bool) or order not in (1, 2):
        raise TypeError(f"order: expected 1 (backward Euler) or 2 (BDF2), not {order!r}")
    return model


def steady_heating(scene, disc=None, force=False, cold=None):
    """The coupled steady state of a validated scene: ``Heating``.

    Iteration n: q̄ from the rolling result at T_{n−1} (T_0 = ambient), G(T_{n−1}) its steady
    temperature; stop when max |G(T_{n−1}) − T_{n−1}| < ``thermal.tolerance`` (reporting
    T = G(T_{n−1})), else T_n = ``model_step`` (the fixed point of the source at the result's
    displacement, relaxed by ``thermal.relaxation``) and the rolling solve at T_n, started from the
    previous one, at a rolling tolerance worth the residual expected next (``inner_tolerance``; the
    scene's once it is expected below ``thermal.tolerance``).  Raises ``HeatingNotConverged``; a
    SceneError before solving when the section has no heat path (``quality.check_heat_path``).  The
    hot result's quality adds the heat checks (``skroll.thermal.quality``) to its rolling ones.
    """
    t0 = time.perf_counter()
    model = _checked(scene, disc, cold, force)
    check_heat_path(model)
    c = Coupling.of(model, disc, force)
    th = c.model.thermal
    T, cold = c.cold_start(cold)
    result, history = cold, []
    contraction, step, W_star = CONTRACTION_GUESS, None, None
    for it in range(1, th.max_iterations + 1):
        q, figures, model = c.source(result)
        T_new = c.conduction.steady(q)
        change = float(np.abs(T_new - T).max())
        if step:
            contraction = change / step  # the residual left by the last model step, per K of step
        done = change < th.tolerance
        _record(history, it, change, T_new, result, figures)
        if done:
            T = T_new
            break
        # the model's fixed point to a hundredth of the residual: the rolling solve corrects the rest
        T_next, newton, W_star = model_step(c, model, T, th.relaxation, 0.01 * change, W_star)
        if not np.all(np.isfinite(T_next)):
            raise HeatingNotConverged("the thermal fixed point diverged (temperature not finite)", history)
        step = float(np.abs(T_next - T).max())
        expected = contraction * step
        last = expected < 0.5 * th.tolerance or th.shift_law == "none"  # without a shift: G(T) is T
        tolerance = None if last else inner_tolerance(c.model, expected, T_next.max() - c.ambient)
        log.info("heat %2d: model step %.3g K (%d Newton its), residual ~%.2g K next", it, step, newton, expected)
        T = T_next
        result = c.solve(T, start=result, tolerance=tolerance)
    else:
        raise HeatingNotConverged(
            f"the thermal fixed point did not converge in thermal.max_iterations = {th.max_iterations} "
            f"(last max |dT| {change:.3g} K > thermal.tolerance = {th.tolerance:g} K): lower "
            "thermal.relaxation or raise thermal.max_iterations",
            history,
        )
    if result.model.rolling.tolerance > c.model.rolling.tolerance:
        # the reported hot state at the scene's own tolerance: its solve, its source, its temperature
        log.info("heat: the hot state again at rolling.tolerance = %g", c.model.rolling.tolerance)
        result = c.solve(T, start=result)
        q, figures, _ = c.source(result)
        T = c.conduction.steady(q)
    summary = _summary(c, T, q, figures, result, cold, it, time.perf_counter() - t0)
    summary["history"] = history
    return Heating(with_heat_quality(result, c.model, T, summary, steady=True), cold, T, q, summary, c)


def _record(history, it, change, T_new, result, figures):
    """One iteration of the steady coupling into its history, and its log line."""
    history.append(
        {
            "iteration": it,
            "temperature_change_K": change,
            "peak_temperature_C": float(T_new.max()),
            "rolling_resistance_N": result.rolling.rolling_resistance_N,
            "power_W": figures["power_W"],
        }
    )
    log.info(
        "heat %2d: max |G(T) - T| %.3g K, peak %.2f degC, F_R %.5g N, P %.4g W",
        it,
        change,
        T_new.max(),
        result.rolling.rolling_resistance_N,
        figures["power_W"],
    )


def warm_up(scene, minutes, disc=None, force=False, cold=None, order=2):
    """The warm-up from ambient over ``minutes`` (BDF2, step ``thermal.time_step``): ``Heating`` with
    ``curve`` = rows (time_s, peak_C, mean_C, F_R_N, power_W, rolling_solves).  ``minutes`` a finite
    number > 0 of at most ``quality.MAX_TIME_STEPS`` time steps unless ``force`` (SceneError naming
    "--minutes" before solving); the hot result's quality adds the heat checks."""
    t0 = time.perf_counter()
    model = _checked(scene, disc, cold, force, order)
    n = warm_up_steps(model, minutes, force)
    c = Coupling.of(model, disc, force)
    th = c.model.thermal
    T0, cold = c.cold_start(cold)
    state = {"result": cold, "T_solved": T0, "solves": 1}
    state["q"], state["figures"], _ = c.source(cold)
    curve = [(0.0, c.ambient, c.ambient, cold.rolling.rolling_resistance_N, state["figures"]["power_W"], 1)]

    def q_of(T, t):
        if th.shift_law != "none" and np.abs(T - state["T_solved"]).max() > th.refresh:
            tolerance = inner_tolerance(c.model, th.refresh, T.max() - c.ambient)
            state["result"] = c.solve(T, start=state["result"], tolerance=min(tolerance, INNER_TOLERANCE_TRANSIENT))
            state["q"], state["figures"], _ = c.source(state["result"])
            state["T_solved"], state["solves"] = T.copy(), state["solves"] + 1
        return state["q"]

    def record(t, T):
        r = state["result"].rolling
        curve.append(
            (
                t,
                float(T.max()),
                c.conduction.mean(T),
                r.rolling_resistance_N,
                state["figures"]["power_W"],
                state["solves"],
            )
        )

    T = c.conduction.transient(T0, q_of, minutes * 60.0 / n, n, order=order, callback=record)
    summary = _summary(
        c, T, state["q"], state["figures"], state["result"], cold, state["solves"], time.perf_counter() - t0
    )
    summary.update(
        minutes=minutes, time_step_s=minutes * 60.0 / n, steps=n, stored_heat_J=c.conduction.stored(T, c.ambient)
    )
    summary["storage_rate_W"] = summary["source_integral_W"] - summary["heat_out_total_W"]
    del summary["heat_balance_error"]  # not at steady state: the difference is being stored
    hot = with_heat_quality(state["result"], c.model, T, summary, steady=False)
    return Heating(hot, cold, T, state["q"], summary, c, curve)

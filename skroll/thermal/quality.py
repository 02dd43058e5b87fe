"""The checks of a heat solve (docs/model.md#105-what-the-results-depend-on-and-limits): what is refused
before solving (no heat path, a warm-up too long to march) and the quality gate of its answer, added to
the hot rolling result's own checks (``skroll.checks.quality``).

- ``heat_source``: ∫ q̄ dV = P = (F_R + E_out) V, to ``LIMITS["heat_source"]``;
- ``heat_balance`` (steady state): the heat out through the boundaries equals the source;
- ``temperature_floor``: no point colder than the coldest boundary temperature (a positive source
  cannot cool the section below its sinks);
- ``temperature_ceiling`` (with a shift law): the peak at most ``TEMPERATURE_CEILING``, the top of the
  range where rubber and its shift law make sense (with ``shift_law = "none"`` the temperature does not
  enter the rubber: the uncoupled estimate may pass it, and is reported as it is).
"""

import math

import numpy as np

from ..result import Quality
from ..scene import SceneError
from ..schema import SCHEMA
from .film import film_coefficients

#: the top of the plausible temperature range (°C): rubber reverts and decomposes above, and the
#: shift laws are fitted far below (the range of the [thermal] temperature fields)
TEMPERATURE_CEILING = SCHEMA["thermal"]["ambient_temperature"]["range"][1]
LIMITS = {
    # ∫ q̄ dV against P and heat out against the source: both exact to round-off (≤ 1e-15 measured,
    # docs/model.md §10.5); a solve that has lost its digits misses them by far more
    "heat_source": 1e-6,
    "heat_balance": 1e-6,
    # K below the coldest boundary temperature, per K of the temperature rise (round-off of the solve)
    "temperature_floor": 1e-6,
}
#: the most time steps of a warm-up without ``force`` (each may take a rolling solve)
MAX_TIME_STEPS = 10_000


def check_heat_path(model):
    """SceneError before solving when the section has no heat path (every film coefficient 0 and a
    convective rim): no steady state exists, the temperature would grow without bound."""
    h = film_coefficients(model)
    if model.thermal.rim == "fixed" or any(v > 0 for v in h.values() if v is not None):
        return
    films = (
        "thermal.h_tread, thermal.h_side"
        if model.thermal.convection == "given"
        else 'thermal.h_scale (convection = "mcadams")'
    )
    raise SceneError(
        f"no heat path: every film coefficient is 0 (tread {h['tread']:g}, side {h['side']:g}, rim {h['rim']:g} "
        f'W/(m2 K): {films}, thermal.tread_conductance, thermal.h_rim) and thermal.rim = "convective": the '
        'heat has nowhere to go and no steady state exists; give one of them a value > 0 or set thermal.rim = "fixed"'
    )


def warm_up_steps(model, minutes, force=False):
    """The number of time steps of a warm-up over ``minutes``; SceneError naming "--minutes" when it is not
    a finite number > 0, or when it takes more than ``MAX_TIME_STEPS`` steps of ``thermal.time_step`` and
    not ``force``."""
    if isinstance(minutes, bool) or not isinstance(minutes, int | float | np.floating | np.integer):
        raise TypeError(f"minutes: expected a number of minutes, not {type(minutes).__name__}")
    if not (math.isfinite(minutes) and minutes > 0):
        raise SceneError(f"--minutes {minutes!r}: must be a finite number > 0")
    dt = model.thermal.time_step
    n = max(1, math.ceil(minutes * 60.0 / dt - 1e-9))
    if n > MAX_TIME_STEPS and not force:
        raise SceneError(
            f"--minutes {minutes:g} with thermal.time_step = {dt:g} s: {n:.3g} time steps, more than "
            f"{MAX_TIME_STEPS} (each may take a rolling solve): shorten --minutes, raise thermal.time_step, "
            "or pass force=True (--force) to march anyway"
        )
    return n


def _check(name, value, limit, passed, reason):
    return {"name": name, "value": value, "limit": limit, "passed": bool(passed), "reason": reason}


def heat_checks(model, T, thermal, steady):
    """The heat checks (``_check`` dicts with their reasons) of a section temperature T (°C, nodal) and the
    ``thermal`` summary of ``skroll.thermal.heating``."""
    th = model.thermal
    source = thermal["source_error"]
    checks = [
        _check(
            "heat_source",
            source,
            LIMITS["heat_source"],
            source <= LIMITS["heat_source"],
            f"the heat source misses P = (F_R + E_out) V by {source:.2g} (relative): the section does not "
            "match the 3D mesh's rows; check thermal.refine and the mesh (mesh.n_radial, mesh.n_axial)",
        )
    ]
    if steady:
        balance = thermal["heat_balance_error"]
        checks.append(
            _check(
                "heat_balance",
                balance,
                LIMITS["heat_balance"],
                balance <= LIMITS["heat_balance"],
                f"the heat out misses the source by {balance:.2g} (relative): the conduction solve has lost its "
                "digits; lower thermal.conductivity or the film coefficients (thermal.h_tread, thermal.h_side, "
                "thermal.h_rim, thermal.h_scale)",
            )
        )
    return checks + _temperature_checks(th, T)


def _temperature_checks(th, T):
    coldest = min(th.ambient_temperature, th.rim_temperature if th.rim == "fixed" else math.inf)
    low, peak = float(np.min(T)), float(np.max(T))
    floor = coldest - LIMITS["temperature_floor"] * max(peak - coldest, 1.0)
    checks = [
        _check(
            "temperature_floor",
            low,
            floor,
            low >= floor,  # false for nan too
            f"the section is colder ({low:.4g} degC) than its coldest boundary ({coldest:g} degC), which a "
            "heat source cannot do: the conduction solve is wrong; check thermal.conductivity and the film "
            "coefficients (thermal.h_tread, thermal.h_side, thermal.h_rim)",
        )
    ]
    if th.shift_law != "none":
        checks.append(
            _check(
                "temperature_ceiling",
                peak,
                TEMPERATURE_CEILING,
                peak <= TEMPERATURE_CEILING,
                f"the peak temperature {peak:.4g} degC is above {TEMPERATURE_CEILING:g} degC, where rubber reverts "
                "and the temperature shift stops making sense: check thermal.shift_law and its constants "
                "(thermal.wlf_c1, thermal.wlf_c2, thermal.activation_energy), or lower operation.speed_kmh / "
                "operation.load, or cool more (thermal.h_scale, thermal.h_rim)",
            )
        )
    return checks


def with_heat_quality(result, model, T, thermal, steady):
    """The hot rolling result with its quality extended by the heat checks (its rolling checks kept)."""
    q = result.quality
    checks = heat_checks(model, T, thermal, steady)
    reasons = [c["reason"] for c in checks if not c["passed"]]
    quality = Quality(
        trusted=bool(q.trusted and not reasons),
        checks=list(q.checks) + [{k: v for k, v in c.items() if k != "reason"} for c in checks],
        reasons=list(q.reasons) + reasons,
    )
    return result.but(quality=quality)

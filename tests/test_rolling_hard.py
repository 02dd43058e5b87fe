"""Hard rolling cases on a coarse mesh: a sensible converged answer or a clear error, never a silent wrong one.

Each case must either converge with finite, physically sensible numbers (F_R > 0, the
load met to 1e-6, |M_t| < 1e-6·F1·R0, no NaN anywhere in the summary), or stop with
a ScopeError / RollingNotConverged / LinearSolveError whose message names the cause.
Any other exception (a bare ValueError from a shape mismatch, say) fails the test.

Run with ``pytest tests/test_rolling_hard.py -m slow -q`` (about 20 s).
"""

import functools
import math
import re

import numpy as np
import pytest
from conftest import COARSE_ROLLING

from skroll.checks.scope import ScopeError
from skroll.numerics.linsolve import LinearSolveError
from skroll.rolling import RollingNotConverged, solve_rolling
from skroll.scene import load_scene

pytestmark = pytest.mark.slow


HARD = {
    "eps0_1e-3": ["rubber.epsilon0=1e-3"],
    "eps0_1e-4": ["rubber.epsilon0=1e-4"],
    "m_n_2": ["rubber.flow_exponent_m=2", "rubber.flow_exponent_n=2"],
    "phi_4x_coarser": ["mesh.n_fine=6"],  # 24 / 4
    "load_2x": ["operation.load=23000"],
    "penalty_2e4": ["contact.normal_penalty=2e4", "contact.tangential_penalty=2e4"],
    "flat_road": ["drum.radius=inf"],
    "drum_400": ["drum.radius=400"],
}

CLEAR_ERRORS = (ScopeError, RollingNotConverged, LinearSolveError)
# a scene field (the thing to change) or the failure itself
CAUSE = re.compile(
    r"\b(tire|rubber|drum|operation|contact|mesh|solver|rolling)\.[a-z_0-9]+\b"
    r"|non-finite|did not converge|not converged|singular|ill-conditioned|residual"
)


def scene(*overrides):
    return load_scene(overrides=COARSE_ROLLING + list(overrides))


@functools.cache
def outcome(overrides):
    """(result, None) or (None, exception) for a clear error; other exceptions propagate."""
    try:
        return solve_rolling(scene(*overrides)), None
    except CLEAR_ERRORS as exc:
        return None, exc


def finite_numbers(tree, where=""):
    """Paths of the non-finite floats in a nested dict/list of numbers."""
    bad = []
    if isinstance(tree, dict):
        for k, v in tree.items():
            bad += finite_numbers(v, f"{where}.{k}")
    elif isinstance(tree, (list, tuple)):
        for i, v in enumerate(tree):
            bad += finite_numbers(v, f"{where}[{i}]")
    elif isinstance(tree, (float, np.floating)) and not math.isfinite(tree):
        bad.append(where)
    return bad


def assert_sensible(r):
    """The acceptance conditions on a converged rolling result."""
    sc = r["scene"]
    target, R0 = sc["operation"]["load"], sc["tire"]["outer_radius"]
    thickness = R0 - sc["tire"]["inner_radius"]
    ro = r["rolling"]
    assert r["converged"]
    for key in ("rolling", "contact", "profile", "solver"):
        assert not finite_numbers(r[key]), f"non-finite numbers in {key}: {finite_numbers(r[key])}"
    assert math.isfinite(r["load_N"]) and math.isfinite(r["approach_mm"])
    assert abs(r["load_N"] - target) <= 1e-6 * target
    assert abs(ro["axle_torque_Nmm"]) < 1e-6 * target * R0
    assert ro["rolling_resistance_N"] > 0 and ro["rolling_resistance_drum_N"] > 0
    # F_R/F1: measured 0.017–0.019 for the paper's scene; a hard case may move it, not by orders
    assert 1e-3 < ro["coefficient"] < 0.1
    assert 0 < r["approach_mm"] < 0.15 * thickness
    assert ro["energy_out_N"] >= 0 and math.isfinite(ro["energy_balance_error"])
    assert r["contact"]["length_mm"] > 0 and r["contact"]["peak_pressure_MPa"] > 0


def assert_clear(exc):
    msg = str(exc)
    assert msg and CAUSE.search(msg), f"{type(exc).__name__} does not name its cause: {msg!r}"


@pytest.fixture(scope="module")
def baseline():
    r, exc = outcome(())
    assert exc is None, exc
    assert_sensible(r)
    return r


@pytest.mark.parametrize("case", list(HARD))
def test_hard_case_converges_sensibly_or_fails_clearly(case, baseline):
    r, exc = outcome(tuple(HARD[case]))
    if exc is not None:
        assert_clear(exc)
        return
    assert_sensible(r)
    # no unflagged wrong number: a result far from the baseline where the case should not
    # move it must carry an energy-balance residual of the same size
    ro, rb = r["rolling"], baseline["rolling"]
    if case in ("phi_4x_coarser", "penalty_2e4"):
        deviation = abs(ro["rolling_resistance_N"] / rb["rolling_resistance_N"] - 1)
        assert deviation <= ro["energy_balance_error"] + rb["energy_balance_error"] + 0.02, (
            f"F_R {ro['rolling_resistance_N']:.4g} N is {100 * deviation:.1f} % from the baseline "
            f"{rb['rolling_resistance_N']:.4g} N, but the energy residual is only "
            f"{100 * ro['energy_balance_error']:.1f} %"
        )


def test_flat_road_correction_and_drum_radius_order(baseline):
    """F_R falls as the drum grows (docs/model.md §7): F_R(400) > F_R(1000) > F_R(inf), F_R∞/F_R near 0.75."""
    small, _ = outcome(tuple(HARD["drum_400"]))
    flat, _ = outcome(tuple(HARD["flat_road"]))
    if small is None or flat is None:
        pytest.skip("a drum case stopped with a clear error (checked in the case test)")
    f400, f1000, finf = (x["rolling"]["rolling_resistance_N"] for x in (small, baseline, flat))
    assert f400 > f1000 > finf
    assert 0.6 < finf / f1000 < 0.9


def test_implicit_reports_the_step_stiffness_past_the_rk4_limit():
    """At ε0 = 1e-4 the steps are past h·λ = 2.785 on this mesh; the implicit march converges and says so."""
    r, exc = outcome(tuple(HARD["eps0_1e-4"]))
    if exc is not None:
        pytest.skip("the case stopped with a clear error (checked in the case test)")
    assert r["rolling"]["integrator"] == "implicit"
    assert 2.7853 < r["rolling"]["max_step_stiffness"] < 1e3
    # the explicit start tried rk4 once, found it past its limit and marched implicitly from then on
    assert r["solver"]["explicit_marches"] == 0
    assert r["solver"]["implicit_marches"] == r["solver"]["iterations"] - 1


@pytest.mark.parametrize(
    "eps0, extra",
    [("1e-4", ()), ("1e-3", ()), ("1e-4", ("mesh.growth=1.15",))],
    ids=["eps0_1e-4", "eps0_1e-3", "eps0_1e-4_growth_1.15"],
)
def test_rk4_on_stiff_flow_is_flagged_or_right(eps0, extra):
    """rk4 at small ε0: flags rk4_stability_exceeded, agrees with implicit to 2 %, or stops naming rk4."""
    implicit, exc = outcome((f"rubber.epsilon0={eps0}",) + extra)
    assert exc is None, exc
    try:
        rk4 = solve_rolling(scene(f"rubber.epsilon0={eps0}", "rolling.integrator=rk4", *extra))
    except CLEAR_ERRORS as err:
        # the cause is the explicit integrator's instability, and the message must say so
        assert re.search(r"rk4|integrator|stabilit", str(err)), f"{type(err).__name__}: {err}"
        return
    assert not finite_numbers(rk4["rolling"])
    ro = rk4["rolling"]
    agrees = ro["rolling_resistance_N"] == pytest.approx(implicit["rolling"]["rolling_resistance_N"], rel=0.02)
    assert ro["rk4_stability_exceeded"] or agrees, (
        f"rk4 F_R = {ro['rolling_resistance_N']:.4g} N, implicit "
        f"{implicit['rolling']['rolling_resistance_N']:.4g} N, and no stability flag"
    )

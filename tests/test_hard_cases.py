"""Hard cases of the numerics on a stiff, fast-relaxing plane-strain roller, against Hertz.

The roller: R0 = 100 mm on a rigid rim at Ri = 50 mm (a 50 mm layer, 15× the contact half-width, so
the bonded rim stiffens the contact by under 1 %), 10 mm wide, plane strain, the full section, a flat
road; G = G* = 300 MPa, K = 6000 MPa (K = 10 (G + G*)), a linear Maxwell flow (m = n = 0: the
relaxation rate is λ = 2 G* B/ω per radian, exact and the same everywhere), 1000 N (100 N/mm), a
stiff penalty (2·10⁵ MPa/mm) unless a test is about the penalty.  Its two elastic limits are Hertz's
line contact of an elastic cylinder on a rigid plane, a = sqrt(4 P R/(π E*)), p0 = 2 P/(π a),
E* = E/(1 − ν²): relaxed (B/ω large, shear modulus G) and instantaneous (B/ω → 0, G + G*).

1. The stop rule: an elastic rubber (G* = 0) is a fixed point reached in one step; it is converged at the
   first change below the tolerance (docs/numerics.md#outer-iteration-rk4-start-and-stop-rule).
2. The rk4 start: at λ = 300 rad⁻¹ (h λ ≈ 200) the default start met "residual nan" on the ring; the
   start is now chosen from the flow stiffness.
3. The quality gate: the default penalty (2000 MPa/mm) lowers the roller's peak pressure by ~5 %, and
   the gate says so, naming contact.normal_penalty (docs/numerics.md#quality-gate).
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from skroll.checks.quality import LIMITS, penalty_error
from skroll.model import resolve
from skroll.numerics.accelerate import ROUNDOFF, contraction_bound, small_enough
from skroll.rolling import solve_rolling
from skroll.rolling.policies import periodic
from skroll.scene import load_scene

G, GV, K = 300.0, 300.0, 6000.0
LOAD, WIDTH, R0 = 1000.0, 10.0, 100.0
ROLLER = [
    f"tire.outer_radius={R0}", "tire.inner_radius=50", f"tire.tread_width={WIDTH}", f"tire.base_width={WIDTH}",
    "mesh.plane_strain=true", "mesh.half_model=false", "drum.radius=inf",
    f"rubber.bulk_modulus={K}", f"rubber.shear_modulus={G}", f"rubber.viscous_shear_modulus={GV}",
    "rubber.flow_exponent_m=0", "rubber.flow_exponent_n=0", f"operation.load={LOAD}", "operation.speed_kmh=3.6",
    "mesh.fine_half_angle=0.1", "mesh.n_fine=24", "mesh.n_radial=8", "mesh.radial_ratio=6", "mesh.growth=1.3",
    "contact.normal_penalty=2e5", "contact.tangential_penalty=2e5",
]  # fmt: skip
ELASTIC = ["rubber.viscous_shear_modulus=0"]
DEFAULT_PENALTY = ["contact.normal_penalty=2000", "contact.tangential_penalty=2000"]
# the roller of the report, a 20 mm layer on the default penalty: on a coarse ring (80 iterations at changes
# of 1e-13, then failed) and on a finer open sector (one iteration more than needed)
THIN = ["tire.inner_radius=80", *DEFAULT_PENALTY]
THIN_RING = [*THIN, "mesh.full_revolution=true", "mesh.n_fine=16", "mesh.n_radial=4"]
THIN_OPEN = [*THIN, "mesh.n_fine=40", "mesh.n_radial=8", "mesh.radial_ratio=3"]


def roll(*extra):
    return solve_rolling(load_scene(overrides=ROLLER + list(extra)))


def hertz(shear):
    """(a, p0) of the roller's line load on a rigid plane for an elastic shear modulus ``shear``, bulk K."""
    nu = (3 * K - 2 * shear) / (2 * (3 * K + shear))
    e_star = 2 * shear * (1 + nu) / (1 - nu**2)
    P = LOAD / WIDTH
    a = math.sqrt(4 * P * R0 / (math.pi * e_star))
    return a, 2 * P / (math.pi * a)


def half_width(summary):
    """The semi-width of the central pressure profile from its second moment (an ellipse has ⟨x²⟩ = a²/4);
    the contact length itself ends at a tread point, 0.4 mm apart here."""
    x, p = np.array(summary["profile"]["x2_mm"]), np.array(summary["profile"]["pressure_MPa"])
    c = np.trapezoid(p * x, x) / np.trapezoid(p, x)
    return 2 * math.sqrt(np.trapezoid(p * (x - c) ** 2, x) / np.trapezoid(p, x))


def check(summary, name):
    return next(c for c in summary["quality"]["checks"] if c["name"] == name)


def assert_hertz(summary, shear, rel):
    a, p0 = hertz(shear)
    assert summary["contact"]["peak_pressure_MPa"] == pytest.approx(p0, rel=rel)
    assert half_width(summary) == pytest.approx(a, rel=rel)


# --- 1. the stop rule ------------------------------------------------------------------------------------


def test_stop_rule_without_a_measured_contraction():
    """A change below the tolerance with the a-priori bound ρ0 on the error, or at rounding level, is converged."""
    tol = 1e-6
    assert small_enough(5e-7, math.inf, tol, prior=0.0)  # elastic: nothing to contract
    assert small_enough(9e-7, math.inf, tol, prior=0.5)  # error ≤ change · 1
    assert not small_enough(9e-7, math.inf, tol, prior=0.6)  # error ≤ 1.35e-6
    assert not small_enough(5e-7, math.inf, tol)  # a measured ρ ≥ 1 (or none and no bound): not converged
    assert small_enough(1.5e-13, math.inf, 1e-13)  # rounding: converged whatever the tolerance
    assert not small_enough(10 * ROUNDOFF, math.inf, 1e-13)
    assert contraction_bound(SimpleNamespace(shear_modulus=G, viscous_shear_modulus=0.0, b_over_omega=1.0)) == 0.0
    assert contraction_bound(SimpleNamespace(shear_modulus=G, viscous_shear_modulus=GV, b_over_omega=1.0)) == 0.5


def test_elastic_roller_stops_at_its_first_change_below_the_tolerance():
    """G* = 0 on the 20 mm roller: converged at the first settled iteration whose change is below 1e-6, the
    first implicit one (before: one more, 7 for 6, the rate not measurable at the rk4 → implicit switch)."""
    r = roll(*ELASTIC, *THIN_OPEN)
    history = r.summary["solver"]["history"]
    first = next(h["iteration"] for h in history if h["displacement_change"] < 1e-6 and h["active_set_changes"] == 0)
    assert r.converged and r.summary["solver"]["iterations"] == first
    assert history[-1]["estimated_error"] is None  # no contraction measured: the a-priori bound decided


def test_elastic_limit_is_hertz_with_G_and_trusted():
    """G* = 0: Hertz with G (measured +0.69 % peak, −0.41 % half-width) and trusted (before: the energy
    balance 0/0 = NaN, the drum torque's rounding of the wrong sign)."""
    s = roll(*ELASTIC).summary
    assert s["quality"]["trusted"], s["quality"]["reasons"]
    assert_hertz(s, G, rel=0.01)


def test_elastic_ring_is_periodic_at_rounding_level():
    """On the ring an elastic rubber's e^v is rounding noise (1e-16) and so is its relative mismatch (0.05):
    periodic.  Before: the coarse thin ring iterated at changes ~1e-13 until it failed after 80 iterations."""
    noise = SimpleNamespace(info={"periodicity_error": 0.05}, ev=np.full((6, 4), 1e-16), e=np.full((6, 4), 0.01))
    assert periodic(noise, 1e-6)
    viscous = SimpleNamespace(info={"periodicity_error": 0.05}, ev=np.full((6, 4), 1e-3), e=np.full((6, 4), 0.01))
    assert not periodic(viscous, 1e-6)
    r = roll(*ELASTIC, *THIN_RING)
    assert r.converged and r.summary["solver"]["iterations"] <= 8
    assert check(r.summary, "periodic")["passed"]


# --- 2. the rk4 start -------------------------------------------------------------------------------------


def test_fast_relaxing_ring_starts_implicitly_by_itself():
    """λ = 2 G* B/ω = 300 rad⁻¹ (h λ ≈ 200): the default start (before: rk4, overflowed on the ring, "residual
    nan") marches implicitly from the first march and ends where rolling.explicit_until = 0 ends."""
    ring = ["rubber.b_over_omega=0.5", "mesh.full_revolution=true"]
    r = roll(*ring)
    s = r.summary
    assert r.converged and s["solver"]["explicit_marches"] == 0
    assert s["rolling"]["max_step_stiffness"] > 100
    implicit = roll(*ring, "rolling.explicit_until=0").summary
    assert s["rolling"]["rolling_resistance_N"] == pytest.approx(implicit["rolling"]["rolling_resistance_N"], rel=1e-12)
    assert s["solver"]["iterations"] == implicit["solver"]["iterations"]
    # λ a/R0 ≈ 10: near the relaxed limit, a little stiffer
    a, p0 = hertz(G)
    assert p0 < s["contact"]["peak_pressure_MPa"] < 1.03 * p0


# --- 3. the limits and the penalty -------------------------------------------------------------------------


def test_relaxed_limit_is_hertz_with_G():
    """B/ω = 50 (λ = 3·10⁴ rad⁻¹, relaxed within 10⁻³ of the patch): Hertz with G (measured +0.70 %, −0.45 %)."""
    s = roll("rubber.b_over_omega=50").summary
    assert_hertz(s, G, rel=0.015)
    assert check(s, "penalty_stiff_enough")["passed"]


def test_instantaneous_limit_is_hertz_with_G_plus_Gv():
    """B/ω = 10⁻⁶ (λ a/R0 ≈ 10⁻⁵): Hertz with G + G* (measured +1.25 %, −1.5 %: K/(G + G*) = 10, a less
    incompressible layer, which the bonded rim stiffens more)."""
    s = roll("rubber.b_over_omega=1e-6").summary
    assert_hertz(s, G + GV, rel=0.025)


def test_default_penalty_on_the_stiff_roller_is_flagged_with_its_error():
    """kn = 2000 MPa/mm lowers the elastic roller's peak pressure by 5.3 % against kn = 2·10⁵; the gate
    estimates it (0.36 · penetration / gap closed), fails and names contact.normal_penalty; at the penalty it
    asks for the error is below the limit."""
    stiff = roll(*ELASTIC).summary
    soft = roll(*ELASTIC, *DEFAULT_PENALTY).summary
    error = 1 - soft["contact"]["peak_pressure_MPa"] / stiff["contact"]["peak_pressure_MPa"]
    assert 0.03 < error < 0.08
    c = check(soft, "penalty_stiff_enough")
    assert not c["passed"] and c["limit"] == LIMITS["penalty_error"]
    assert 0.8 * error < c["value"] < 1.6 * error
    assert any("contact.normal_penalty" in reason for reason in soft["quality"]["reasons"])
    assert check(stiff, "penalty_stiff_enough")["passed"]
    asked = float(next(x for x in soft["quality"]["reasons"] if "contact.normal_penalty" in x).split()[-1])
    fixed = roll(*ELASTIC, f"contact.normal_penalty={asked}", f"contact.tangential_penalty={asked}").summary
    assert check(fixed, "penalty_stiff_enough")["passed"]
    assert 1 - fixed["contact"]["peak_pressure_MPa"] / stiff["contact"]["peak_pressure_MPa"] < LIMITS["penalty_error"]


def test_penalty_error_estimate_of_the_paper_tire_is_small():
    """The paper's tire on its default penalty: η = 6·10⁻⁴ (0.02 %), the check passes."""
    contact = {"peak_pressure_MPa": 1.89, "length_mm": 54.7}  # the 24 × 4 × 3 mesh's
    err, sink, closure = penalty_error(contact, resolve(load_scene(overrides=[])))
    assert err < 1e-3 and sink == pytest.approx(1.89 / 2000)
    assert closure == pytest.approx(54.7**2 / 8 * (1 / 312.8 + 1 / 1000))

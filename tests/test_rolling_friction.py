"""Rolling with Coulomb friction, driving/braking and cornering (docs/model.md §9), on a coarse mesh.

Each test names the bug it catches; the tolerances are set from measurements on this mesh.
"""

import math

import numpy as np
import pytest
from conftest import COARSE_ROLLING, FULL

from skroll.checks.scope import ScopeError
from skroll.rolling import RollingNotConverged, solve_rolling
from skroll.scene import SceneError, load_scene


def coarse(*overrides):
    return load_scene(overrides=COARSE_ROLLING + list(overrides))


@pytest.fixture(scope="module")
def adhesion(coarse_rolling_solve):
    return coarse_rolling_solve  # solve_rolling(coarse()), shared with test_rolling


@pytest.fixture(scope="module")
def sliding():
    # μ = 0.3: the tread edge and the exit slide in free rolling
    return solve_rolling(coarse("contact.friction_coefficient=0.3"))


def test_huge_mu_equals_adhesion(adhesion):
    # catches: a friction path that changes the adhesion answer (offsets, weights, torque row)
    r = solve_rolling(coarse("contact.friction_coefficient=1e6"))
    assert r["traction"]["sliding_fraction"] == 0.0
    for key in ("rolling_resistance_N", "rolling_resistance_drum_N", "slip_mm_per_rad"):
        assert r["rolling"][key] == pytest.approx(adhesion["rolling"][key], rel=1e-6)
    assert r["approach_mm"] == pytest.approx(adhesion["approach_mm"], rel=1e-6)
    p, pa = np.array(r["profile"]["shear_MPa"]), np.array(adhesion["profile"]["shear_MPa"])
    assert np.abs(p - pa).max() <= 1e-6 * np.abs(pa).max()


def test_infinite_mu_reports_no_friction(adhesion):
    t = adhesion["traction"]
    assert t["friction_force_N"] == 0.0 and "slip_zones" not in t
    assert "sliding_displacement" not in adhesion.point_data


def test_energy_balance_gains_the_friction_term(sliding):
    # catches: friction power left out of (or double counted in) the balance, a wrong sign of W
    r, t = sliding["rolling"], sliding["traction"]
    assert sliding["converged"]
    assert t["friction_force_N"] > 0 and 0 < t["sliding_fraction"] < 1
    supplied = r["rolling_resistance_N"] + t["friction_force_N"] + r["energy_out_N"]
    dissipated = r["rolling_resistance_N"] + t["friction_force_N"]
    # the drum's work against the sum, from the solve's figures (measured 6.6 % here, 6.9 % in adhesion:
    # the coarse mesh's residual); 10 % is within 2x of it
    assert r["rolling_resistance_drum_N"] == pytest.approx(supplied, rel=0.10)
    assert 0 < r["energy_balance_error"] < 0.10 and dissipated > r["rolling_resistance_N"]
    assert t["friction_power_W"] == pytest.approx(t["friction_force_N"] * 60 / 3.6, rel=1e-9)


def test_slip_zones_and_fields(sliding):
    t = sliding["traction"]
    zones = t["slip_zones"]
    assert zones and all(z["entry_x2_mm"] < z["exit_x2_mm"] for z in zones)
    slides = [z for z in zones if z["transition_x2_mm"] is not None]
    assert slides and all(z["entry_x2_mm"] <= z["transition_x2_mm"] <= z["exit_x2_mm"] for z in slides)
    # |p_t| ≤ μ p_n along the centre line, where the profile gives both
    shear, bound = np.array(sliding["profile"]["shear_MPa"]), np.array(sliding["profile"]["friction_bound_MPa"])
    assert np.all(np.abs(shear) <= bound * (1 + 1e-3) + 1e-3 * bound.max())
    q = sliding.point_data["sliding_displacement"]
    assert q.shape[1] == 3 and np.abs(q).max() > 0
    # the stick/slip fixed point is gated: measured 1.5 % of the peak pressure here (μ = 0.3, frozen
    # partition), 0.08 % and 0.23 % on the default mesh at μ = 1.0 and 0.8
    check = next(c for c in sliding["quality"]["checks"] if c["name"] == "coulomb_consistent")
    assert check["value"] == t["coulomb_residual"] < 0.03
    assert check["passed"] == (t["coulomb_residual"] <= 0.01)


@pytest.mark.slow
def test_elastic_rubber_resistance_is_friction_alone():
    # G* = 0: nothing dissipates in the rubber, F_R = 0; the drum work goes into friction (and the
    # discretisation residual of the adhesion solve, measured by its μ = inf twin)
    el = ["rubber.viscous_shear_modulus=0.0"]
    stick = solve_rolling(coarse(*el))["rolling"]
    r = solve_rolling(coarse(*el, "contact.friction_coefficient=0.3"))
    ro, t = r["rolling"], r["traction"]
    assert ro["rolling_resistance_N"] == 0.0
    assert t["friction_force_N"] > 0
    residual = ro["rolling_resistance_drum_N"] - t["friction_force_N"] - ro["energy_out_N"]
    assert abs(residual) <= abs(stick["rolling_resistance_drum_N"] - stick["energy_out_N"]) * 1.5


@pytest.fixture(scope="module")
def kappa_adhesion():
    return {
        k: solve_rolling(coarse('operation.drive="slip_ratio"', f"operation.slip_ratio={k}")) for k in (-2e-3, 2e-3)
    }


def test_slip_ratio_is_odd_about_free_rolling(adhesion, kappa_adhesion):
    # catches: κ applied with the wrong reference radius or sign, an even term in F2(κ)
    F0 = adhesion["traction"]["longitudinal_force_N"]
    up, down = (kappa_adhesion[k]["traction"]["longitudinal_force_N"] - F0 for k in (2e-3, -2e-3))
    assert up < 0 < down  # driving pulls the drum along: the drum's force on the tire turns backward
    assert up == pytest.approx(-down, rel=0.05)
    for r in kappa_adhesion.values():
        assert r["converged"] and r["traction"]["effective_radius_mm"] == pytest.approx(
            312.8 + adhesion["rolling"]["slip_mm_per_rad"]
        )


@pytest.fixture(scope="module")
def driven():
    """Driven by an axle torque of −1e5 N·mm; an unconverged solve is kept, so the value tests below see it."""
    overrides = ('operation.drive="axle_torque"', "operation.axle_torque=-1e5", "rolling.keep_unconverged=true")
    return solve_rolling(coarse(*overrides))


def test_axle_torque_is_met(adhesion, driven):
    # catches: the torque target applied per model instead of per tire (half model: mirror 2)
    r = driven
    assert r["converged"]
    assert r["traction"]["axle_torque_Nmm"] == pytest.approx(-1e5, rel=1e-6)
    ro = r["rolling"]
    axle = r["traction"]["axle_force_equivalent_N"]
    assert axle == pytest.approx(-1e5 / (312.8 + ro["slip_mm_per_rad"]))
    assert ro["rolling_resistance_drum_N"] < adhesion["rolling"]["rolling_resistance_drum_N"] + axle / 2


def test_axle_torque_closure_meets_its_target_by_the_power_balance(driven):
    """M_t = target, by a route that does not read the closure's torque: the axle's power is what the
    drum supplies beyond the dissipation and the outflow, M_t ω = (F_drum − F_R − F_f − E_out) V, so
    M_t = travel · (F_drum − F_R − F_f − E_out) with travel = R0 + s mm per radian.

    Measured: −1.043e5 N·mm against the target −1e5 (4.3 %: the coarse mesh's energy-balance residual,
    6.9 % of F_R in free rolling); 9 % is within 2x of it. Catches the target applied per model instead
    of per tire (twice the torque on the half model), a wrong sign of the target, a closure row that
    the solve then cannot meet (kept unconverged here: the value, not the convergence, fails).
    """
    ro, tr = driven["rolling"], driven["traction"]
    travel = 312.8 + ro["slip_mm_per_rad"]
    supplied = ro["rolling_resistance_drum_N"] - ro["rolling_resistance_N"] - tr["friction_force_N"]
    by_power = travel * (supplied - ro["energy_out_N"])
    assert by_power == pytest.approx(-1e5, rel=0.09)
    # and the closure's own figure, to its convergence test's tolerance (1e-6 F1 R0)
    assert abs(tr["axle_torque_Nmm"] - -1e5) < 1e-6 * 11500 * 312.8
    assert driven["converged"]


@pytest.fixture(scope="module")
def cornering():
    return {a: solve_rolling(coarse(*FULL, f"operation.slip_angle={a}")) for a in (-1.0, 1.0)}


def test_slip_angle_lateral_force_and_moment_are_odd(cornering):
    # catches: the drift column or its R0 tan α right-hand side dropped or with a wrong sign
    plus, minus = cornering[1.0]["traction"], cornering[-1.0]["traction"]
    assert abs(plus["lateral_force_N"]) > 100
    assert plus["lateral_force_N"] == pytest.approx(-minus["lateral_force_N"], rel=1e-6)
    assert plus["aligning_moment_Nmm"] == pytest.approx(-minus["aligning_moment_Nmm"], rel=1e-6)
    assert plus["pressure_centre_x3_mm"] == pytest.approx(-minus["pressure_centre_x3_mm"], rel=1e-6)
    assert cornering[1.0]["rolling"]["energy_balance_error"] < 0.10


def test_aligning_moment_turns_the_wheel_toward_the_slip_direction(cornering):
    """M_z > 0 at α = +1° (adhesion), with a positive pneumatic trail inside the rear half of the patch.

    Derivation (the signs of skroll/post.py ``_traction``): x1 is the drum's normal, e2 the direction the
    tread moves through the patch (entry at x2 < 0, exit at x2 > 0), x3 axial; (x1, x2, x3) is right-handed
    and M_z = ∫ (y2 t3 − y3 t2) dA = (∫ y × t dA)·e1. The drift (R0 + s) tan α φ_rel of g3 drags the
    sticking tread toward +e3 for α > 0, so F3 > 0 (test_full_lateral_sliding: F3 → +μ F1). Sticking
    points take up lateral traction from the entry on (p_t3 = kt g3 grows with φ_rel, brush-like) until
    the pressure falls at the exit: the resultant acts behind the patch centre, x2_F = M_z / F3 > x2_c
    (the y3 t2 term is odd in x3 and nearly cancels), hence M_z = F3 x2_F > 0. A positive rotation δ
    about e1 turns the wheel's heading e2 toward e3, so the drum's velocity relative to the wheel,
    at angle α from e2 toward e3, is then at α − δ: M_z > 0 turns the wheel toward the direction it
    is travelling (decreases α) — it aligns. Measured: M_z = 1.33e4 N·mm, F3 = 1257 N, trail 10.6 mm,
    patch centre −3.9 mm, exit 23.4 mm. Catches M_z with the wrong sign (or its two terms swapped).
    """
    plus = cornering[1.0]
    tr, contact = plus["traction"], plus["contact"]
    assert tr["lateral_force_N"] > 0
    assert tr["aligning_moment_Nmm"] > 0
    centre = 0.5 * (contact["x2_start_mm"] + contact["x2_end_mm"])
    assert centre < tr["aligning_moment_Nmm"] / tr["lateral_force_N"] < contact["x2_end_mm"]


def test_adhesion_lateral_drift_is_r_plus_s_times_tan_alpha_per_radian():
    """α = 10°, adhesion, full model: along every tread line the sticking nodes move sideways at
    du3/dφ = (R0 + s) tan α (mm/rad), the drum surface's lateral travel per radian of tire rotation
    (the drum moves at α to the wheel plane, its in-plane component matches the tread's R0 + s).

    Slope fitted through the tread nodes in contact (the first and last of each line dropped), against
    the kinematics written here: measured within 1.3e-4 on every line (the penalty's slip p_t3/kt);
    sin α for tan α is 1.54 % off at 10°, so 3e-3 separates them by 5x.
    """
    alpha = 10.0
    r = solve_rolling(coarse(*FULL, f"operation.slip_angle={alpha}"))
    assert r["converged"]
    R0 = r["scene"]["tire"]["outer_radius"]
    drift = (R0 + r["rolling"]["slip_mm_per_rad"]) * math.tan(math.radians(alpha))
    p, u, pc = r.sector.mesh.p, r.point_data["displacement"], r.point_data["contact_pressure"]
    tread = np.abs(np.hypot(p[0], p[1]) - R0) < 1e-6
    phi = np.arctan2(p[1], p[0])
    lines = 0
    for x3 in np.unique(np.round(p[2][tread], 6)):
        on = tread & (np.abs(p[2] - x3) < 1e-6) & (pc > 0.05 * pc.max())
        if on.sum() < 4:
            continue
        order = np.argsort(phi[on])
        slope = np.polyfit(phi[on][order][1:-1], u[on, 2][order][1:-1], 1)[0]
        assert slope / drift == pytest.approx(1.0, abs=3e-3), x3
        lines += 1
    assert lines >= 5


def test_zero_slip_angle_full_model_equals_half_model(adhesion):
    r = solve_rolling(coarse(*FULL))
    for key in ("rolling_resistance_N", "rolling_resistance_drum_N", "slip_mm_per_rad"):
        assert r["rolling"][key] == pytest.approx(adhesion["rolling"][key], rel=1e-6)
    assert abs(r["traction"]["lateral_force_N"]) < 1e-6 * 11500


def test_scene_refuses_conflicting_operation():
    with pytest.raises(SceneError, match="mesh.half_model"):
        coarse("operation.slip_angle=2")
    with pytest.raises(SceneError, match="operation.drive"):
        coarse("operation.axle_torque=1000")
    with pytest.raises(SceneError, match="operation.drive"):
        coarse("operation.slip_ratio=0.1")
    with pytest.raises(SceneError, match="friction_coefficient"):
        coarse("contact.friction_coefficient=0")


@pytest.mark.parametrize(
    "overrides",
    [
        ["contact.friction_coefficient=0.1"],
        ["contact.friction_coefficient=0.5", "rubber.epsilon0=1e-4"],
        ["contact.friction_coefficient=1.0", 'operation.drive="slip_ratio"', "operation.slip_ratio=0.3"],
        # braking at 95 % of μ F1 R_e, cornering at 10°, braking at κ = −0.3 (the patch nearly all sliding)
        ["contact.friction_coefficient=1.0", 'operation.drive="axle_torque"', "operation.axle_torque=3.41e6"],
        ["contact.friction_coefficient=1.0", "operation.slip_angle=10", *FULL],
        pytest.param(
            ["contact.friction_coefficient=1.0", 'operation.drive="slip_ratio"', "operation.slip_ratio=-0.3"],
            marks=pytest.mark.slow,
        ),
    ],
)
@pytest.mark.slow
def test_hard_cases_converge_or_fail_clearly(overrides):
    # never a NaN or an unflagged wrong number: converged and finite, else a named error
    try:
        r = solve_rolling(coarse(*overrides, "rolling.keep_unconverged=true", "rolling.max_iterations=40"))
    except (RollingNotConverged, ScopeError) as err:
        assert str(err)
        return
    values = [r["rolling"]["rolling_resistance_N"], r["traction"]["longitudinal_force_N"]]
    assert all(math.isfinite(v) for v in values)
    if not r["converged"]:
        assert r["reason"]
        assert not r["quality"]["trusted"]
    elif r["traction"]["coulomb_residual"] > 0.01:
        assert not r["quality"]["trusted"]


@pytest.mark.slow
def test_full_sliding_saturates_at_mu_times_load():
    # driven at κ = 0.3 the patch slides almost whole: F2 → −μ F1 (the bound every point holds,
    # integrated), reached in steps of κ from free rolling; catches a lost step, a wrong sign of s
    r = solve_rolling(
        coarse("contact.friction_coefficient=1.0", 'operation.drive="slip_ratio"', "operation.slip_ratio=0.3")
    )
    tr = r["traction"]
    assert r["converged"] and r["quality"]["trusted"], r["quality"]["reasons"]
    assert tr["sliding_fraction"] > 0.9
    assert tr["longitudinal_force_N"] == pytest.approx(-1.0 * 11500, rel=0.02)
    assert tr["coulomb_violation"] <= 0.01


@pytest.fixture(scope="module")
def moderate_slip():
    return {
        k: solve_rolling(
            coarse("contact.friction_coefficient=1.0", 'operation.drive="slip_ratio"', f"operation.slip_ratio={k}")
        )
        for k in (-0.05, 0.05)
    }


@pytest.mark.slow
def test_moderate_slip_converges_trusted_and_balances_power(moderate_slip):
    # κ = ±0.05 with μ = 1: a quarter of the patch slides; the power balance P_drum = P_axle +
    # P_viscous + P_friction (+ E_out) closes, and braking pushes F2 forward, driving backward
    out = moderate_slip
    for r in out.values():
        assert r["converged"] and r["quality"]["trusted"], r["quality"]["reasons"]
        assert 0.1 < r["traction"]["sliding_fraction"] < 0.5
        assert r["rolling"]["energy_balance_error"] < 0.02
    assert out[0.05]["traction"]["longitudinal_force_N"] < 0 < out[-0.05]["traction"]["longitudinal_force_N"]


@pytest.mark.slow
@pytest.mark.parametrize("kappa", [-0.05, 0.05])
def test_stick_slip_transition_is_where_the_shear_reaches_the_coulomb_bound(moderate_slip, kappa):
    """κ = ±0.05, μ = 1: the centre line sticks from the entry and slides toward the exit. Its reported
    stick→slip transition lies between the last profile point strictly inside the Coulomb bound
    (|p_t2| < 0.99 μ p_n) and the first one on it (|p_t2| ≥ 0.999 μ p_n), read from the profile here;
    every point upstream sticks inside the bound and every point from there to the exit is on it.

    Measured (κ = 0.05): transition 7.82 mm; the profile's last stick point 7.82 mm (at 71 % of the
    bound), its first sliding point 15.63 mm, 23.44 mm the exit. Catches a transition reported at the
    entry or the exit, interpolated the wrong way, a stick/slip test that lets points stick past μ p_n
    or slide short of it.
    """
    r = moderate_slip[kappa]
    pr = r["profile"]
    x2 = np.array(pr["x2_mm"])
    shear, bound = np.abs(np.array(pr["shear_MPa"])), np.array(pr["friction_bound_MPa"])
    loaded = np.flatnonzero(bound > 0.02 * bound.max())
    on_bound = shear[loaded] >= 0.999 * bound[loaded]
    assert on_bound.any() and not on_bound[0]  # sticks at the entry, slides somewhere downstream
    first = int(np.argmax(on_bound))
    assert np.all(shear[loaded[:first]] < 0.99 * bound[loaded[:first]])  # stick: inside the bound
    assert np.all(on_bound[first:])  # then on it to the exit
    assert np.all(shear[loaded] <= bound[loaded] * (1 + 1e-3))
    centre = min(r["traction"]["slip_zones"], key=lambda z: abs(z["x3_mm"]))
    assert abs(centre["x3_mm"]) < 1e-9 and centre["transition_x2_mm"] is not None
    assert x2[loaded[first - 1]] - 1e-6 <= centre["transition_x2_mm"] <= x2[loaded[first]] + 1e-6


def braking(mu, kappa):
    drive = ['operation.drive="slip_ratio"', f"operation.slip_ratio={kappa}"]
    return load_scene(overrides=[f"contact.friction_coefficient={mu}", *drive])


@pytest.mark.slow
def test_braking_adhesion_keeps_the_consistent_member_of_a_contact_cycle():
    # default mesh, κ = −0.03, adhesion: the point just past the exit flips in and out; the set
    # frozen first (it out) presses it in by 3.8 × the peak pressure, the other member (it in) holds
    # it with a tension of 0.4 % of the peak; catches a frozen set kept without comparing its members
    r = solve_rolling(braking("inf", -0.03))
    c = r["contact"]
    assert r["converged"] and r["quality"]["trusted"], r["quality"]["reasons"]
    assert c["active_set_frozen"]
    assert c["inconsistent_pressure_MPa"] <= 0.01 * c["peak_pressure_MPa"]


@pytest.mark.slow
def test_braking_with_friction_converges_on_the_default_mesh():
    # default mesh, κ = −0.02, μ = 1: at e2e9d6c the stick/slip fixed point crawled (relative change
    # ~1e-5 for 20 iterations) and missed rolling.max_iterations = 80; the full 2 × 2 tangent with the
    # coupling across sliding runs (traction.upstream_coupling) and the choice among a contact
    # cycle's members (active_set.ContactPinning) each make it converge (measured one at a time)
    r = solve_rolling(braking(1.0, -0.02))
    tr = r["traction"]
    assert r["converged"] and r["quality"]["trusted"], r["quality"]["reasons"]
    assert 0.0 < tr["sliding_fraction"] < 0.5
    assert tr["coulomb_residual"] <= 0.01
    assert r["rolling"]["energy_balance_error"] < 0.01


@pytest.mark.slow
def test_cornering_with_friction_ends_on_a_consistent_contact_set():
    # α = 6°, μ = 1: the adhesion stage pins points at the tread edge's exit that have no consistent
    # state under adhesion; under Coulomb they have one, and the friction stage must reach it (before:
    # a pinned point left on the wrong side by 4.6 % of the peak pressure; docs/model.md §9.6)
    r = solve_rolling(coarse("contact.friction_coefficient=1.0", "operation.slip_angle=6", *FULL))
    c = r["contact"]
    assert r["converged"]
    assert c["inconsistent_pressure_MPa"] <= 0.01 * c["peak_pressure_MPa"], r["quality"]["reasons"]


@pytest.mark.slow
def test_full_lateral_sliding_saturates_at_mu_times_load():
    # μ = 0.3 at α = 10° on the full model: the whole patch slides sideways, so F3 → μ F1 (each point
    # at its bound μ p_n, nearly all of it lateral); catches a wrong drift, bound or sign of F3
    r = solve_rolling(coarse("contact.friction_coefficient=0.3", "operation.slip_angle=10", *FULL))
    tr = r["traction"]
    assert r["converged"] and r["quality"]["trusted"], r["quality"]["reasons"]
    assert tr["sliding_fraction"] > 0.95
    assert tr["lateral_force_N"] == pytest.approx(0.3 * 11500, rel=0.02)
    assert abs(tr["lateral_force_N"]) <= 0.3 * r["load_N"] * (1 + 1e-9)  # never past the bound


def test_a_last_slip_ratio_step_that_fails_is_retried_in_smaller_steps(monkeypatch):
    # catches: the step onto κ itself accepted unconverged (rolling.keep_unconverged) without trying
    # smaller ones, as three braking points of the friction curves were
    from skroll.rolling import iteration

    tried, real = [], iteration.outer_iteration

    def first_fails(model, *args, **kwargs):
        out = real(model, *args, **kwargs)
        if args[3].slip is not None:
            tried.append(model.operation.slip_ratio)
            if len(tried) == 1:
                out = out.but(converged=False, reason="made to fail")
        return out

    monkeypatch.setattr(iteration, "outer_iteration", first_fails)
    r = solve_rolling(
        coarse(
            "contact.friction_coefficient=1.0",
            'operation.drive="slip_ratio"',
            "operation.slip_ratio=-0.02",
            "rolling.keep_unconverged=true",
        )
    )
    assert tried == [-0.02, -0.01, -0.02]
    assert r["converged"] and r["traction"]["slip_ratio"] == -0.02

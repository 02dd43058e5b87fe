"""Rolling solve: limits, balances, symmetry and reproducibility on a coarse mesh."""

import numpy as np
import pytest
from conftest import COARSE_ROLLING, MESH_24, MESH_36

from skroll.model import resolve
from skroll.rolling import solve_rolling
from skroll.scene import load_scene
from skroll.static import solve_static


def coarse(*overrides):
    return load_scene(overrides=COARSE_ROLLING + list(overrides))


@pytest.fixture(scope="module")
def paper(coarse_rolling_solve):
    return coarse_rolling_solve  # solve_rolling(coarse()), shared with test_rolling_friction


def test_load_and_free_rolling_met(paper):
    assert paper["converged"]
    assert paper["load_N"] == pytest.approx(11500.0, rel=1e-6)
    r = paper["rolling"]
    # torque relative to the load's moment arm scale F1·R0
    assert abs(r["axle_torque_Nmm"]) < 1e-6 * 11500.0 * 312.8
    assert r["rolling_resistance_N"] > 0 and not r["rk4_stability_exceeded"]
    # F_R by the dissipation against F_R by the drum's force less the outflow: the coarse mesh's
    # energy-balance residual, measured 6.9 %, checked to 2x
    assert r["rolling_resistance_N"] == pytest.approx(r["rolling_resistance_drum_N"] - r["energy_out_N"], rel=0.14)


def test_drum_torque_balances_dissipation_and_outflow():
    # twice the φ elements of the coarse mesh: residual measured 1.32 % (6.9 % on the coarse one),
    # checked to 2x; and the reported residual within the same bound
    r = solve_rolling(coarse("mesh.n_fine=48"))["rolling"]
    balance = r["rolling_resistance_N"] + r["energy_out_N"]
    assert r["rolling_resistance_drum_N"] == pytest.approx(balance, rel=0.027)
    assert 0 < r["energy_balance_error"] < 0.027
    # a third route, the stress power ∮ σ : dε/dφ (not the flow's f̃ S:S): measured 2.3 % below, to 2x
    assert r["rolling_resistance_stress_power_N"] == pytest.approx(r["rolling_resistance_N"], rel=0.046)


def test_peak_pressure_moves_toward_inlet(paper):
    static = solve_static(coarse("drum.radius=1000.0"))
    x2, p = np.array(paper["profile"]["x2_mm"]), np.array(paper["profile"]["pressure_MPa"])
    xs, ps = np.array(static["profile"]["x2_mm"]), np.array(static["profile"]["pressure_MPa"])
    centroid = (x2 * p).sum() / p.sum()
    assert centroid < (xs * ps).sum() / ps.sum() - 0.5  # inlet is at negative x2


def test_elastic_rubber_rolls_without_resistance():
    r = solve_rolling(coarse("rubber.viscous_shear_modulus=0.0"))
    assert r["rolling"]["coefficient"] < 1e-4
    p = np.array(r["profile"]["pressure_MPa"])
    # symmetric about the contact centre (the node grid is symmetric about x2 = 0); adhesion
    # shear is not antisymmetric (stick accumulates from the inlet), which shifts p by ~1 %
    assert np.allclose(p, p[::-1], atol=0.02 * p.max())
    # the same footprint as the immovable tire pressed frictionless on the drum
    static = solve_static(
        coarse("rubber.viscous_shear_modulus=0.0", "drum.radius=1000.0", 'static.modulus="instantaneous"')
    )
    assert np.allclose(p, static["profile"]["pressure_MPa"], atol=0.03 * p.max())
    assert r["contact"]["length_mm"] == pytest.approx(static["contact"]["length_mm"], rel=0.1)


def test_resistance_vanishes_at_both_ends_of_the_relaxation_rate():
    b = [1e-5, 1e-2, 0.147, 10.0, 1e4]
    f = [solve_rolling(coarse(f"rubber.b_over_omega={v}"))["rolling"]["rolling_resistance_N"] for v in b]
    k = int(np.argmax(f))
    assert 0 < k < len(b) - 1
    assert f[0] < 0.01 * f[k] and f[-1] < 0.01 * f[k]


def test_explicit_start_converges_to_the_implicit_answer(paper):
    """rk4 marches while far from convergence, implicit ones to finish: the implicit fixed point.

    (The coarse mesh's φ steps are too long for rk4 here, h·λ 2.4; twice as many are not.)
    Solved to 1e-8 so that the stopping error does not hide the difference: measured F_R, F_R,drum
    and s 4e-9, 5e-11, 2e-9 apart and the approach 5e-10 (at the default 1e-6: 1e-7..4e-7, 7e-8).
    """
    fine_phi = "mesh.n_fine=48"
    mixed = solve_rolling(coarse(fine_phi, "rolling.tolerance=1e-8"))
    implicit = solve_rolling(coarse(fine_phi, "rolling.explicit_until=0", "rolling.tolerance=1e-8"))
    assert implicit["solver"]["explicit_marches"] == 0
    assert mixed["solver"]["explicit_marches"] > 0 and mixed["solver"]["implicit_marches"] >= 2
    assert mixed["rolling"]["integrator"] == "implicit"
    for key in ("rolling_resistance_N", "rolling_resistance_drum_N", "slip_mm_per_rad"):
        assert mixed["rolling"][key] == pytest.approx(implicit["rolling"][key], rel=1e-7)
    assert mixed["approach_mm"] == pytest.approx(implicit["approach_mm"], rel=1e-8)
    # with the same answer as rk4 throughout would not give: the integrators differ by more
    rk4 = solve_rolling(coarse(fine_phi, "rolling.integrator=rk4"))
    assert abs(rk4["rolling"]["rolling_resistance_N"] / implicit["rolling"]["rolling_resistance_N"] - 1) > 1e-5


def test_stopping_error_estimate_bounds_the_error_left():
    """The solve stops when change · ρ/(1 − ρ) < tolerance; against a run to 1e-10, the
    displacement really is that close (within 3× the bound), and F_R closer still.

    At tolerance 1e-7 measured 3.1e-8 in u and 1.9e-9 in F_R (estimate 1.2e-8); at the default
    1e-6 the error, 1.3e-6, would sit within 2.4× of 3e-6, hence the tighter run.
    """
    stopped = solve_rolling(coarse("rolling.tolerance=1e-7"))
    tight = solve_rolling(coarse("rolling.tolerance=1e-10"))
    assert tight["solver"]["iterations"] > stopped["solver"]["iterations"]
    u, u_tight = stopped.point_data["displacement"], tight.point_data["displacement"]
    assert np.abs(u - u_tight).max() / np.abs(u_tight).max() < 3e-7
    assert stopped["rolling"]["rolling_resistance_N"] == pytest.approx(
        tight["rolling"]["rolling_resistance_N"], rel=1e-7
    )
    assert stopped["solver"]["history"][-1]["estimated_error"] < 1e-7


def test_half_model_equals_full_model(paper):
    full = solve_rolling(coarse("mesh.half_model=false"))
    for key in ("rolling_resistance_N", "rolling_resistance_drum_N", "slip_mm_per_rad"):
        assert full["rolling"][key] == pytest.approx(paper["rolling"][key], rel=1e-6)
    assert full["approach_mm"] == pytest.approx(paper["approach_mm"], rel=1e-7)


def test_plane_strain_roller_rolls():
    r = solve_rolling(
        coarse(
            "mesh.half_model=false",
            "mesh.plane_strain=true",
            "operation.load=3000.0",
            "mesh.n_fine=48",
            "mesh.n_radial=8",
        )
    )
    assert r["converged"] and r["load_N"] == pytest.approx(3000.0, rel=1e-6)
    assert r["rolling"]["rolling_resistance_N"] > 0
    assert r["rolling"]["energy_balance_error"] < 0.01
    # F_R by the dissipation against the drum's force less the outflow: measured 0.23 %, checked to 2x
    ro = r["rolling"]
    assert ro["rolling_resistance_N"] == pytest.approx(ro["rolling_resistance_drum_N"] - ro["energy_out_N"], rel=0.005)


def test_identical_runs_give_identical_numbers(paper):
    again = solve_rolling(coarse())
    assert again["rolling"] == paper["rolling"]
    assert again["profile"] == paper["profile"]


def test_energy_balance_residual_falls_under_refinement(paper):
    finer = solve_rolling(load_scene(overrides=MESH_36))
    coarser = solve_rolling(load_scene(overrides=MESH_24))
    assert finer["rolling"]["energy_balance_error"] < 0.5 * coarser["rolling"]["energy_balance_error"]


@pytest.mark.slow
def test_energy_balance_below_one_percent_on_default_mesh():
    r = solve_rolling(load_scene())
    assert r["rolling"]["energy_balance_error"] < 0.01


def test_cycling_contact_set_is_frozen_and_reported():
    """Two tread points flip for ever here; the solve freezes the set and says what that costs."""
    r = solve_rolling(
        load_scene(
            overrides=[
                "mesh.n_fine=24",
                "mesh.n_radial=4",
                "mesh.n_axial=3",
                "mesh.fine_half_angle=0.15",
                "drum.radius=inf",
                "operation.load=17000",
            ]
        )
    )
    c = r["contact"]
    assert r["converged"] and c["active_set_frozen"]
    assert 0 < c["inconsistent_points"] <= 4 and c["inconsistent_pressure_MPa"] > 0
    assert r["load_N"] == pytest.approx(17000.0, rel=1e-6)


def test_full_revolution_agrees_with_sector_when_the_flow_relaxes_in_it(paper):
    """At ε0 = 0.01 almost no stored energy leaves the ±π/3 sector (E_out ≪ F_R): the closed
    ring must give the same F_R; nothing leaves it, and its viscous strain is periodic."""
    ring = solve_rolling(coarse("mesh.full_revolution=true"))
    r = ring["rolling"]
    assert ring["converged"] and r["full_revolution"]
    assert r["energy_out_N"] == 0.0 and r["periodicity_error"] < 1e-8
    assert paper["rolling"]["energy_out_N"] < 0.01 * paper["rolling"]["rolling_resistance_N"]
    assert r["rolling_resistance_N"] == pytest.approx(paper["rolling"]["rolling_resistance_N"], rel=5e-3)


def test_unconverged_solve_stops_or_is_marked():
    from skroll.rolling import RollingNotConverged

    with pytest.raises(RollingNotConverged, match="max_iterations") as err:
        solve_rolling(coarse("rolling.max_iterations=3"))
    assert len(err.value.history) == 3
    kept = solve_rolling(coarse("rolling.max_iterations=3", "rolling.keep_unconverged=true"))
    assert kept["converged"] is False and "max_iterations" in kept["reason"]


def test_set_history_names_the_members_of_a_cycle():
    # A, B, C, A: the points that differ among A, B, C are the cycle's; a point the same in all is not
    from skroll.numerics.active_set import SetHistory

    A = np.array([1, 1, 0, 0, 1], bool)
    B = np.array([1, 0, 1, 0, 1], bool)
    C = np.array([1, 1, 1, 0, 1], bool)
    h = SetHistory()
    assert all(h.cycle_members(s) is None for s in (A, B, C))
    np.testing.assert_array_equal(h.cycle_members(A), [False, True, True, False, False])


def test_sink_check_counts_the_contact_set_solved_for():
    # a point pinned out of a cycling set and pressed in is the quality gate's to flag, not a penalty
    # too soft: check_scope measures the sink at the points in the set only (when it is given)
    from types import SimpleNamespace

    from skroll.checks.scope import ScopeError, check_scope

    scene = load_scene()
    n3, nphi = 3, 9
    disc = SimpleNamespace(
        tread=SimpleNamespace(x2=np.zeros(n3 * nphi)), surface=SimpleNamespace(weight=np.ones((n3, nphi)))
    )
    overlap = np.full(n3 * nphi, -1.0)
    overlap[4] = 0.05  # in contact, a sink of 2 % of the approach
    overlap[13] = 1.0  # pinned out, pressed in by 1 mm
    active = overlap > 0
    active[13] = False
    check_scope(resolve(scene), 2.5, overlap, disc, active)  # no error
    with pytest.raises(ScopeError, match="normal_penalty"):
        check_scope(resolve(scene), 2.5, overlap, disc)

"""The teaching examples run (fast mode) and show what their docstrings say they show."""

import importlib.util
import logging
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def load(name):
    """Import examples/<name>.py as a module (the examples are scripts, not a package)."""
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module", autouse=True)
def quiet():
    logger = logging.getLogger("skroll")
    level = logger.level
    logger.setLevel(logging.ERROR)  # the rk4 march of example 1 warns, as it should
    yield
    logger.setLevel(level)


@pytest.fixture(scope="module")
def ex01():
    return load("ex01_material_point").main(fast=True)


@pytest.fixture(scope="module")
def ex02():
    return load("ex02_hertz_contact").main(fast=True)


@pytest.fixture(scope="module")
def ex03():
    return load("ex03_rubber_roller").main(fast=True)


@pytest.fixture(scope="module")
def ex04():
    return load("ex04_solid_tire").main(fast=True)


@pytest.fixture(scope="module")
def ex05():
    return load("ex05_drum_to_road").main(fast=True)


def test_hysteresis_loop_area_is_the_dissipated_energy(ex01):
    loop, dissipation = np.array(ex01["loop_area_MPa"]), np.array(ex01["dissipation_MPa"])
    assert np.all(loop > 0)
    assert loop == pytest.approx(dissipation, rel=0.02)
    # a larger amplitude loses more per cycle
    assert np.all(np.diff(loop) > 0)


def test_loss_peaks_inside_the_epsilon0_range(ex01):
    loss = np.array(ex01["loss_vs_epsilon0_MPa"])  # (n_eps0, n_amp)
    k = np.argmax(loss, axis=0)
    assert np.all((0 < k) & (k < loss.shape[0] - 1))


def test_implicit_march_is_right_where_rk4_is_not(ex01):
    by = {s["integrator"]: s for s in ex01["stiff"] if s["steps_per_cycle"] == 200}
    assert abs(by["implicit"]["loss_error"]) < 1e-3
    rk4 = by["rk4"]
    # the rk4 path stays bounded just under the stability limit, is wrong by > 5 %, and is flagged
    assert rk4["max_step_stiffness"] < 2.7853 and rk4["rk4_stability_exceeded"]
    assert abs(rk4["loss_error"]) > 0.05
    # its own loop area and dissipation disagree: the second, independent check
    assert abs(rk4["loop"] / rk4["dissipation"] - 1) > 0.05


def test_hertz_peak_and_half_width(ex02):
    stiff = [s for s in ex02["sweep"]["nodal"] if s["kn"] >= 2000]
    assert stiff
    for s in stiff:
        assert abs(s["peak_error"]) < 0.03
        assert abs(s["half_width_error"]) < 0.03
    soft = ex02["sweep"]["nodal"][0]
    assert soft["kn"] == 20
    # a soft penalty lets the bodies overlap: the contact comes out wider and lower than Hertz
    assert soft["half_width_error"] > 0.03 and soft["peak_error"] < 0


def test_rolling_resistance_peaks_strictly_inside_the_relaxation_range(ex03):
    F = np.array(ex03["rolling_resistance_N"])
    k = int(np.argmax(F))
    assert 0 < k < len(F) - 1
    assert F[0] < 0.05 * F[k] and F[-1] < 0.05 * F[k]


def test_rolling_pressure_moves_toward_the_inlet(ex03):
    # the inlet is at negative x2; the static profile is symmetric
    assert ex03["rolling"]["centroid_mm"] < ex03["static"]["centroid_mm"] - 0.2
    assert ex03["rolling"]["peak_x2_mm"] < 0


def test_solid_tire_heat_and_viscous_strain(ex04):
    r = ex04["rolling"]
    assert ex04["heat_total_W"] == pytest.approx(r["dissipated_power_W"], rel=1e-6)
    assert ex04["recomputed_viscous_strain_difference"] < 1e-6
    # rolling moves the pressure toward the inlet (x2 < 0); the static centroid is on the axle
    assert r["pressure_centroid_x2_mm"] < ex04["static_flat"]["pressure_centroid_x2_mm"] - 1.0
    assert abs(ex04["static_flat"]["pressure_centroid_x2_mm"]) < 1e-6
    assert r["energy_balance_error"] < 0.05


def test_resistance_grows_with_load_and_is_lower_on_the_road(ex05):
    drum = [c["F_R_N"] for c in ex05["drum_1000"]]
    road = [c["F_R_N"] for c in ex05["road"]]
    assert np.all(np.diff(drum) > 0) and np.all(np.diff(road) > 0)
    assert all(r < d for r, d in zip(road, drum))


@pytest.fixture(scope="module")
def ex06():
    return load("ex06_rolling_solve").main(fast=True)


def test_rolling_solve_closures_hold_at_the_entry_points(ex06):
    # c_l is the solve's unknown, u2(φ0_l) is recomputed from the converged displacement at the entry
    # angle found again from the overlap: the closure condition holds
    assert ex06["closure_check_mm"] < 1e-6
    assert np.all(np.isfinite(ex06["entry_angle_rad"]))
    assert ex06["d_mm"][0] == pytest.approx(0.0, abs=1e-9)  # the mid-plane line cannot move axially
    assert ex06["approach_mm"] == pytest.approx(ex06["reported_approach_mm"], rel=1e-12)
    assert ex06["slip_mm_per_rad"] == pytest.approx(ex06["reported_slip_mm_per_rad"], rel=1e-12)


def test_rolling_solve_history_rk4_first_then_implicit(ex06):
    rk4 = ex06["rk4_march"]
    assert len(rk4) == ex06["iterations"] == len(ex06["displacement_change"])
    assert sum(rk4) == ex06["explicit_marches"] > 0
    first_implicit = rk4.index(False, 1)  # iteration 1 is the start (no march)
    assert not any(rk4[first_implicit:])  # once implicit, implicit it stays
    # the iterations that decide convergence are implicit and the contact set has settled there
    assert not rk4[-1] and ex06["active_set_changes"][-1] == 0
    assert ex06["displacement_change"][-1] < ex06["result"]["scene"]["rolling"]["tolerance"] * 10
    assert ex06["rolling_resistance_N"][-1] == pytest.approx(ex06["F_R_N"], rel=1e-6)

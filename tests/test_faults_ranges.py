"""The fault suite, range classes: every numeric field in a plausible range (refused by name, with the
range and why), integers that fit, a quality gate on the heat, bounded work, and the Python API's
argument checks.  Most need no solve; the two that do use a 16 × 3 × 2 mesh."""

import math

import pytest

from skroll import SceneError, load_scene, solve_rolling, solve_static
from skroll.scene import CROSS_CHECKS, SCHEMA, default_scene, validate
from skroll.thermal.heating import steady_heating, warm_up

TINY = ["mesh.n_fine=16", "mesh.n_radial=3", "mesh.n_axial=2"]


def refused(*overrides):
    """The SceneError message of the scene with these overrides (fails if it loads)."""
    with pytest.raises(SceneError) as info:
        load_scene(overrides=list(overrides))
    return str(info.value)


# --- 1. plausible ranges --------------------------------------------------------------------------------

HUGE_AND_TINY = [
    # the cases that reached the solver, the mesher or an overflow before, each by its field
    ("operation.speed_kmh", "1e300"),
    ("thermal.conductivity", "1e300"),
    ("thermal.ambient_temperature", "5000"),
    ("thermal.reference_temperature", "-200"),
    ("thermal.rim_temperature", "1e300"),
    ("drum.radius", "1"),
    ("tire.outer_radius", "1e300"),
    ("tire.inner_radius", "1e-300"),
    ("tire.tread_width", "1e-300"),
    ("tire.base_width", "1e300"),
    ("rubber.bulk_modulus", "1e300"),
    ("rubber.bulk_modulus", "1e-300"),
    ("rubber.shear_modulus", "1e300"),
    ("rubber.viscous_shear_modulus", "1e300"),
    ("rubber.epsilon0", "1e-300"),
    ("rubber.b_over_omega", "1e300"),
    ("rubber.flow_exponent_m", "1e300"),
    ("contact.normal_penalty", "1e300"),
    ("contact.tangential_penalty", "1e300"),
    ("mesh.radial_ratio", "1e300"),
    ("mesh.radial_ratio", "1e-300"),
    ("mesh.fine_half_angle", "1e-300"),
    ("operation.load", "1e300"),
    ("operation.axle_torque", "1e300"),
    ("thermal.time_step", "1e-300"),
    ("thermal.heat_capacity", "1e300"),
    ("thermal.h_tread", "1e300"),
    ("thermal.wlf_c2", "1e300"),
    ("thermal.activation_energy", "1e300"),
    ("solver.rtol", "1e-300"),
    ("rolling.tolerance", "1e-300"),
]


@pytest.mark.parametrize(("field", "value"), HUGE_AND_TINY)
def test_an_implausible_value_is_refused_by_name_with_its_range_and_why(field, value):
    extra = ['operation.drive="axle_torque"'] if field == "operation.axle_torque" else []
    message = refused(f"{field}={value}", *extra)
    assert message.startswith(field) or f" {field} " in message or f"{field} =" in message, message
    assert "must be" in message and ":" in message.split("must be", 1)[1] + ":", message
    # the reason follows the range, in parentheses or after a colon
    assert "(" in message.split("must be", 1)[1], message


def test_a_bounded_row_says_why():
    """Every numeric row has a lower and an upper bound (or allows +inf, or is bounded by a cross check),
    and a row whose range is physics says why."""
    cross_bounded = {"operation.speed_kmh", "operation.axle_torque"}  # by skroll.ranges.RANGE_CHECKS
    for section, fields in SCHEMA.items():
        for key, row in fields.items():
            if row["type"] not in ("float", "int"):
                continue
            name = f"{section}.{key}"
            lower = "gt" in row or "ge" in row or "range" in row
            upper = "lt" in row or "le" in row or "range" in row or row.get("allow_inf") or row["type"] == "int"
            assert (lower and upper) or name in cross_bounded, name
            assert ("range" in row) == ("why" in row) and row.get("why", "x"), name


def test_the_speed_ceiling_is_half_the_shear_wave_speed():
    """ρ V² ≤ (G + G*)/4 with ρ = 1.1e-9 t/mm³: 144.6 km/h for the paper's rubber (docs/model.md §2.6)."""
    assert load_scene(overrides=["operation.speed_kmh=144"])["operation"]["speed_kmh"] == 144
    message = refused("operation.speed_kmh=145")
    assert "operation.speed_kmh = 145.0" in message and "inertia" in message


def test_the_moduli_make_a_solid():
    assert "rubber.bulk_modulus" in refused("rubber.bulk_modulus=1", "rubber.shear_modulus=3.9")  # ν < 0
    assert "rubber.bulk_modulus" in refused("rubber.bulk_modulus=1e6")  # K/(G + G*) > 1e5


def test_the_wlf_pole_is_refused_before_solving():
    message = refused("thermal.wlf_c2=10", "thermal.ambient_temperature=10")
    assert "thermal.wlf_c2" in message and "pole" in message


def test_the_default_scene_and_the_paper_values_pass():
    validate(default_scene())
    load_scene(overrides=["contact.normal_penalty=1e7", "drum.radius=10", "operation.load=1e-9"])


# --- 2. integers that fit; --set without the digit limit -----------------------------------------------


def test_an_integer_beyond_32_bits_is_refused_by_name():
    message = refused(f"mesh.n_radial={2**40}")
    assert "mesh.n_radial" in message and "2147483647" in message


def test_a_400_digit_integer_in_set_is_refused_by_name():
    message = refused("mesh.n_fine=" + "9" * 400)
    assert message.startswith("mesh.n_fine") and "digits" in message


# --- 3. the heat's quality gate ----------------------------------------------------------------------------


def test_a_heat_problem_without_a_heat_path_is_refused_before_solving():
    no_path = ["thermal.convection=given", "thermal.h_tread=0", "thermal.h_side=0", "thermal.h_rim=0"]
    for law in ("wlf", "arrhenius", "none"):
        with pytest.raises(SceneError, match="no heat path") as info:
            steady_heating(load_scene(overrides=TINY + no_path + [f"thermal.shift_law={law}"]))
        assert "thermal.h_rim" in str(info.value) and "thermal.rim" in str(info.value)


def test_the_heat_result_carries_heat_checks_and_an_overheated_core_is_not_trusted():
    """A shift law too weak to regulate (C1 = 0.1) lets the core pass 200 degC: untrusted, naming the law.
    Without a shift the temperature does not enter the rubber: no ceiling, the floor and balances hold."""
    h = steady_heating(load_scene(overrides=TINY + ["thermal.wlf_c1=0.1"]))
    q = h.result.quality
    checks = {c["name"]: c for c in q.checks}
    assert {"converged", "energy_balance", "heat_source", "heat_balance", "temperature_floor"} <= set(checks)
    assert h.thermal["peak_temperature_C"] > 200.0 and not checks["temperature_ceiling"]["passed"]
    assert not q.trusted and any("200 degC" in r and "thermal.shift_law" in r for r in q.reasons)
    assert h.result.summary["quality"]["trusted"] is False
    none = steady_heating(load_scene(overrides=TINY + ["thermal.shift_law=none"])).result.quality
    checks = {c["name"]: c for c in none.checks}
    assert "temperature_ceiling" not in checks
    assert all(checks[n]["passed"] for n in ("heat_source", "heat_balance", "temperature_floor"))


# --- 4. bounded work ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("minutes", [1e9, math.inf, math.nan, -1.0])
def test_warm_up_refuses_minutes_out_of_range_by_name(minutes):
    with pytest.raises(SceneError, match="--minutes"):
        warm_up(load_scene(overrides=TINY), minutes)


def test_a_tiny_time_step_is_refused_by_its_count():
    scene = load_scene(overrides=TINY + ["thermal.time_step=0.01"])
    with pytest.raises(SceneError, match=r"thermal\.time_step.*force"):
        warm_up(scene, 1e4)


def test_a_billion_stick_load_steps_are_refused_before_solving():
    scene = load_scene(overrides=TINY + ["contact.static_tangential=stick", "static.load_steps=1000000000"])
    with pytest.raises(SceneError, match=r"static\.load_steps.*force"):
        solve_static(scene)


@pytest.mark.parametrize("field", ["solver.max_iterations", "rolling.max_iterations", "thermal.max_iterations"])
def test_iteration_caps_have_a_ceiling(field):
    assert field in refused(f"{field}=1000000000")


# --- 5. the Python API checks its arguments ----------------------------------------------------------------


@pytest.mark.parametrize("solve", [solve_rolling, solve_static, steady_heating])
@pytest.mark.parametrize("scene", [None, "scene.toml", 3])
def test_a_scene_that_is_no_scene_is_a_type_error_naming_it(solve, scene):
    with pytest.raises(TypeError, match="scene"):
        solve(scene)


@pytest.mark.parametrize("solve", [solve_rolling, solve_static])
@pytest.mark.parametrize(("argument", "value"), [("start", "warm"), ("start", 3), ("disc", "mesh"), ("disc", 1)])
def test_a_garbage_start_or_disc_is_a_type_error_naming_it(solve, argument, value):
    with pytest.raises(TypeError, match=rf"{argument}\b.*(RollingResult|Discretization)"):
        solve(load_scene(overrides=TINY), **{argument: value})


@pytest.mark.parametrize(("argument", "value"), [("disc", "mesh"), ("cold", "warm")])
def test_heating_checks_disc_and_cold(argument, value):
    with pytest.raises(TypeError, match=argument):
        steady_heating(load_scene(overrides=TINY), **{argument: value})
    with pytest.raises(TypeError, match="minutes"):
        warm_up(load_scene(overrides=TINY), "30")


def test_one_override_string_is_one_override():
    assert load_scene(overrides="operation.load=9000")["operation"]["load"] == 9000.0


def test_cross_checks_still_a_list():
    assert callable(CROSS_CHECKS[0])

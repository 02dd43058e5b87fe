"""The fault suite, solver classes (the output, sweep and size classes are in test_faults_*.py):
nonsense must not pass as a trusted answer, errors name their field, and the Python API
re-validates what it is given."""

import math

import pytest
from conftest import MESH_24

from skroll import SceneError, ScopeError, load_scene, solve_rolling, solve_static
from skroll.checks.quality import LIMITS
from skroll.model import resolve
from skroll.numerics.discretize import discretize


def coarse(*extra):
    return load_scene(overrides=MESH_24 + list(extra))


def failed(result):
    return {c["name"] for c in result["quality"]["checks"] if not c["passed"]}


def test_default_coarse_rolling_and_static_are_trusted():
    r = solve_rolling(coarse())
    q = r["quality"]
    assert (
        q["trusted"]
        and q["reasons"] == []
        and {c["name"] for c in q["checks"]}
        >= {"energy_balance", "patch_resolved", "load_met", "torque_met", "rk4_stable", "rolling_resistance_sign"}
    )
    assert solve_static(coarse())["quality"]["trusted"]


def test_vanishing_load_is_not_trusted():
    """10⁻⁹ N: F_R is rounding noise (energy residual ~10⁷ %) and the patch falls between two points."""
    r = solve_rolling(coarse("operation.load=1e-9"))
    assert r["converged"] and not r["quality"]["trusted"]
    assert {"energy_balance", "patch_resolved"} <= failed(r)
    assert any("operation.load" in reason for reason in r["quality"]["reasons"])


def test_mesh_too_coarse_for_the_patch_is_not_trusted():
    """mesh.n_fine = 2: F_R by dissipation ~90× F_R by drum torque, one tread point per line in contact."""
    r = solve_rolling(load_scene(overrides=["mesh.n_fine=2"]))
    assert not r["quality"]["trusted"] and {"energy_balance", "patch_resolved"} <= failed(r)
    assert any("mesh.n_fine = 2" in reason for reason in r["quality"]["reasons"])
    ro = r["rolling"]
    assert ro["rolling_resistance_N"] > 10 * ro["rolling_resistance_drum_N"]  # the nonsense the gate catches


def test_thin_tire_at_small_load_is_refused_or_untrusted():
    """A 0.1 mm rubber layer at 100 N: the default kn is less than 10× the layer's stiffness (refused naming
    the penalty); with a stiffer penalty it solves, but its patch is a fraction of a point spacing."""
    thin = ["tire.inner_radius=312.7", "operation.load=100"]
    with pytest.raises(ScopeError, match="contact.normal_penalty"):
        solve_rolling(coarse(*thin))
    r = solve_rolling(coarse(*thin, "contact.normal_penalty=1e5", "contact.tangential_penalty=1e5"))
    assert not r["quality"]["trusted"] and "patch_resolved" in failed(r)


def test_energy_limit_is_the_stated_one():
    r = solve_rolling(coarse())
    check = next(c for c in r["quality"]["checks"] if c["name"] == "energy_balance")
    assert check["limit"] == LIMITS["energy_balance"]
    assert math.isclose(check["value"], r["rolling"]["energy_balance_error"])


@pytest.mark.parametrize(
    ("override", "field"),
    [
        ("contact.normal_penalty=1e-9", "contact.normal_penalty"),
        ("contact.tangential_penalty=1e-6", "contact.tangential_penalty"),
        ("drum.radius=10", "drum.radius"),
        ("operation.load=200000", "operation.load"),
    ],
)
def test_rolling_errors_name_the_field(override, field):
    with pytest.raises(ScopeError, match=field.replace(".", r"\.")):
        solve_rolling(coarse(override))


@pytest.mark.parametrize("solve", [solve_static, solve_rolling])
def test_mesh_without_a_contact_point_names_the_mesh(solve):
    """mesh.n_fine = 1: one 188 mm element across the fine zone, no tread point in the patch (leaked a
    numpy LinAlgError from the rolling solve before)."""
    with pytest.raises(ScopeError, match=r"mesh\.n_fine = 1"):
        solve(load_scene(overrides=["mesh.n_fine=1"]))


@pytest.mark.parametrize(
    ("section", "key", "value"),
    [("operation", "speed_kmh", -60.0), ("operation", "load", -1.0), ("drum", "radius", -1000.0)],
)
@pytest.mark.parametrize("solve", [solve_static, solve_rolling])
def test_a_scene_mutated_after_loading_is_validated_again(solve, section, key, value):
    scene = coarse()
    scene[section][key] = value
    with pytest.raises(SceneError, match=rf"{section}\.{key}"):
        solve(scene)


def test_a_scene_without_a_section_says_which():
    scene = coarse()
    del scene["rubber"]
    with pytest.raises(SceneError, match=r"\[rubber\]"):
        solve_rolling(scene)


def test_a_discretization_of_another_geometry_is_refused():
    disc = discretize(resolve(coarse()).geometry)
    with pytest.raises(SceneError, match=r"\[tire\]"):
        solve_static(coarse("tire.tread_width=120"), disc=disc)
    # the same geometry with another load or rubber may reuse it
    assert solve_static(coarse("operation.load=9000", "rubber.shear_modulus=4.5"), disc=disc)["converged"]


def test_cli_prints_the_reasons_and_exits_with_its_own_code(tmp_path, capsys):
    from skroll.cli import main
    from skroll.cli.common import EXIT_OK, EXIT_UNTRUSTED

    args = ["roll", "--set", "mesh.n_fine=2", "--quiet", "--out", str(tmp_path)]
    assert main(args) == EXIT_UNTRUSTED
    out = capsys.readouterr().out
    assert "NOT TRUSTED" in out and "mesh.n_fine = 2" in out
    assert (tmp_path / "results.json").exists()  # written, and marked
    assert main(args + ["--accept-untrusted"]) == EXIT_OK

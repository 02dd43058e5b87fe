"""Scenes: defaults, TOML files, --set overrides, round trip, and every class of bad input."""

import math
import os
import re

import pytest

from skroll.scene import SCHEMA, SceneError, default_scene, load_scene, scene_to_toml, validate


def raises(*fragments):
    """pytest.raises(SceneError) whose message contains every fragment, in order."""
    return pytest.raises(SceneError, match=".*".join(map(re.escape, fragments)))


def test_default_scene_is_the_papers_scene():
    scene = validate(default_scene())
    assert scene == default_scene()
    assert scene["tire"]["outer_radius"] == 312.8
    assert scene["tire"]["inner_radius"] == 272.8
    assert scene["rubber"]["bulk_modulus"] == 108.0
    assert scene["rubber"]["shear_modulus"] == 3.9
    assert scene["rubber"]["viscous_shear_modulus"] == 3.2
    assert scene["rubber"]["b_over_omega"] == 0.147
    assert scene["drum"]["radius"] == 1000.0
    assert scene["contact"]["normal_penalty"] == scene["contact"]["tangential_penalty"] == 2000.0
    assert scene["mesh"]["phi_minus"] == -math.pi / 3 == -1.0471975511965976
    assert scene["mesh"]["phi_plus"] == math.pi / 3
    assert load_scene() == scene


def test_default_scene_is_a_fresh_copy():
    default_scene()["tire"]["outer_radius"] = 1.0
    assert default_scene()["tire"]["outer_radius"] == 312.8


def test_every_field_is_declared_completely():
    for section, fields in SCHEMA.items():
        for key, field in fields.items():
            assert field["type"] in ("float", "int", "bool") or isinstance(field["type"], tuple), key
            assert field["doc"], f"{section}.{key}"


def test_validate_promotes_ints_and_leaves_its_argument_alone():
    scene = default_scene()
    scene["tire"]["outer_radius"] = 313
    resolved = validate(scene)
    assert type(resolved["tire"]["outer_radius"]) is float
    assert type(scene["tire"]["outer_radius"]) is int
    assert type(resolved["mesh"]["n_fine"]) is int


def test_toml_file_merges_over_defaults(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text('[tire]\nouter_radius = 320\n[drum]\nradius = inf\n[contact]\nstatic_tangential = "stick"\n')
    scene = load_scene(path)
    assert scene["tire"]["outer_radius"] == 320.0
    assert type(scene["tire"]["outer_radius"]) is float
    assert scene["tire"]["inner_radius"] == 272.8
    assert scene["drum"]["radius"] == math.inf
    assert scene["contact"]["static_tangential"] == "stick"
    expected = default_scene()
    expected["tire"]["outer_radius"] = 320.0
    expected["drum"]["radius"] = math.inf
    expected["contact"]["static_tangential"] = "stick"
    assert scene == expected


def test_overrides_apply_after_the_file(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text("[operation]\nload = 9000.0\n")
    assert load_scene(path, ["operation.load=8000"])["operation"]["load"] == 8000.0


def test_invalid_toml_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[tire\n")
    with raises(str(path), "invalid TOML"):
        load_scene(path)


@pytest.mark.parametrize(
    "text, section, key, value",
    [
        ("drum.radius=inf", "drum", "radius", math.inf),
        ("drum.radius=+inf", "drum", "radius", math.inf),
        ("mesh.half_model=false", "mesh", "half_model", False),
        ("solver.rtol=1e-8", "solver", "rtol", 1e-8),
        ("rubber.epsilon0=0.003", "rubber", "epsilon0", 0.003),
        ("mesh.n_fine=12", "mesh", "n_fine", 12),
        ("operation.load=9000", "operation", "load", 9000.0),
        (" operation.load = 9000.5 ", "operation", "load", 9000.5),
        ("contact.static_tangential=stick", "contact", "static_tangential", "stick"),
        ('contact.static_tangential="stick"', "contact", "static_tangential", "stick"),
    ],
)
def test_override_values(text, section, key, value):
    scene = load_scene(overrides=[text])
    assert scene[section][key] == value
    assert type(scene[section][key]) is type(value)


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {("drum", "radius"): math.inf, ("mesh", "plane_strain"): True, ("mesh", "half_model"): False},
        {
            ("rubber", "epsilon0"): 0.0123456789012345,
            ("solver", "rtol"): 1e-12,
            ("mesh", "phi_minus"): -math.pi,
            ("static", "modulus"): "instantaneous",
            ("mesh", "n_fine"): 7,
        },
    ],
)
def test_round_trip(tmp_path, changes):
    scene = default_scene()
    for (section, key), value in changes.items():
        scene[section][key] = value
    path = tmp_path / "scene.toml"
    path.write_text(scene_to_toml(scene))
    loaded = load_scene(path)
    assert loaded == scene
    assert all(type(loaded[s][k]) is type(scene[s][k]) for s in scene for k in scene[s])


# One test for each class of bad input; each message names the field and the value or range.


def test_inner_radius_not_below_outer():
    with raises("tire.inner_radius = 320.0", "must be < tire.outer_radius (312.8)"):
        load_scene(overrides=["tire.inner_radius=320.0"])
    with raises("tire.inner_radius = 312.8", "must be < tire.outer_radius (312.8)"):
        load_scene(overrides=["tire.inner_radius=312.8"])


@pytest.mark.parametrize("key", ["tread_width", "base_width"])
@pytest.mark.parametrize("value", ["0", "-1.5"])
def test_width_not_positive(key, value):
    with raises(f"tire.{key} = {float(value)!r}", "must be > 0"):
        load_scene(overrides=[f"tire.{key}={value}"])


@pytest.mark.parametrize("key", ["shear_modulus", "viscous_shear_modulus", "b_over_omega", "flow_exponent_m"])
def test_negative_modulus(key):
    with raises(f"rubber.{key} = -1.0", "must be >= 0"):
        load_scene(overrides=[f"rubber.{key}=-1"])


def test_bulk_modulus_zero():
    with raises("rubber.bulk_modulus = 0.0", "must be > 0"):
        load_scene(overrides=["rubber.bulk_modulus=0"])


def test_no_shear_stiffness():
    with raises("rubber.shear_modulus + rubber.viscous_shear_modulus = 0.0 + 0.0", "must be > 0"):
        load_scene(overrides=["rubber.shear_modulus=0", "rubber.viscous_shear_modulus=0"])
    # One branch alone is a valid rubber.
    assert load_scene(overrides=["rubber.shear_modulus=0"])["rubber"]["shear_modulus"] == 0.0


@pytest.mark.parametrize("key", ["normal_penalty", "tangential_penalty"])
@pytest.mark.parametrize("value", ["0", "-2000"])
def test_penalty_not_positive(key, value):
    with raises(f"contact.{key} = {float(value)!r}", "must be > 0"):
        load_scene(overrides=[f"contact.{key}={value}"])


@pytest.mark.parametrize("value", ["0", "-11500"])
def test_load_not_positive(value):
    with raises(f"operation.load = {float(value)!r}", "must be > 0"):
        load_scene(overrides=[f"operation.load={value}"])


@pytest.mark.parametrize(
    "text, fragments",
    [
        ("mesh.phi_minus=-3.2", ("mesh.phi_minus = -3.2", f"must be >= {-math.pi!r} and < 0")),
        ("mesh.phi_plus=3.2", ("mesh.phi_plus = 3.2", f"must be > 0 and <= {math.pi!r}")),
        ("mesh.phi_minus=0.5", ("mesh.phi_minus = 0.5", "< 0")),
        (
            "mesh.fine_half_angle=1.5",
            ("mesh.fine_half_angle = 1.5", f"must be < min(-mesh.phi_minus, mesh.phi_plus) ({math.pi / 3!r})"),
        ),
    ],
)
def test_sector_angles(text, fragments):
    with raises(*fragments):
        load_scene(overrides=[text])


@pytest.mark.parametrize("key", ["n_fine", "n_radial", "n_axial"])
def test_mesh_count_zero(key):
    with raises(f"mesh.{key} = 0", "must be >= 1"):
        load_scene(overrides=[f"mesh.{key}=0"])


def test_unknown_key_suggests_the_closest():
    with raises("tire.outer_radiu = 300", "unknown key", "did you mean tire.outer_radius?"):
        load_scene(overrides=["tire.outer_radiu=300"])
    with raises("tire.zzz = 1", "unknown key", "known keys in [tire]: outer_radius"):
        load_scene(overrides=["tire.zzz=1"])


def test_unknown_section(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text("[tyre]\nouter_radius = 300.0\n")
    with raises(
        "tyre.outer_radius = 300.0", "unknown section [tyre]", "did you mean [tire]?", "known sections: tire, rubber"
    ):
        load_scene(path)
    with raises("roling.slip = 0.1", "unknown section [roling]"):
        load_scene(overrides=["roling.slip=0.1"])


@pytest.mark.parametrize(
    "text, fragments",
    [
        ("tire.outer_radius=abc", ('tire.outer_radius = "abc"', "must be a number")),
        ("tire.outer_radius=[300]", ("tire.outer_radius = [300]", "must be a number")),
        ("mesh.n_fine=4.5", ("mesh.n_fine = 4.5", "must be an integer")),
        ("mesh.n_fine=48.0", ("mesh.n_fine = 48.0", "must be an integer")),
        ("tire.outer_radius=true", ("tire.outer_radius = true", "must be a number, not a boolean")),
        ("mesh.n_fine=true", ("mesh.n_fine = true", "must be an integer, not a boolean")),
        ("mesh.half_model=1", ("mesh.half_model = 1", "must be true or false")),
    ],
)
def test_wrong_type(text, fragments):
    with raises(*fragments):
        load_scene(overrides=[text])


@pytest.mark.parametrize("key", ["tire.outer_radius", "rubber.epsilon0", "drum.radius"])
def test_nan(key):
    with raises(f"{key} = nan", "not nan"):
        load_scene(overrides=[f"{key}=nan"])


@pytest.mark.parametrize("key", ["operation.load", "rubber.bulk_modulus", "mesh.phi_plus", "solver.rtol"])
def test_inf_where_finite_needed(key):
    with raises(f"{key} = inf", "must be finite"):
        load_scene(overrides=[f"{key}=inf"])


@pytest.mark.parametrize("value, message", [("-inf", "must be > 0"), ("nan", "not nan"), ("0", "must be > 0")])
def test_drum_radius_refused(value, message):
    with raises(f"drum.radius = {float(value)!r}", message):
        load_scene(overrides=[f"drum.radius={value}"])


@pytest.mark.parametrize(
    "text, fragments",
    [
        (
            "contact.static_tangential=slip",
            ('contact.static_tangential = "slip"', 'must be one of "frictionless", "stick"'),
        ),
        ("solver.linear=umfpack", ('solver.linear = "umfpack"', '"auto", "pardiso", "cholmod", "amg", "superlu"')),
        ("mesh.volumetric=3", ("mesh.volumetric = 3", 'must be one of "bbar", "full"')),
        ("mesh.quadrature=4", ("mesh.quadrature = 4", "must be >= 2 and <= 3")),
    ],
)
def test_bad_choice(text, fragments):
    with raises(*fragments):
        load_scene(overrides=[text])


def test_half_model_with_plane_strain():
    with raises("mesh.half_model = true", "plane strain has no x3 symmetry", "set mesh.half_model = false"):
        load_scene(overrides=["mesh.plane_strain=true"])
    scene = load_scene(overrides=["mesh.plane_strain=true", "mesh.half_model=false"])
    assert scene["mesh"]["plane_strain"] and not scene["mesh"]["half_model"]


@pytest.mark.parametrize(
    "text",
    ["tire.outer_radius", "outer_radius=300", "=300", "tire.=300", ".outer_radius=300", "tire.outer.radius=300", ""],
)
def test_malformed_override(text):
    with raises(f'malformed override "{text}"', "expected section.key=value"):
        load_scene(overrides=[text])


def test_incomplete_scene_refused():
    scene = default_scene()
    del scene["mesh"]["n_fine"]
    with raises("mesh.n_fine", "missing (default 48)"):
        validate(scene)
    scene = default_scene()
    del scene["solver"]
    with raises("missing section [solver]"):
        validate(scene)


def test_a_scene_path_that_is_not_a_regular_file_is_refused_before_it_is_read(tmp_path):
    # a FIFO would block the read for ever; a device reads without limit (or as an empty scene)
    fifo = tmp_path / "scene.toml"
    os.mkfifo(fifo)
    for path in (fifo, "/dev/null"):
        with pytest.raises(SceneError, match="not a regular file"):
            load_scene(path)

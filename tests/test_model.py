"""The scene resolved once (skroll.model) and the typed results (skroll.result)."""

import dataclasses
import json
import pickle
import warnings

import numpy as np
import pytest

from skroll import RollingResult, StaticResult, load_scene, solve_rolling, solve_static
from skroll.model import RECORDS, Model, resolve
from skroll.numerics.material import Rubber
from skroll.result import to_summary
from skroll.scene import SCHEMA, SceneError, validate

COARSE = ["mesh.n_fine=16", "mesh.n_radial=3", "mesh.n_axial=2"]


def test_every_record_has_the_fields_of_its_schema_section_in_order():
    assert list(RECORDS) == list(SCHEMA)
    for section, cls in RECORDS.items():
        assert [f.name for f in dataclasses.fields(cls)] == list(SCHEMA[section])
    assert RECORDS["rubber"] is Rubber
    assert [f.name for f in dataclasses.fields(Model)] == list(SCHEMA)


def test_a_model_gives_back_the_validated_scene_it_was_resolved_from():
    scene = load_scene(overrides=["operation.load=9000", "drum.radius=inf", "mesh.n_fine=30"])
    model = resolve(scene)
    assert model.scene == validate(scene)
    assert json.dumps(model.scene) == json.dumps(validate(scene))  # SCHEMA's order, section by section
    assert model.operation.load == 9000.0 and model.drum.radius == float("inf")
    assert resolve(model) is model


def test_records_are_frozen_and_picklable_for_worker_processes():
    model = resolve(load_scene())
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.tire.outer_radius = 1.0
    assert pickle.loads(pickle.dumps(model)) == model


def test_with_values_validates_like_a_scene():
    model = resolve(load_scene())
    heavier = model.with_values({"operation.load": 9000})
    assert heavier.operation.load == 9000.0 and model.operation.load == 11500.0
    with pytest.raises(SceneError, match="operation.load"):
        model.with_values({"operation.load": -1.0})


def test_load_scene_takes_values_by_name():
    assert load_scene(values={"operation.load": 9000})["operation"]["load"] == 9000.0
    both = load_scene(overrides=["operation.load=8000"], values={"operation.speed_kmh": 40})
    assert (both["operation"]["load"], both["operation"]["speed_kmh"]) == (8000.0, 40.0)


def test_resolve_refuses_what_is_not_a_scene_by_name():
    with pytest.raises(TypeError, match="scene"):
        resolve("scene.toml")
    with pytest.raises(TypeError, match="scene"):
        solve_static(None)


def test_the_geometry_decides_what_a_discretization_is_for():
    a = resolve(load_scene(overrides=COARSE))
    assert a.geometry == resolve(load_scene(overrides=COARSE + ["operation.load=9000"])).geometry
    assert a.geometry != resolve(load_scene(overrides=COARSE + ['contact.quadrature="gauss"'])).geometry


@pytest.fixture(scope="module")
def rolled():
    return solve_rolling(load_scene(overrides=COARSE))


def test_a_rolling_result_is_typed_and_its_summary_is_results_json(rolled):
    assert isinstance(rolled, RollingResult)
    assert isinstance(rolled.profile.x2_mm, np.ndarray)
    s = rolled.summary
    assert list(s)[:4] == ["mode", "converged", "scene", "mesh"]
    assert s["rolling"]["rolling_resistance_N"] == rolled.rolling.rolling_resistance_N
    assert s["profile"]["x2_mm"] == rolled.profile.x2_mm.tolist()
    assert s["scene"] == rolled.model.scene
    assert "reason" not in s and "thermal" not in s and "coulomb_residual" not in s["traction"]
    assert to_summary(rolled.but(reason="x", converged=False))["reason"] == "x"


def test_indexing_a_result_still_works_and_warns(rolled):
    with pytest.warns(DeprecationWarning, match="result.rolling"):
        value = rolled["rolling"]["rolling_resistance_N"]
    assert value == rolled.rolling.rolling_resistance_N
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert rolled.rolling.rolling_resistance_N > 0  # attributes do not warn


def test_a_static_result_has_no_rolling_fields():
    r = solve_static(load_scene(overrides=COARSE))
    assert isinstance(r, StaticResult) and not hasattr(r, "rolling")
    assert r.contact.active_set_frozen is None and "active_set_frozen" not in r.summary["contact"]
    assert r.summary["solver"]["iterations"] == r.solver.iterations

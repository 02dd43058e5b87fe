"""The command line writes the documented schema, refuses bad scenes, and is a thin layer."""

import json

import meshio
from conftest import FAST_STATIC, as_sets

from skroll.cli import main

FAST = as_sets(FAST_STATIC)


def test_static_writes_results_and_fields(tmp_path, capsys):
    code = main(["static", *FAST, "--set", "drum.radius=inf", "--out", str(tmp_path), "--quiet"])
    assert code == 0
    data = json.loads((tmp_path / "results.json").read_text())
    for key in ("mode", "converged", "scene", "mesh", "load_N", "approach_mm", "contact", "profile", "solver"):
        assert key in data
    assert data["mode"] == "static" and data["converged"] is True
    assert data["scene"]["drum"]["radius"] == "inf"
    assert set(data["mesh"]) >= {"elements", "nodes", "dofs"}
    assert set(data["contact"]) >= {"length_mm", "width_mm", "area_mm2", "peak_pressure_MPa", "peak_pressure_x2_mm"}
    assert len(data["profile"]["x2_mm"]) == len(data["profile"]["pressure_MPa"]) > 0
    assert set(data["solver"]) >= {"iterations", "linear_solves", "wall_time_s"}
    fields = meshio.read(tmp_path / "fields.vtu")
    assert {"displacement", "contact_pressure"} <= set(fields.point_data)
    assert "stress" in fields.cell_data
    assert "u0" in capsys.readouterr().out


def test_bad_scene_stops_with_named_field(tmp_path, capsys):
    code = main(["static", "--set", "tire.inner_radius=400", "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err
    assert "tire.inner_radius = 400.0" in err and "tire.outer_radius" in err
    assert not (tmp_path / "results.json").exists()


def test_overload_refused_as_beyond_small_strain(tmp_path, capsys):
    code = main(["static", *FAST, "--set", "operation.load=60000", "--out", str(tmp_path), "--quiet"])
    assert code == 2
    assert "small-strain" in capsys.readouterr().err
    assert not (tmp_path / "results.json").exists()


def test_patch_reaching_sector_edge_refused(tmp_path, capsys):
    code = main(
        [
            "static",
            *FAST,
            "--set",
            "mesh.phi_minus=-0.06",
            "--set",
            "mesh.phi_plus=0.06",
            "--set",
            "mesh.fine_half_angle=0.04",
            "--out",
            str(tmp_path),
            "--quiet",
        ]
    )
    assert code == 2
    assert "sector edge" in capsys.readouterr().err


def test_missing_scene_file(tmp_path, capsys):
    assert main(["static", str(tmp_path / "nope.toml"), "--out", str(tmp_path)]) == 1
    assert "nope.toml" in capsys.readouterr().err

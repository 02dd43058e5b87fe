"""skroll sweep: Cartesian product, CSV, resume, failure handling, local processes and Dask."""

import csv
import math

import pytest

from skroll.scene import load_scene
from skroll.sweep import (CSV_COLUMNS, SweepError, _reuse, main, parse_range, parse_vary, point_name, read_csv,
                          run_sweep, scene_hash)

COARSE = ["mesh.n_fine=24", "mesh.n_radial=4", "mesh.n_axial=3"]


@pytest.fixture(scope="module")
def coarse():
    return load_scene(None, COARSE)


def test_parse_vary_and_range():
    assert parse_vary("operation.load=6000,8000,11500") == ("operation.load", [6000, 8000, 11500])
    name, radii = parse_vary("drum.radius=1000,inf")
    assert name == "drum.radius" and radii[0] == 1000 and math.isinf(radii[1])
    assert parse_vary("rolling.integrator=rk4,implicit")[1] == ["rk4", "implicit"]
    assert parse_range("operation.speed_kmh=30:70:5")[1] == [30, 35, 40, 45, 50, 55, 60, 65, 70]
    assert parse_range("rubber.epsilon0=0.01:0.02:0.005")[1] == [0.01, 0.015, 0.02]
    with pytest.raises(SweepError, match="unknown scene field"):
        parse_vary("operation.lod=1,2")
    with pytest.raises(SweepError):
        parse_range("operation.load=1:2")
    with pytest.raises(SweepError):
        parse_range("operation.load=3:1:1")


def test_point_names():
    assert point_name({"operation.load": 6000.0, "drum.radius": math.inf}) == "operation.load=6000__drum.radius=inf"
    assert point_name({}) == "point"


def test_product_order_and_bad_values(coarse, tmp_path):
    with pytest.raises(Exception, match="operation.load"):
        run_sweep(coarse, {"operation.load": [-1.0]}, out=tmp_path, progress=False)
    assert not list(tmp_path.iterdir())  # nothing ran: the scenes are validated first


def test_failure_recorded_then_resume(coarse, tmp_path):
    """A point made to fail (ScopeError: 18 % compression) is recorded; the other completes; a rerun
    reuses the solved point (file untouched, solved = 0) and retries only the failed one."""
    out = tmp_path / "sw"
    rows = run_sweep(coarse, {"operation.load": [6000, 60000]}, jobs=1, out=out, progress=False)
    ok, bad = rows
    assert ok["status"] == "ok" and ok["solved"] == 1 and ok["error"] == ""
    assert ok["load_N"] == pytest.approx(6000, rel=1e-6)
    assert 0 < ok["F_R"] and ok["coefficient"] == pytest.approx(ok["F_R"] / 6000)
    assert bad["status"] == "failed" and "ScopeError" in bad["error"] and "compresses" in bad["error"]
    ok_dir, bad_dir = out / ok["point"], out / bad["point"]
    assert (ok_dir / "results.json").is_file() and (ok_dir / "scene.toml").is_file()
    assert not (ok_dir / "fields.vtu").exists()  # keep_fields=False
    assert "ScopeError" in (bad_dir / "error.txt").read_text()
    assert not (bad_dir / "results.json").exists()

    with open(out / "sweep.csv", newline="") as f:
        table = list(csv.reader(f))
    assert table[0] == ["operation.load"] + CSV_COLUMNS
    assert [r[0] for r in table[1:]] == ["6000", "60000"]
    parsed = read_csv(out / "sweep.csv")
    assert parsed[0]["status"] == "ok" and parsed[0]["F_R"] == pytest.approx(ok["F_R"], rel=1e-12)
    assert parsed[0]["iterations"] == ok["iterations"] > 0
    assert parsed[1]["status"] == "failed" and parsed[1]["F_R"] is None and "ScopeError" in parsed[1]["error"]

    stamp = (ok_dir / "results.json").stat().st_mtime_ns
    again = run_sweep(coarse, {"operation.load": [6000, 60000]}, jobs=1, out=out, progress=False)
    assert [r["solved"] for r in again] == [0, 1]
    assert (ok_dir / "results.json").stat().st_mtime_ns == stamp
    assert again[0]["F_R"] == ok["F_R"] and again[0]["status"] == "ok"
    assert again[1]["status"] == "failed"
    # a different resolved scene does not match the stored results
    other = load_scene(None, COARSE + ["operation.load=6000", "rubber.epsilon0=0.02"])
    assert _reuse(ok_dir, scene_hash(other, "roll"), "roll") is None
    assert _reuse(ok_dir, scene_hash(ok["scene"], "static"), "static") is None
    assert _reuse(ok_dir, scene_hash(ok["scene"], "roll"), "roll") is not None


def test_cli_parallel_static(tmp_path, capsys):
    """The command line with two local worker processes, static mode, a range and --set."""
    out = tmp_path / "cli"
    argv = ["--range", "operation.load=6000:60000:54000", "--vary", "drum.radius=1000,inf", "--mode", "static",
            "--jobs", "2", "--out", str(out), "--no-fields"]
    for s in COARSE:
        argv += ["--set", s]
    assert main(argv) == 1  # one load fails on purpose
    captured = capsys.readouterr()
    assert "4 points, 2 ok, 2 failed" in captured.out
    assert captured.err.count("[sweep]") == 4 and "remaining 0" in captured.err and "ETA" in captured.err
    rows = read_csv(out / "sweep.csv")
    assert [(r["operation.load"], r["drum.radius"], r["status"]) for r in rows] == [
        (6000, 1000, "ok"), (6000, math.inf, "ok"), (60000, 1000, "failed"), (60000, math.inf, "failed")]
    assert all(r["F_R"] is None for r in rows)
    # on a drum the same load needs a deeper approach than on the flat plate
    assert rows[0]["approach_mm"] > rows[1]["approach_mm"] > 0
    assert main(argv + ["--quiet"]) == 1
    assert "2 solved now, 2 reused" in capsys.readouterr().out


def test_cli_errors(tmp_path, capsys):
    assert main(["--vary", "operation.lod=1,2", "--out", str(tmp_path)]) == 2
    assert "unknown scene field" in capsys.readouterr().err


def test_dask_local_cluster(coarse, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, processes=False, dashboard_address=None) as cluster:
        rows = run_sweep(coarse, [("operation.load", [6000, 60000])], mode="static", out=tmp_path,
                         scheduler=cluster, progress=False)
    assert [r["status"] for r in rows] == ["ok", "failed"]
    assert rows[0]["load_N"] == pytest.approx(6000, rel=1e-6) and "ScopeError" in rows[1]["error"]
    assert (tmp_path / "sweep.csv").is_file()

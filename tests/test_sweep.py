"""skroll sweep: Cartesian product, CSV, resume, failure handling, local processes and Dask."""

import csv
import json
import math
import sys

import pytest
from conftest import MESH_24

from skroll.cli import main as skroll
from skroll.scene import load_scene
from skroll.studies.points import CSV_COLUMNS, SweepError, parse_range, parse_vary, point_name, read_csv, scene_hash
from skroll.studies.store import _reuse
from skroll.studies.sweep import run_sweep


@pytest.fixture(scope="module")
def coarse():
    return load_scene(None, MESH_24)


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


@pytest.mark.slow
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
    other = load_scene(None, MESH_24 + ["operation.load=6000", "rubber.epsilon0=0.02"])
    assert _reuse(ok_dir, scene_hash(other, "roll"), "roll") is None
    assert _reuse(ok_dir, scene_hash(ok["scene"], "static"), "static") is None
    assert _reuse(ok_dir, scene_hash(ok["scene"], "roll"), "roll") is not None


@pytest.mark.slow
def test_cli_parallel_static(tmp_path, capsys):
    """The command line with two local worker processes, static mode, a range and --set."""
    out = tmp_path / "cli"
    argv = [
        "--range",
        "operation.load=6000:60000:54000",
        "--vary",
        "drum.radius=1000,inf",
        "--mode",
        "static",
        "--jobs",
        "2",
        "--out",
        str(out),
        "--no-fields",
    ]
    for s in MESH_24:
        argv += ["--set", s]
    assert skroll(["sweep", *argv]) == 1  # one load fails on purpose
    captured = capsys.readouterr()
    assert "4 points, 2 ok, 2 failed" in captured.out
    assert captured.err.count("[sweep]") == 4 and "remaining 0" in captured.err and "ETA" in captured.err
    rows = read_csv(out / "sweep.csv")
    assert [(r["operation.load"], r["drum.radius"], r["status"]) for r in rows] == [
        (6000, 1000, "ok"),
        (6000, math.inf, "ok"),
        (60000, 1000, "failed"),
        (60000, math.inf, "failed"),
    ]
    assert all(r["F_R"] is None for r in rows)
    # on a drum the same load needs a deeper approach than on the flat plate
    assert rows[0]["approach_mm"] > rows[1]["approach_mm"] > 0
    assert skroll(["sweep", *argv, "--quiet"]) == 1
    assert "2 solved now, 2 reused" in capsys.readouterr().out


def test_cli_errors(tmp_path, capsys):
    assert skroll(["sweep", "--vary", "operation.lod=1,2", "--out", str(tmp_path)]) == 2
    assert "unknown scene field" in capsys.readouterr().err


def test_dask_local_cluster(coarse, tmp_path, capsys):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, processes=False, dashboard_address=None) as cluster:
        rows = run_sweep(
            coarse,
            [("operation.load", [6000, 60000])],
            mode="static",
            out=tmp_path / "api",
            scheduler=cluster,
            progress=False,
        )
        argv = [
            "--vary",
            "operation.load=6000",
            "--mode",
            "static",
            "--out",
            str(tmp_path / "cli"),
            "--scheduler",
            cluster.scheduler_address,
            "--no-fields",
        ] + [a for s in MESH_24 for a in ("--set", s)]
        assert skroll(["sweep", *argv]) == 0
    assert [r["status"] for r in rows] == ["ok", "failed"]
    assert rows[0]["load_N"] == pytest.approx(6000, rel=1e-6) and "ScopeError" in rows[1]["error"]
    assert (tmp_path / "api" / "sweep.csv").is_file()
    assert read_csv(tmp_path / "cli" / "sweep.csv")[0]["load_N"] == pytest.approx(rows[0]["load_N"], rel=1e-12)


def test_scheduler_without_dask(coarse, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # import fails as if dask were absent
    with pytest.raises(SweepError, match=r"skroll\[dask\]"):
        run_sweep(coarse, {"operation.load": [6000]}, out=tmp_path, scheduler="tcp://127.0.0.1:1", progress=False)
    assert (
        skroll(["sweep", "--vary", "operation.load=6000", "--out", str(tmp_path), "--scheduler", "tcp://127.0.0.1:1"])
        == 2
    )
    assert "pip install 'skroll[dask]'" in capsys.readouterr().err


# ----------------------------------------------------------------------------- skroll calibrate (built on run_sweep)


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """F_R at two loads computed at a known epsilon0 = 0.02, written as a 'measured' CSV."""
    truth = load_scene(None, MESH_24 + ["rubber.epsilon0=0.02"])
    rows = run_sweep(truth, {"operation.load": [6000.0, 11500.0]}, jobs=1, progress=False)
    path = tmp_path_factory.mktemp("measured") / "measured.csv"
    path.write_text("load_N,rolling_resistance_N\n" + "".join(f"{r['operation.load']},{r['F_R']!r}\n" for r in rows))
    return path, [r["F_R"] for r in rows]


@pytest.mark.slow
def test_calibrate_recovers_epsilon0(synthetic, tmp_path, capsys):
    from skroll.studies import calibrate

    path, F = synthetic
    out = tmp_path / "cal"
    argv = [
        "--measured",
        str(path),
        "--bounds",
        "0.005:0.1",
        "--jobs",
        "2",
        "--out",
        str(out),
        "--quiet",
        "--set",
        "rubber.epsilon0=0.012",
    ] + [a for s in MESH_24 for a in ("--set", s)]
    assert skroll(["calibrate", *argv]) == 0
    text = capsys.readouterr().out
    assert "calibrated rubber.epsilon0 = 0.02" in text and "sensitivity" in text
    report = json.loads((out / "calibration.json").read_text())
    assert report["fitted"]["rubber.epsilon0"] == pytest.approx(0.02, rel=0.02)
    assert report["residual_max"] < 0.01
    # on the slow-flow side of the dissipation peak a larger eps0 means slower flow and less F_R
    assert report["sensitivity"]["rubber.epsilon0"] < 0
    # with m = n = 1 and lambda_ch - 1 << eps0 only (B/omega)/eps0 matters: the sensitivities nearly cancel
    assert report["sensitivity"]["rubber.b_over_omega"] == pytest.approx(
        -report["sensitivity"]["rubber.epsilon0"], rel=0.1
    )
    fitted = load_scene(out / "calibrated.toml")  # what skroll roll reads
    assert fitted["rubber.epsilon0".split(".")[0]]["epsilon0"] == report["fitted"]["rubber.epsilon0"]
    assert fitted["mesh"]["n_fine"] == 24
    assert (out / "calibration.csv").read_text().count("\n") == report["evaluations"] + 1

    # a second fit on the same cache solves nothing and lands on the same value
    again = calibrate.calibrate(
        load_scene(None, MESH_24 + ["rubber.epsilon0=0.012"]),
        measured=path,
        bounds={"rubber.epsilon0": (0.005, 0.1)},
        jobs=1,
        work_dir=out,
        progress=False,
    )
    assert again["solves"] == 0
    assert again["fitted"]["rubber.epsilon0"] == report["fitted"]["rubber.epsilon0"]


def test_calibrate_measured_csv_parsing(tmp_path):
    from skroll.studies.targets import CalibrationError, read_measured

    p = tmp_path / "m.csv"
    p.write_text("F_R,F1\n150,9000\n100,6000\n")
    assert read_measured(p) == ([6000.0, 9000.0], [100.0, 150.0])
    p.write_text("6000,100\n9000,150\n")
    assert read_measured(p) == ([6000.0, 9000.0], [100.0, 150.0])
    p.write_text("6000,-1\n")
    with pytest.raises(CalibrationError):
        read_measured(p)


def test_remote_worker_files_written_locally(coarse, tmp_path):
    """A Dask worker without our file system: the client writes results.json from the row, and resume works."""
    from skroll.studies.store import _ensure_local_files
    from skroll.studies.sweep import solve_point

    scene = load_scene(None, MESH_24 + ["operation.load=6000"])
    row = solve_point(scene, "static")  # as a worker returns it, no files written
    point = tmp_path / "operation.load=6000"
    _ensure_local_files(point, row, scene)
    assert (point / "scene.toml").is_file() and (point / "results.json").is_file()
    reused = _reuse(point, scene_hash(scene, "static"), "static")
    assert reused is not None and reused["load_N"] == row["load_N"]

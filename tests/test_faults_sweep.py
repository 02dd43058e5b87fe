"""Faults of sweeps and calibration: a locked output directory, point directories keyed by scene,
sweep.csv kept whole as points finish, workers dying with their parent, resume verifying each
point's files, --max-points, and a calibration that says when it missed its target.

Real processes where the fault is about processes (two sweeps, kill -9); coarse static solves.
"""

import hashlib
import io
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import MESH_12, as_sets

from skroll.cli import main as skroll
from skroll.scene import load_scene
from skroll.studies.points import SweepError, read_csv
from skroll.studies.processes import LOCK_NAME
from skroll.studies.sweep import run_sweep

SKROLL = [sys.executable, "-c", "import sys; from skroll.cli import main; sys.exit(main())"]


def _stat(pid):
    """(state, ppid) of a process from /proc, or None if it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text.rsplit(")", 1)[1].split()
    return fields[0], int(fields[1])


def _alive(pid):
    st = _stat(pid)
    return st is not None and st[0] != "Z"


def _workers(parent):
    """Live multiprocessing workers (spawn_main) whose parent is parent."""
    found = []
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        st = _stat(int(name))
        if st is None or st[1] != parent or st[0] == "Z":
            continue
        try:
            cmdline = Path(f"/proc/{name}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmdline:
            found.append(int(name))
    return found


def _wait_for(condition, timeout, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = condition()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def _results(out):
    return list(Path(out).glob("*/results.json"))


@pytest.fixture(scope="module")
def coarse():
    return load_scene(None, MESH_12)


# ----------------------------------------------------------------------------- 1 + 3: lock, CSV of a killed sweep


def test_second_sweep_refused_then_stale_lock_taken_over(tmp_path):
    """Two real processes: while sweep A runs, sweep B into the same --out stops at once naming A;
    A killed with -9 leaves a whole sweep.csv of its finished points and a stale lock, which the
    next sweep takes over (and removes when it ends)."""
    out = tmp_path / "sw"
    heavy = ["mesh.n_fine=48", "mesh.n_radial=6", "mesh.n_axial=4"]
    loads = ",".join(str(6000 + 100 * k) for k in range(40))
    argv = ["sweep", "--vary", f"operation.load={loads}", "--mode", "static", "--jobs", "1", "--out", str(out)]
    argv += ["--no-fields", "--quiet", *as_sets(heavy)]
    a = subprocess.Popen([*SKROLL, *argv], cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for(lambda: len(_results(out)) >= 1, 120, "sweep A's first point")
        t0 = time.monotonic()
        b = subprocess.run([*SKROLL, *argv], cwd=tmp_path, capture_output=True, text=True, timeout=120)
        assert b.returncode == 2, b.stdout + b.stderr
        assert a.poll() is None, "sweep A ended before B was tried: make its points heavier"
        assert "in use by another sweep" in b.stderr and f"pid {a.pid}" in b.stderr and LOCK_NAME in b.stderr
        assert time.monotonic() - t0 < 30  # at once: B solved nothing
        _wait_for(lambda: len(_results(out)) >= 3, 120, "sweep A's third point")
    finally:
        a.send_signal(signal.SIGKILL)
        a.wait()
    rows = read_csv(out / "sweep.csv")  # whole, of what A finished
    assert rows and all(r["status"] == "ok" and (out / r["point"] / "results.json").is_file() for r in rows)
    holder = json.loads((out / LOCK_NAME).read_text())
    assert holder["pid"] == a.pid and {"hostname", "started"} <= set(holder)
    c = subprocess.run(
        [*SKROLL, "sweep", "--vary", "operation.load=6000", "--mode", "static", "--out", str(out), "--quiet"]
        + ["--no-fields", *as_sets(MESH_12)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert c.returncode == 0, c.stderr
    assert not (out / LOCK_NAME).exists()


def test_lock_held_while_running_and_released_on_exception(coarse, tmp_path):
    out = tmp_path / "sw"
    seen = []

    class Stream(io.StringIO):
        def write(self, text):
            seen.append((out / LOCK_NAME).is_file())
            raise RuntimeError("progress stream broke")

    with pytest.raises(RuntimeError, match="progress stream broke"):
        run_sweep(coarse, {"operation.load": [6000, 7000]}, mode="static", jobs=1, out=out, progress=Stream())
    assert seen == [True]
    assert not (out / LOCK_NAME).exists()
    rows = run_sweep(coarse, {"operation.load": [6000, 7000]}, mode="static", jobs=1, out=out, progress=False)
    # the first point was finished before the stream broke (its chain may have solved the second too)
    assert rows[0]["solved"] == 0 and all(r["status"] == "ok" for r in rows)


def test_sweep_csv_written_as_points_finish(coarse, tmp_path):
    out = tmp_path / "sw"
    seen = []

    class Stream(io.StringIO):
        def write(self, text):
            if "[sweep]" in text:
                path = out / "sweep.csv"
                seen.append([r["operation.load"] for r in read_csv(path)] if path.exists() else None)

    run_sweep(coarse, {"operation.load": [6000, 7000, 8000]}, mode="static", jobs=1, out=out, progress=Stream())
    assert seen == [[6000], [6000, 7000], [6000, 7000, 8000]]


# ----------------------------------------------------------------------------- 2: point directories keyed by scene


def test_two_base_scenes_never_share_a_point_directory(coarse, tmp_path):
    out = tmp_path / "sw"
    flat = load_scene(None, MESH_12 + ["drum.radius=inf"])
    first = run_sweep(coarse, {"operation.load": [6000]}, mode="static", jobs=1, out=out, progress=False)
    other = run_sweep(flat, {"operation.load": [6000]}, mode="static", jobs=1, out=out, progress=False)
    assert first[0]["point"] != other[0]["point"] and first[0]["point"].startswith("operation.load=6000__")
    assert other[0]["solved"] == 1 and other[0]["approach_mm"] != first[0]["approach_mm"]
    again = run_sweep(coarse, {"operation.load": [6000]}, mode="static", jobs=1, out=out, progress=False)
    assert again[0]["solved"] == 0 and again[0]["approach_mm"] == first[0]["approach_mm"]
    assert json.loads((out / first[0]["point"] / "results.json").read_text())["scene"]["drum"]["radius"] != "inf"


# ----------------------------------------------------------------------------- 4: workers die with their parent


def test_workers_die_with_their_killed_parent(tmp_path):
    out = tmp_path / "sw"
    loads = ",".join(str(6000 + 500 * k) for k in range(6))
    argv = ["sweep", "--vary", f"operation.load={loads}", "--jobs", "2", "--out", str(out), "--no-fields", "--quiet"]
    argv += as_sets(["mesh.n_fine=96", "mesh.n_radial=10", "mesh.n_axial=8"])
    parent = subprocess.Popen([*SKROLL, *argv], cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers = []
    try:
        workers = _wait_for(lambda: (w := _workers(parent.pid)) and len(w) >= 2 and w, 120, "two workers")
        # both busy on a point (solve_point writes scene.toml first)
        _wait_for(lambda: len(list(out.glob("*/scene.toml"))) >= 2, 120, "two points started")
        parent.send_signal(signal.SIGKILL)
        parent.wait()
        end = time.monotonic() + 5.0
        while time.monotonic() < end and any(_alive(w) for w in workers):
            time.sleep(0.1)
        assert not [w for w in workers if _alive(w)], "workers outlived their killed parent"
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        for w in workers:  # only if the test failed: leave nothing behind
            if _alive(w):
                os.kill(w, signal.SIGKILL)


def _openblas_threads():
    """{library file: threads} of every OpenBLAS this process has loaded (Linux)."""
    import ctypes

    out = {}
    for path in {line.split()[-1] for line in Path("/proc/self/maps").read_text().splitlines() if "openblas" in line}:
        lib = ctypes.CDLL(path)
        for name in ("openblas_get_num_threads", "scipy_openblas_get_num_threads", "scipy_openblas_get_num_threads64_"):
            if hasattr(lib, name):
                out[Path(path).name] = getattr(lib, name)()
                break
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/maps")
def test_pool_workers_run_their_openblas_on_cores_over_jobs_threads():
    """numpy's and scipy's OpenBLAS are loaded before the worker's initializer runs, so the thread
    variables alone would leave them at all cores: two workers on two cores oversubscribed them."""
    from skroll.studies.processes import process_pool

    with process_pool(2) as pool:
        threads = pool.submit(_openblas_threads).result()
    assert len(threads) >= 1
    assert set(threads.values()) == {max(1, (os.cpu_count() or 1) // 2)}, threads


# ----------------------------------------------------------------------------- 5: resume verifies each point's files


def test_resume_solves_again_points_with_bad_files(coarse, tmp_path):
    out = tmp_path / "sw"
    spec = {"operation.load": [6000, 6500, 7000, 7500, 8000]}
    rows = run_sweep(coarse, spec, mode="static", jobs=1, out=out, keep_fields=True, progress=False)
    dirs = [out / r["point"] for r in rows]

    for d in dirs:
        record = json.loads((d / "results.json").read_text())["files"]["fields.vtu"]
        assert record["sha256"] == hashlib.sha256((d / "fields.vtu").read_bytes()).hexdigest()
    text = (dirs[0] / "results.json").read_text()
    (dirs[0] / "results.json").write_text(text[: len(text) // 2])  # truncated
    vtu = (dirs[1] / "fields.vtu").read_bytes()
    (dirs[1] / "fields.vtu").write_bytes(vtu[:-10] + b"0123456789")  # same size, other bytes
    (dirs[2] / "fields.vtu").unlink()  # missing
    kept = json.loads((dirs[3] / "results.json").read_text())
    kept["converged"] = False  # a result kept unconverged
    (dirs[3] / "results.json").write_text(json.dumps(kept))
    again = run_sweep(coarse, spec, mode="static", jobs=1, out=out, keep_fields=True, progress=False)
    assert [r["solved"] for r in again] == [1, 1, 1, 1, 0]
    assert all(r["status"] == "ok" for r in again)
    assert all((d / "fields.vtu").is_file() for d in dirs)
    # without fields kept, the missing or changed fields do not matter
    (dirs[2] / "fields.vtu").unlink()
    third = run_sweep(coarse, spec, mode="static", jobs=1, out=out, keep_fields=False, progress=False)
    assert [r["solved"] for r in third] == [0, 0, 0, 0, 0]


# ----------------------------------------------------------------------------- 6: --max-points


def test_too_many_points_refused_before_anything(coarse, tmp_path, capsys):
    out = tmp_path / "sw"
    # 10000 points (of loads the scene would refuse anyway): refused by their count, first
    assert skroll(["sweep", "--range", "operation.load=-10000:-1:1", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "10000 points" in err and "--max-points 5000" in err
    argv = ["sweep", "--vary", "operation.load=6000,7000", "--vary", "drum.radius=1000,inf", "--max-points", "3"]
    assert skroll([*argv, "--out", str(out), "--quiet"]) == 2
    assert "4 points, more than --max-points 3" in capsys.readouterr().err
    with pytest.raises(SweepError, match="4 points.*--max-points"):
        run_sweep(coarse, {"operation.load": [1, 2], "drum.radius": [1000, 2000]}, out=out, max_points=3)
    assert not out.exists()


# ----------------------------------------------------------------------------- 7: calibration honesty


def test_calibration_that_misses_its_target_says_so(tmp_path, capsys):
    out = tmp_path / "cal"
    argv = ["calibrate", "--target", "0.5", "--loads", "6000", "--jobs", "1", "--max-evaluations", "2"]
    argv += ["--out", str(out), "--quiet", *as_sets(MESH_12)]
    assert skroll(argv) == 3
    captured = capsys.readouterr()
    assert "did not meet its target" in captured.err and "the fit stopped: " in captured.err
    assert "--max-evaluations" in captured.err  # the stop explained, not scipy's wording
    assert "function evaluations is exceeded" not in captured.out + captured.err
    report = json.loads((out / "calibration.json").read_text())
    assert report["success"] is False and report["residual_max"] > report["tolerance"] == 0.05
    assert report["scene_file"] is None and not (out / "calibrated.toml").exists()
    assert skroll([*argv, "--write-anyway"]) == 3  # asked: written, and it says it missed
    assert "DID NOT MEET ITS TARGET" in (out / "calibrated.toml").read_text().splitlines()[0]
    capsys.readouterr()
    # a target it can meet: exit 0, success, the scene written
    met = float(report["rows"][0]["coefficient"])
    ok = ["calibrate", "--target", f"{met:.6f}", "--loads", "6000", "--jobs", "1", "--out", str(tmp_path / "ok")]
    assert skroll([*ok, "--quiet", *as_sets(MESH_12)]) == 0
    assert json.loads((tmp_path / "ok" / "calibration.json").read_text())["success"] is True
    assert (tmp_path / "ok" / "calibrated.toml").is_file()


@pytest.mark.parametrize(
    "option, message",
    [
        (["--loads", "abc"], "--loads abc: must be comma-separated numbers in N"),
        (["--loads", "6000,0"], "--loads 6000,0: every load must be > 0 N"),
        (["--target", "-0.1"], "--target -0.1: must be a coefficient F_R/F1 > 0"),
        (["--band", "0.02:0.01"], "--band '0.02:0.01': expected LO:HI with 0 < LO < HI"),
        (["--scan", "-1"], "--scan -1: must be an integer >= 0"),
        (["--max-evaluations", "0"], "--max-evaluations 0: must be an integer >= 1"),
        (["--fit", "G_star"], "--fit G_star: cannot fit 'G_star'"),
    ],
)
def test_calibrate_options_named_in_their_errors(option, message, tmp_path, capsys):
    assert skroll(["calibrate", *option, "--out", str(tmp_path / "cal"), "--quiet"]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "cal").exists()

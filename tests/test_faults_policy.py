"""One output policy for every command: the output directory locked for the run, the command's own
earlier outputs removed before it solves, temporary files of dead runs cleaned; SIGTERM and SIGHUP
like Ctrl-C; unusable paths and streams; results.json's own checksum; exit codes as README's table.

In-process runs with the solves replaced where the fault is before or around the solve; real
processes where it is about signals and streams (tiny static solves).
"""

import errno
import hashlib
import json
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import meshio
import pytest
from conftest import FAST_STATIC, MESH_12, as_sets
from test_faults_output import one_error_line
from test_faults_sweep import SKROLL, _alive, _wait_for, _workers

import skroll.cli.calibrate as cli_calibrate
import skroll.cli.common as common
import skroll.cli.curve as cli_curve
import skroll.cli.solve as cli_solve
import skroll.studies.sweep as study_sweep
import skroll.thermal.heating as heating
from skroll.cli import main
from skroll.scene import load_scene
from skroll.studies.processes import LOCK_NAME
from skroll.studies.sweep import run_sweep

FAST = as_sets(FAST_STATIC + ["drum.radius=inf"])
README = Path(__file__).resolve().parents[1] / "README.md"
ROOT = Path(__file__).resolve().parents[1]
ARGV = {
    "static": ["static", *FAST],
    "roll": ["roll", *FAST],
    "heat": ["heat", *FAST],
    "curve": ["curve", "longitudinal", "--max", "0.05", "--points", "3", "--jobs", "1", *FAST],
    "calibrate": ["calibrate", "--loads", "6000", "--jobs", "1", *FAST],
    "sweep": ["sweep", "--vary", "operation.load=6000", "--mode", "static", "--jobs", "1", *FAST],
}
#: the files each command writes into --out (and so removes before it solves)
OUTPUTS = {
    "static": ["results.json", "fields.vtu"],
    "roll": ["results.json", "fields.vtu"],
    "heat": ["results.json", "fields.vtu", "thermal.vtu", "warmup.csv"],
    "curve": ["longitudinal.csv", "longitudinal.png"],
    "calibrate": ["calibration.json", "calibration.csv", "calibrated.toml"],
}


def code_of(argv):
    """main(argv)'s exit code (argparse's SystemExit included); another exception fails the test."""
    try:
        return main(list(argv))
    except SystemExit as exit_:
        return exit_.code
    except BaseException as err:  # noqa: BLE001 - nothing but an exit code may leave main
        pytest.fail(f"{type(err).__name__} escaped skroll's main: {err}")


@pytest.fixture
def stubbed(monkeypatch):
    """Every command's solve replaced by one that records its call and raises stubbed.error."""
    calls = []

    class Stub:
        error = AssertionError("the solve started")
        before = None

    def solve(*args, **kwargs):
        calls.append(args)
        if Stub.before is not None:
            Stub.before()
        raise Stub.error

    for module, name in [
        (cli_solve, "_solve"),
        (heating, "steady_heating"),
        (heating, "warm_up"),
        (cli_curve, "run_curve"),
        (cli_calibrate, "calibrate"),
        (study_sweep, "_solve_chains"),
    ]:
        monkeypatch.setattr(module, name, solve)
    Stub.calls = calls
    return Stub


def _dead_pid():
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


def _write_lock(directory, pid):
    directory.mkdir(parents=True, exist_ok=True)
    holder = {"pid": pid, "hostname": socket.gethostname(), "started": "2026-01-01T00:00:00+00:00"}
    (directory / LOCK_NAME).write_text(json.dumps(holder) + "\n")


@pytest.fixture
def sleeper():
    proc = subprocess.Popen(["sleep", "60"])
    yield proc.pid
    proc.kill()
    proc.wait()


# ---- 1. one output policy: lock, own earlier outputs removed, temp files of dead runs cleaned ----


@pytest.mark.parametrize("command", ["static", "roll", "heat", "curve", "calibrate"])
def test_every_command_refuses_a_directory_in_use(tmp_path, capsys, stubbed, sleeper, command):
    out = tmp_path / "out"
    _write_lock(out, sleeper)
    code = code_of([*ARGV[command], "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"pid {sleeper}" in one_error_line(err, "skroll") and LOCK_NAME in err
    assert stubbed.calls == []
    assert json.loads((out / LOCK_NAME).read_text())["pid"] == sleeper  # not ours: left alone


@pytest.mark.parametrize("command", ["static", "heat", "curve", "calibrate"])
def test_every_command_holds_its_directory_and_takes_over_a_stale_lock(tmp_path, capsys, stubbed, command):
    out = tmp_path / "out"
    _write_lock(out, _dead_pid())
    seen = []
    stubbed.before = lambda: seen.append(json.loads((out / LOCK_NAME).read_text())["pid"])
    stubbed.error = KeyboardInterrupt()
    assert code_of([*ARGV[command], "--out", str(out), "--quiet"]) == 130
    assert seen == [os.getpid()]  # held while it solves
    assert not (out / LOCK_NAME).exists()  # and released


@pytest.mark.parametrize("command", list(OUTPUTS))
def test_every_command_removes_its_earlier_outputs_before_it_solves(tmp_path, capsys, stubbed, command):
    out = tmp_path / "out"
    out.mkdir()
    for name in OUTPUTS[command] + ["notes.txt"]:
        (out / name).write_text("an earlier run\n")
    stubbed.error = KeyboardInterrupt()
    assert code_of([*ARGV[command], "--out", str(out), "--quiet"]) == 130
    assert len(stubbed.calls) == 1
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]  # a file of no command is kept


@pytest.mark.parametrize("command", list(ARGV))
def test_temporary_files_of_dead_runs_are_cleaned(tmp_path, capsys, stubbed, sleeper, command):
    out = tmp_path / "out"
    point = out / "operation.load=6000__0123456789"
    point.mkdir(parents=True)
    dead = _dead_pid()
    dead_files = [out / f".results.{dead}.0badc0de.tmp.json", point / f".fields.{dead}.1badc0de.tmp.vtu"]
    live = out / f".fields.{sleeper}.2badc0de.tmp.vtu"  # a live process's: not ours to remove
    for path in [*dead_files, live]:
        path.write_text("partial")
    stubbed.error = KeyboardInterrupt()
    assert code_of([*ARGV[command], "--out", str(out), "--quiet"]) == 130
    assert [p for p in dead_files if p.exists()] == []
    assert live.exists()


# ---- 2. SIGTERM and SIGHUP like Ctrl-C -----------------------------------------------------------

SLOW_WRITE = """
import pathlib, sys, time, meshio
def write(filename, *args, **kwargs):
    pathlib.Path(filename).write_text("<?xml version='1.0'?> <VTKFile trunc")
    time.sleep(60)
meshio.write = write
from skroll.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _killed_while_writing(tmp_path, argv, signum):
    """Run skroll argv in a process whose fields.vtu write hangs half-way; send signum once its
    temporary file is there; (exit code, stderr)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-c", SLOW_WRITE, *argv], cwd=tmp_path, env=env, stderr=subprocess.PIPE, text=True
    )
    try:
        end = time.monotonic() + 60
        while not list(tmp_path.rglob(".fields.*.tmp.vtu")):
            assert proc.poll() is None and time.monotonic() < end, "no temporary file appeared"
            time.sleep(0.05)
        proc.send_signal(signum)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err


@pytest.mark.parametrize("signum, code, word", [(signal.SIGTERM, 143, "SIGTERM"), (signal.SIGHUP, 129, "SIGHUP")])
@pytest.mark.parametrize("command", ["static", "sweep"])
def test_sigterm_and_sighup_end_like_ctrl_c(tmp_path, signum, code, word, command):
    out = tmp_path / "out"
    rc, err = _killed_while_writing(tmp_path, [*ARGV[command], "--out", str(out), "--quiet"], signum)
    assert rc == code, err
    assert word in one_error_line(err, "skroll: ")
    left = [p.relative_to(out) for p in out.rglob("*") if p.name.startswith(".")]
    assert left == []  # no temporary file, no lock
    assert not list(out.rglob("results.json"))


def test_sigterm_ends_a_parallel_sweep_at_once_and_its_workers(tmp_path):
    """The pool does not wait for the points its workers solve: the sweep ends within seconds."""
    out = tmp_path / "sw"
    loads = ",".join(str(6000 + 500 * k) for k in range(6))
    argv = ["sweep", "--vary", f"operation.load={loads}", "--jobs", "2", "--out", str(out), "--no-fields", "--quiet"]
    argv += as_sets(["mesh.n_fine=96", "mesh.n_radial=10", "mesh.n_axial=8"])
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([*SKROLL, *argv], cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    workers = []
    try:
        workers = _wait_for(lambda: (w := _workers(proc.pid)) and len(w) >= 2 and w, 60, "two workers")
        _wait_for(lambda: len(list(out.glob("*/scene.toml"))) >= 2, 60, "two points started")
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
        assert time.monotonic() - t0 < 10, "the sweep waited for its workers' points"
        assert proc.returncode == 143 and "SIGTERM" in err.decode()
        assert not (out / LOCK_NAME).exists()
        _wait_for(lambda: not [w for w in workers if _alive(w)], 5, "the workers to end")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for w in workers:
            if _alive(w):
                os.kill(w, signal.SIGKILL)


# ---- 3. paths and streams ----------------------------------------------------------------------


@pytest.mark.parametrize("command", list(ARGV))
def test_empty_out_is_refused(tmp_path, capsys, monkeypatch, stubbed, command):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "results.json").write_text("the results of another run\n")
    assert code_of([*ARGV[command], "--out", "", "--quiet"]) == 2
    assert "--out" in capsys.readouterr().err
    assert stubbed.calls == []
    assert (tmp_path / "results.json").read_text() == "the results of another run\n"


@pytest.mark.parametrize("command", list(ARGV))
def test_overlong_out_is_a_write_error_naming_it(tmp_path, capsys, stubbed, command):
    out = tmp_path / ("x" * 300) / "out"
    assert code_of([*ARGV[command], "--out", str(out), "--quiet"]) == 4
    line = one_error_line(capsys.readouterr().err, "skroll")
    assert "x" * 300 in line and "too long" in line.lower()
    assert stubbed.calls == []


def _fifo(path):
    os.mkfifo(path)


def _socket(path):
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(path))
    return sock


@pytest.mark.parametrize("kind", ["directory", "device", "socket"])
@pytest.mark.parametrize("command", list(ARGV))
def test_scene_that_is_not_a_regular_file_is_refused(capsys, stubbed, kind, command):
    with tempfile.TemporaryDirectory(dir="/tmp") as short:  # a socket's path is at most 107 bytes
        where = Path(short)
        path = {"directory": where / "scene.toml", "device": Path("/dev/null"), "socket": where / "s.toml"}[kind]
        keep = path.mkdir() if kind == "directory" else _socket(path) if kind == "socket" else None
        argv = ARGV[command]
        cut = 2 if command == "curve" else 1
        code = code_of([*argv[:cut], str(path), *argv[cut:], "--out", str(where / "out"), "--quiet"])
        if keep is not None:
            keep.close()
        err = capsys.readouterr().err
    assert code == 2, err
    assert str(path) in one_error_line(err, "skroll") and "not a regular file" in err
    assert stubbed.calls == []


def test_scene_that_is_a_fifo_is_refused_without_reading_it(tmp_path):
    _fifo(tmp_path / "scene.toml")
    argv = ["static", str(tmp_path / "scene.toml"), "--out", str(tmp_path / "out"), "--quiet"]
    code = "import sys; from skroll.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.run(
        [sys.executable, "-c", code, *argv],
        capture_output=True,
        text=True,
        timeout=30,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
    )
    assert proc.returncode == 2, proc.stderr
    assert "FIFO" in one_error_line(proc.stderr, "skroll")


def _static_into(out, stdout):
    argv = [*ARGV["static"], "--out", str(out)]
    code = "import sys; from skroll.cli import main; sys.exit(main(sys.argv[1:]))"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-c", code, *argv], stdout=stdout, stderr=subprocess.PIPE, env=env)
    return proc


@pytest.mark.parametrize("where", ["closed pipe", "full device"])
def test_unwritable_stdout_ends_quietly_after_the_results(tmp_path, where):
    out = tmp_path / "out"
    if where == "closed pipe":
        proc = _static_into(out, subprocess.PIPE)
        proc.stdout.close()  # skroll static | head -c0
    else:
        with open("/dev/full", "w") as full:
            proc = _static_into(out, full)
    err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert proc.returncode == 0, err
    assert "error" not in err.lower() and "Exception" not in err
    assert json.loads((out / "results.json").read_text())["converged"] is True


# ---- 4. results.json's checksum; resume re-solves a point whose checksum does not match ---------


def _canonical_sha256(value):
    text = json.dumps(value, sort_keys=True, separators=(",", ":"))
    return "sha256:" + hashlib.sha256(text.encode("ascii")).hexdigest()


def test_results_json_carries_its_own_checksum_last(tmp_path, capsys):
    assert code_of([*ARGV["static"], "--out", str(tmp_path), "--quiet"]) == 0
    text = (tmp_path / "results.json").read_text()
    data = json.loads(text)
    assert list(data)[-1] == "checksum"
    rest = {k: v for k, v in data.items() if k != "checksum"}
    assert data["checksum"] == _canonical_sha256(rest)
    assert text == json.dumps(data, indent=2) + "\n"  # otherwise the text it always was


def test_resume_solves_again_a_point_whose_checksum_does_not_match(tmp_path):
    coarse = load_scene(None, MESH_12)
    spec = {"operation.load": [6000, 7000]}
    rows = run_sweep(coarse, spec, mode="static", jobs=1, out=tmp_path, progress=False)
    path = tmp_path / rows[0]["point"] / "results.json"
    data = json.loads(path.read_text())
    assert data["checksum"] == _canonical_sha256({k: v for k, v in data.items() if k != "checksum"})
    data["approach_mm"] *= 1.5  # altered, still valid JSON of the same scene
    path.write_text(json.dumps(data, indent=2) + "\n")
    again = run_sweep(coarse, spec, mode="static", jobs=1, out=tmp_path, progress=False)
    assert [r["solved"] for r in again] == [1, 0]
    assert again[0]["approach_mm"] == rows[0]["approach_mm"]


# ---- 5. exit codes as README's table ----------------------------------------------------------


def _readme_codes():
    section = README.read_text().split("## Exit codes", 1)[1].split("\n## ", 1)[0]
    return {int(c): text for c, text in re.findall(r"^\|\s*`?(\d+)`?\s*\|\s*(.+?)\s*\|$", section, re.M)}


def test_every_code_of_the_readme_table_is_in_common():
    table = _readme_codes()
    codes = {name: value for name, value in vars(common).items() if name.startswith("EXIT_")}
    assert set(table) == set(codes.values()), (sorted(table), codes)
    assert codes["EXIT_TERMINATED"] == 143 and codes["EXIT_HANGUP"] == 129
    assert "SIGTERM" in table[143] and "SIGHUP" in table[129]


def test_full_disk_during_a_sweep_exits_4(tmp_path, capsys, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(meshio, "write", full)
    code = code_of([*ARGV["sweep"], "--out", str(tmp_path), "--quiet"])
    captured = capsys.readouterr()
    assert code == 4, captured.out + captured.err
    assert "No space left on device" in captured.out + captured.err


def test_missing_measured_file_exits_1(tmp_path, capsys):
    code = code_of(["calibrate", "--measured", str(tmp_path / "nowhere.csv"), "--out", str(tmp_path / "c"), "--quiet"])
    assert code == 1
    assert "nowhere.csv" in one_error_line(capsys.readouterr().err, "skroll calibrate: error: ")

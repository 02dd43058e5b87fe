"""Faults at the edges: outputs are checked before the solve and written atomically, every error
that reaches the command line is one line with a documented exit code, the help and README say so."""

import builtins
import errno
import io
import json
import re
from pathlib import Path

import meshio
import numpy as np
import pytest
from conftest import FAST_STATIC, as_sets

import skroll.cli.solve as cli_solve
import skroll.cli.sweep as cli_sweep
from skroll.cli import COMMANDS, main

FAST = as_sets(FAST_STATIC + ["drum.radius=inf"])
README = Path(__file__).resolve().parents[1] / "README.md"


def run(capsys, *argv):
    """main(argv) -> (exit code, stdout, stderr); an exception escaping main fails the test."""
    try:
        code = main(list(argv))
    except BaseException as err:  # KeyboardInterrupt too: it must not reach the user (or pytest)
        pytest.fail(f"{type(err).__name__} escaped skroll's main: {err}")
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(err, prefix="skroll: error: "):
    """stderr is exactly one line starting with prefix, no traceback."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith(prefix), err
    assert "Traceback" not in err
    return lines[0]


def leftovers(directory):
    """Temporary files left in directory (anything but the final names)."""
    return sorted(p.name for p in Path(directory).iterdir() if p.name.startswith(".") or ".tmp" in p.name)


@pytest.fixture
def no_solve(monkeypatch):
    """Record whether a solve started; it fails the test if it does."""
    calls = []

    def solve(mode, scene, force=False):
        calls.append(mode)
        raise AssertionError("the solve started although --out is unusable")

    monkeypatch.setattr(cli_solve, "_solve", solve)
    return calls


def stale(out):
    """An earlier run's results in out."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text('{"load_N": 9999}\n')
    (out / "fields.vtu").write_text("old fields\n")


# ---- 1. outputs -------------------------------------------------------------------------------


@pytest.mark.parametrize("where", ["regular file", "under a regular file"])
def test_unusable_out_refused_before_the_solve(tmp_path, capsys, no_solve, where):
    (tmp_path / "file").write_text("not a directory\n")
    out = tmp_path / "file" if where == "regular file" else tmp_path / "file" / "out"
    code, stdout, err = run(capsys, "static", *FAST, "--out", str(out), "--quiet")
    assert code == 4
    assert str(out) in one_error_line(err)
    assert no_solve == []
    assert (tmp_path / "file").read_text() == "not a directory\n"


@pytest.mark.parametrize("failure", ["solve fails", "bad scene"])
def test_failed_run_removes_stale_results(tmp_path, capsys, monkeypatch, failure):
    stale(tmp_path / "out")
    argv = ["static", *FAST, "--out", str(tmp_path / "out"), "--quiet"]
    if failure == "solve fails":

        def solve(mode, scene, force=False):
            raise RuntimeError("Newton did not converge")

        monkeypatch.setattr(cli_solve, "_solve", solve)
    else:
        argv += ["--set", "tire.inner_radius=400"]
    code, stdout, err = run(capsys, *argv)
    assert code == (1 if failure == "solve fails" else 2)
    assert "skroll: error: " in err
    assert not (tmp_path / "out" / "results.json").exists()
    assert not (tmp_path / "out" / "fields.vtu").exists()


def test_solve_writes_complete_files_and_no_temporaries(tmp_path, capsys):
    stale(tmp_path)
    code, stdout, err = run(capsys, "static", *FAST, "--out", str(tmp_path), "--quiet")
    assert code == 0
    assert json.loads((tmp_path / "results.json").read_text())["load_N"] != 9999
    assert "displacement" in meshio.read(tmp_path / "fields.vtu").point_data
    assert leftovers(tmp_path) == []


def _raise_enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


@pytest.mark.parametrize("code_errno", [errno.ENOSPC, errno.EACCES, errno.EROFS])
def test_write_error_is_one_line_exit_4(tmp_path, capsys, monkeypatch, code_errno):
    def fail_write(*args, **kwargs):
        raise OSError(code_errno, "simulated " + errno.errorcode[code_errno])

    monkeypatch.setattr(meshio, "write", fail_write)
    code, stdout, err = run(capsys, "static", *FAST, "--out", str(tmp_path), "--quiet")
    assert code == 4
    line = one_error_line(err)
    assert "fields.vtu" in line and "simulated" in line
    assert leftovers(tmp_path) == []
    assert not (tmp_path / "results.json").exists()  # never a results.json without its fields.vtu


def _half_then(exc):
    """A meshio.write that writes half a file to its filename, then raises exc."""

    def write(filename, *args, **kwargs):
        Path(filename).write_text("<?xml version='1.0'?> <VTKFile trunc")
        raise exc

    return write


def test_interrupt_while_writing_leaves_no_partial_file(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(meshio, "write", _half_then(KeyboardInterrupt()))
    code, stdout, err = run(capsys, "static", *FAST, "--out", str(tmp_path), "--quiet")
    assert code == 130
    assert err.strip() == "skroll: interrupted"
    assert sorted(p.name for p in tmp_path.iterdir()) == []


class _HalfWriter:
    """A text file whose write() puts half the text on disk, then fails with ENOSPC."""

    def __init__(self, file):
        self.file = file

    def write(self, text):
        self.file.write(text[: len(text) // 2])
        self.file.flush()
        raise OSError(errno.ENOSPC, "No space left on device")

    def __getattr__(self, name):
        return getattr(self.file, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.file.close()


def test_write_json_full_disk_keeps_the_old_file(tmp_path, monkeypatch):
    from skroll.output import write_json

    target = tmp_path / "results.json"
    target.write_text('{"old": true}\n')
    real_open = builtins.open

    def disk_full_open(file, mode="r", *args, **kwargs):
        f = real_open(file, mode, *args, **kwargs)
        return _HalfWriter(f) if ("w" in mode or "x" in mode) and "results" in str(file) else f

    monkeypatch.setattr(builtins, "open", disk_full_open)
    monkeypatch.setattr(io, "open", disk_full_open)  # pathlib's write_text goes through io.open
    with pytest.raises(OSError) as info:
        write_json(target, {"new": list(range(100))})
    monkeypatch.undo()
    assert info.value.errno == errno.ENOSPC and "results.json" in str(info.value)
    assert target.read_text() == '{"old": true}\n'
    assert leftovers(tmp_path) == []


def test_atomic_write_keeps_old_file_and_suffix(tmp_path):
    from skroll.output import OutputError, atomic_write, open_atomic, write_text_atomic

    target = tmp_path / "table.csv"
    target.write_text("old\n")
    seen = []

    def writer(tmp):
        seen.append(Path(tmp))
        Path(tmp).write_text("half")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OutputError, match="table.csv: No space left"):
        atomic_write(target, writer)
    assert seen[0].parent == tmp_path and seen[0].suffix == ".csv"  # meshio picks the format by it
    assert target.read_text() == "old\n" and leftovers(tmp_path) == []
    with pytest.raises(ValueError), open_atomic(target, newline="") as file:
        file.write("new,partial\n")
        raise ValueError("bug in the writer")
    assert target.read_text() == "old\n" and leftovers(tmp_path) == []
    write_text_atomic(target, "new\n")
    assert target.read_text() == "new\n" and leftovers(tmp_path) == []
    with pytest.raises(OutputError, match="cannot write"):
        write_text_atomic(tmp_path / "missing" / "x.toml", "a = 1\n")


# ---- 2. every exception that reaches the CLI is skroll's own, in one line --------------------


def test_unexpected_solver_exception_is_internal_error(tmp_path, capsys, monkeypatch):
    def solve(mode, scene, force=False):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(cli_solve, "_solve", solve)
    code, stdout, err = run(capsys, "roll", *FAST, "--out", str(tmp_path), "--quiet")
    assert code == 5
    assert one_error_line(err) == "skroll: error: internal error (LinAlgError: Singular matrix)"


def test_unexpected_exception_in_sweep_is_internal_error(tmp_path, capsys, monkeypatch):
    def run_sweep(*args, **kwargs):
        raise IndexError("index 7 is out of bounds for axis 0 with size 3")

    monkeypatch.setattr(cli_sweep, "run_sweep", run_sweep)
    code, stdout, err = run(capsys, "sweep", "--vary", "operation.load=6000", "--out", str(tmp_path), "--quiet")
    assert code == 5
    assert "internal error (IndexError: index 7" in one_error_line(err)


def test_interrupted_solve(tmp_path, capsys, monkeypatch):
    def solve(mode, scene, force=False):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli_solve, "_solve", solve)
    code, stdout, err = run(capsys, "static", *FAST, "--out", str(tmp_path), "--quiet")
    assert code == 130
    assert err.strip() == "skroll: interrupted"
    assert list(tmp_path.iterdir()) == []


def _scene_dir(p):
    p.mkdir()


def _scene_under_file(p):
    p.parent.write_text("x")  # p is file/scene.toml: NotADirectoryError, even for root


SCENES = {
    "directory": (lambda t: t / "scene.toml", _scene_dir, "directory"),
    "unreadable": (lambda t: t / "file" / "scene.toml", _scene_under_file, "cannot be read"),
    "not UTF-8": (lambda t: t / "scene.toml", lambda p: p.write_bytes(b"[drum]\n# caf\xe9\nradius = 500.0\n"), "UTF-8"),
    "BOM": (lambda t: t / "scene.toml", lambda p: p.write_bytes(b"\xef\xbb\xbf[drum]\nradius = 500.0\n"), "BOM"),
}


@pytest.mark.parametrize("kind", SCENES)
@pytest.mark.parametrize("command", ["static", "sweep", "calibrate"])
def test_bad_scene_file_is_one_line_naming_it(tmp_path, capsys, no_solve, kind, command):
    where, make, words = SCENES[kind]
    path = where(tmp_path)
    make(path)
    extra = ["--vary", "operation.load=6000"] if command == "sweep" else []
    code, stdout, err = run(capsys, command, str(path), *extra, "--out", str(tmp_path / "out"), "--quiet")
    assert code == 2
    line = one_error_line(err, "skroll")
    assert str(path) in line and words in line


# ---- 3. help and README -----------------------------------------------------------------------


def test_help_lists_every_command_on_one_line(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "80")
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    for name, (_module, help_text, _description) in COMMANDS.items():
        assert re.search(rf"^\s+{name}\s+{re.escape(help_text)}$", text, re.M), (name, text)
    assert set(COMMANDS) == {"static", "roll", "sweep", "curve", "calibrate", "heat"}
    assert "exit codes" in text and "130 interrupted" in text


def test_readme_has_exit_code_table():
    text = README.read_text()
    section = text.split("## Exit codes", 1)[1].split("\n## ", 1)[0]
    rows = dict(re.findall(r"^\|\s*`?(\d+)`?\s*\|\s*(.+?)\s*\|$", section, re.M))
    assert set(rows) == {"0", "1", "2", "3", "4", "5", "6", "7", "129", "130", "143"}
    assert "untrusted" in rows["6"].lower() and "too large" in rows["7"].lower()
    assert "interrupt" in rows["130"].lower() and "writ" in rows["4"].lower()

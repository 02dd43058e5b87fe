"""Fault classes beyond the issue's list ("Reliability, second round"): each was tried against the tree,
and each test here failed before its fix.  Arithmetic overflow in a solve is a SceneError naming the
scene fields that scale it; the public functions refuse garbage arguments with a TypeError naming the
argument and what it accepts; the smaller CLI and output faults (a literal ``~`` in --out, a fields.vtu
left alone by a full disk, SKROLL_TRACEBACK=0, duplicate calibration loads or sweep points).
"""

import pickle

import numpy as np
import pytest
from conftest import FAST_STATIC, as_sets

import skroll.cli.solve as cli_solve
import skroll.output as output
import skroll.rolling.iteration as iteration
import skroll.static as static
from skroll import SceneError, load_scene, solve_rolling, solve_static, write_results
from skroll.cli import main
from skroll.studies.accuracy import solve_accurate
from skroll.studies.calibrate import calibrate
from skroll.studies.curves import run_curve
from skroll.studies.points import SweepError
from skroll.studies.sweep import run_sweep
from skroll.studies.targets import CalibrationError, make_target
from skroll.thermal.heating import steady_heating, warm_up

FLAT = FAST_STATIC + ["drum.radius=inf"]
#: the scene fields that scale a solve, which an overflow's error names
SCALING_FIELDS = (
    "operation.load",
    "operation.speed_kmh",
    "rubber.bulk_modulus",
    "rubber.shear_modulus",
    "rubber.viscous_shear_modulus",
    "contact.normal_penalty",
    "contact.tangential_penalty",
)


@pytest.fixture(scope="module")
def scene():
    return load_scene(overrides=FLAT)


@pytest.fixture(scope="module")
def static_result(scene):
    return solve_static(scene)


def _overflowing(function):
    """function, but multiplying its answer by (1e308 * 10 > 0): True, with numpy's overflow on the way."""

    def overflowing(*args, **kwargs):
        return function(*args, **kwargs) * bool((np.array([1e308]) * 10.0 > 0).all())

    return overflowing


# --- overflow: an error naming the scene fields, not a warning and a trusted result -------------------------


def test_an_overflow_in_the_static_solve_is_a_scene_error_naming_the_fields(scene, monkeypatch):
    monkeypatch.setattr(static, "normal_pressure", _overflowing(static.normal_pressure))
    with pytest.raises(SceneError, match="static solve: arithmetic overflow") as err:
        solve_static(scene)
    for name in SCALING_FIELDS:
        assert name in str(err.value)
    assert "operation.load = 11500" in str(err.value)


def test_an_overflow_in_the_rolling_solve_is_a_scene_error_naming_the_fields(scene, monkeypatch):
    monkeypatch.setattr(iteration, "outer_iteration", _overflowing_call(iteration.outer_iteration))
    with pytest.raises(SceneError, match="rolling solve: arithmetic overflow") as err:
        solve_rolling(scene)
    assert "operation.speed_kmh" in str(err.value) and "contact.normal_penalty" in str(err.value)


def _overflowing_call(function):
    def overflowing(*args, **kwargs):
        np.array([1e308]) * 10.0  # noqa: B018  (the overflow is the point)
        return function(*args, **kwargs)

    return overflowing


def test_the_overflow_exits_2_with_one_line(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(static, "normal_pressure", _overflowing(static.normal_pressure))
    assert main(["static", *as_sets(FLAT), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    assert last.startswith("skroll static: error: static solve: arithmetic overflow") or last.startswith(
        "skroll: error: static solve: arithmetic overflow"
    ), err
    assert "rubber.bulk_modulus" in last and "Traceback" not in err


# --- API argument checks: a TypeError naming the argument ---------------------------------------------------


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda s: load_scene(123), "path"),  # was: read file descriptor 123
        (lambda s: load_scene(overrides=[1]), "overrides"),  # was: AttributeError
        (lambda s: load_scene(overrides=None), "overrides"),
        (lambda s: load_scene(values=["operation.load=9000"]), "values"),
        (lambda s: solve_static(s, force="yes"), "force"),  # was: accepted
        (lambda s: solve_rolling(s, force="yes"), "force"),
        (lambda s: solve_rolling(s, flow_factor="x"), "flow_factor"),  # was: ValueError from numpy
        (lambda s: write_results(None, "x"), "result"),  # was: AttributeError
        (lambda s: write_results(solve_static, 5), "result"),
        (lambda s: run_sweep(5, {"operation.load": [9000]}), "base_scene"),  # was: read file descriptor 5
        (lambda s: run_sweep(s, 5), "variations"),
        (lambda s: run_sweep(s, {"operation.load": 9000}), "variations"),
        (lambda s: run_sweep(s, {"operation.load": [9000]}, jobs="2"), "jobs"),
        (lambda s: run_sweep(s, {"operation.load": [9000]}, max_points="x"), "max_points"),
        (lambda s: run_sweep(s, {"operation.load": [9000]}, accuracy="x"), "accuracy"),
        (lambda s: run_sweep(s, {"operation.load": [9000]}, out=5), "out"),
        (lambda s: run_curve(s, 5, 0.1), "kind"),
        (lambda s: run_curve(s, "longitudinal", 0.1, points="3"), "points"),
        (lambda s: run_curve(s, "longitudinal", 0.1, mus=5), "mus"),
        (lambda s: run_curve(s, "longitudinal", 0.1, jobs="x"), "jobs"),
        (lambda s: calibrate(5), "base_scene"),
        (lambda s: calibrate(s, loads="x"), "loads"),
        (lambda s: calibrate(s, target="x"), "target"),
        (lambda s: calibrate(s, fit=5), "fit"),
        (lambda s: calibrate(s, work_dir=5), "work_dir"),
        (lambda s: solve_accurate(None), "scene"),
        (lambda s: solve_accurate(s, target="0.01"), "target"),
        (lambda s: steady_heating(s, force="x"), "force"),
        (lambda s: warm_up(s, 5, order="x"), "order"),  # was: BDF2 run silently
    ],
)
def test_garbage_arguments_are_a_type_error_naming_them(scene, call, name):
    with pytest.raises(TypeError, match=rf"(^|: ){name}: (expected|required)"):
        call(scene)


def test_write_results_refuses_an_out_dir_of_another_type(static_result):
    with pytest.raises(TypeError, match="out_dir: expected a directory path"):
        write_results(static_result, 5)


def test_a_result_pickles_for_multiprocessing(static_result):
    again = pickle.loads(pickle.dumps(static_result))  # was: "Can't pickle local object"
    assert again.summary == static_result.summary and again.start is None
    assert again.point_data.keys() == static_result.point_data.keys()
    assert all(np.array_equal(again.point_data[k], v) for k, v in static_result.point_data.items())


# --- output and CLI ---------------------------------------------------------------------------------------


def test_a_full_disk_at_results_json_leaves_no_fields_vtu(static_result, tmp_path, monkeypatch):
    def full(path, text):
        raise output.OutputError(f"cannot write {path}: No space left on device", 28)

    monkeypatch.setattr(output, "write_text_atomic", full)
    with pytest.raises(output.OutputError):
        write_results(static_result, tmp_path / "o")
    assert list((tmp_path / "o").iterdir()) == []


@pytest.mark.parametrize("out", ["~/skroll-out", "~", "~someone"])
def test_an_unexpanded_tilde_in_out_is_refused(out, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        main(["static", *as_sets(FLAT), "--out", out])
    assert exit_.value.code == 2 and "the shell did not expand" in capsys.readouterr().err
    assert not (tmp_path / "~").exists() and not (tmp_path / out).exists()


@pytest.mark.parametrize("value", ["0", "false", "off", ""])
def test_skroll_traceback_0_shows_no_traceback(value, monkeypatch, tmp_path, capsys):
    def broken(args, parser):
        raise RuntimeError("a bug")

    monkeypatch.setattr(cli_solve, "run", broken)
    monkeypatch.setenv("SKROLL_TRACEBACK", value)
    assert main(["static", "--out", str(tmp_path)]) == 5  # was: the traceback raised for "0"
    assert "internal error (RuntimeError: a bug)" in capsys.readouterr().err


def test_skroll_traceback_1_still_raises(monkeypatch, tmp_path):
    monkeypatch.setattr(cli_solve, "run", lambda args, parser: 1 / 0)
    monkeypatch.setenv("SKROLL_TRACEBACK", "1")
    with pytest.raises(ZeroDivisionError):
        main(["static", "--out", str(tmp_path)])


def test_a_non_ascii_value_is_quoted_as_typed():
    with pytest.raises(SceneError, match='operation.drive = "frée🚗"'):  # was: "fr\\u00e9e\\ud83d\\ude97"
        load_scene(overrides=['operation.drive="frée🚗"'])


def test_a_calibration_load_given_twice_is_refused():
    with pytest.raises(CalibrationError, match="9000 N is given twice"):
        make_target([9000, 9000.0], target=0.018)
    assert make_target([9000], measured=([9000, 9000], [150.0, 151.0]))[0] == [9000.0, 9000.0]


def test_a_sweep_point_given_twice_names_its_values(scene):
    with pytest.raises(SweepError, match=r"same values \(operation.load=9000\)"):
        run_sweep(scene, {"operation.load": [9000, 9e3]}, progress=False)

"""skroll calibrate with a chosen set of fitted parameters and the band objective (tiny mesh)."""

import functools
import json

import numpy as np
import pytest
from conftest import MESH_16, MESH_24

from skroll.cli import main as skroll
from skroll.scene import load_scene
from skroll.studies import calibrate
from skroll.studies.calibrate import fit_names
from skroll.studies.sweep import run_sweep
from skroll.studies.targets import CalibrationError, residuals

LOADS = [6000.0, 11500.0]


def test_fit_names_and_bad_name(tmp_path, capsys):
    assert fit_names() == ["rubber.epsilon0"]
    assert fit_names("epsilon0,rubber.viscous_shear_modulus") == ["rubber.epsilon0", "rubber.viscous_shear_modulus"]
    assert fit_names(["epsilon0"], fit_b_over_omega=True) == ["rubber.epsilon0", "rubber.b_over_omega"]
    with pytest.raises(CalibrationError, match="cannot fit 'bulk_modulus'.*epsilon0.*viscous_shear_modulus"):
        fit_names("epsilon0,bulk_modulus")
    # the command line stops before any solve, naming the allowed parameters
    assert skroll(["calibrate", "--fit", "epsilon0,G_star", "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "cannot fit 'G_star'" in err and "flow_exponent_m" in err and "viscous_shear_modulus" in err
    assert skroll(["calibrate", "--bounds", "G_star=1:2", "--out", str(tmp_path), "--quiet"]) == 2
    assert "cannot fit 'G_star'" in capsys.readouterr().err
    assert not (tmp_path / "evaluations").exists()


def test_band_residual_is_zero_inside_and_ln_distance_outside():
    loads = np.array([1000.0, 1000.0, 1000.0])
    r = residuals([14.0, 16.0, 20.0], loads, ("band", (0.015, 0.018)))
    assert r == pytest.approx([np.log(14 / 15), 0.0, np.log(20 / 18)])
    assert residuals([18.0], [1000.0], ("coefficient", 0.018)) == pytest.approx([0.0])


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """F_R at two loads from an independent run at G* = 4.0 MPa (ε0 = 0.01), as measured pairs."""
    truth = load_scene(None, MESH_16 + ["rubber.viscous_shear_modulus=4.0"])
    rows = run_sweep(truth, {"operation.load": LOADS}, jobs=1, progress=False)
    return [r["load_N"] for r in rows], [r["F_R"] for r in rows]


@pytest.mark.slow
def test_fit_recovers_viscous_shear_modulus(synthetic, tmp_path, capsys):
    """--fit viscous_shear_modulus from G* = 3.2 finds the G* = 4.0 that generated the data; the written
    TOML round-trips through load_scene; sensitivities reported for the fitted and the flow-law values."""
    path = tmp_path / "measured.csv"
    path.write_text("load_N,rolling_resistance_N\n" + "".join(f"{a!r},{b!r}\n" for a, b in zip(*synthetic)))
    out = tmp_path / "cal"
    argv = [
        "--measured",
        str(path),
        "--fit",
        "viscous_shear_modulus",
        "--bounds",
        "viscous_shear_modulus=2:8",
        "--jobs",
        "1",
        "--out",
        str(out),
        "--quiet",
    ] + [a for s in MESH_16 for a in ("--set", s)]
    assert skroll(["calibrate", *argv]) == 0
    assert "calibrated rubber.viscous_shear_modulus = 4" in capsys.readouterr().out
    report = json.loads((out / "calibration.json").read_text())
    assert report["fitted"]["rubber.viscous_shear_modulus"] == pytest.approx(4.0, rel=0.01)
    assert report["initial"]["rubber.viscous_shear_modulus"] == 3.2
    assert report["residual_max"] < 0.005
    assert set(report["sensitivity"]) == {"rubber.viscous_shear_modulus", "rubber.epsilon0", "rubber.b_over_omega"}
    assert report["sensitivity"]["rubber.viscous_shear_modulus"] > 0.3  # a stiffer viscous branch dissipates more
    assert "dlnFR_dln_viscous_shear_modulus" in report["rows"][0]
    fitted = load_scene(out / "calibrated.toml")
    assert fitted["rubber"]["viscous_shear_modulus"] == report["fitted"]["rubber.viscous_shear_modulus"]
    assert fitted["rubber"]["epsilon0"] == 0.01 and fitted["mesh"]["n_fine"] == 16


@pytest.mark.slow
def test_two_parameter_fit_on_a_band(tmp_path):
    """--fit epsilon0,viscous_shear_modulus on a band: from a start outside it the fit reaches the band
    (the Gauss-Newton steps aim at its edge, so it ends on the edge, within the tolerance), reports a
    Jacobian condition number for the two columns, and a start inside the band is kept as it is."""
    base = load_scene(None, MESH_16)
    band = (0.0138, 0.019)  # the tiny mesh gives 0.0130, 0.0174 at the paper's values
    report = calibrate.calibrate(
        base,
        loads=LOADS,
        band=band,
        fit="epsilon0,viscous_shear_modulus",
        jobs=1,
        work_dir=tmp_path,
        max_evaluations=6,
        progress=False,
    )
    c = [r["coefficient"] for r in report["rows"]]
    assert report["history"][0]["rms"] > 0.02  # the start was outside the band
    assert report["residual_max"] < 2e-3 and all(0.998 * band[0] <= x <= 1.002 * band[1] for x in c)
    assert report["target"] == {"kind": "band", "band": list(band), "measured_band": [0.017, 0.019]}
    assert report["jacobian_condition"] > 1 and set(report["fitted"]) == {
        "rubber.epsilon0",
        "rubber.viscous_shear_modulus",
    }
    wider = (0.99 * band[0], band[1])
    again = calibrate.calibrate(
        report["scene"],
        loads=LOADS,
        band=wider,
        fit="epsilon0,viscous_shear_modulus",
        jobs=1,
        work_dir=tmp_path,
        progress=False,
    )
    assert again["fitted"] == report["fitted"] and again["solves"] == 0


def test_interpolated_warm_state_is_linear_in_ln_p_along_a_short_line():
    """The predictor of a warm state: exact for unknowns linear in ln p between two solved points within
    LINEAR_SPAN; the nearest state as it is when the two are farther apart, or the values far outside."""
    from skroll.studies.evaluations import LINEAR_SPAN, _interpolated

    def state(eps):  # unknowns linear in ln ε0, a contact set that is the nearest's
        return (np.array([eps > 0.01]), np.array([1.0, 2.0]) + 3.0 * np.log(eps), None)

    a, b = {"rubber.epsilon0": 0.01}, {"rubber.epsilon0": 0.0102}
    for eps in (0.0101, 0.0098, 0.0104):  # between, and extrapolated on either side
        got = _interpolated({"rubber.epsilon0": eps}, (a, state(0.01)), (b, state(0.0102)))
        assert got[1] == pytest.approx(state(eps)[1], abs=1e-12)
        assert got[0] is not None and not got[0][0]  # the nearest's contact set
    far = {"rubber.epsilon0": 0.01 * np.exp(1.5 * LINEAR_SPAN)}
    nearest = state(0.01)
    assert _interpolated({"rubber.epsilon0": 0.0101}, (a, nearest), (far, state(far["rubber.epsilon0"]))) is nearest
    assert _interpolated({"rubber.epsilon0": 0.0115}, (a, nearest), (b, state(0.0102))) is nearest  # 7x the span away
    assert _interpolated({"rubber.epsilon0": 0.0101}, (a, nearest)) is nearest


@pytest.mark.slow
def test_warm_batched_fit_lands_on_the_fit_of_cold_solves(tmp_path):
    """The default fit (ε0 alone to a band it cannot reach, so a true minimum of the residual) from warm,
    batched evaluations on a pool of two workers ends where scipy's least_squares ends on cold solves
    (every F_R from rest, one by one; the optimiser as calibrate configures it) to 1e-4, and its F_R at
    the fitted point is the cold one to 1e-6."""
    from scipy.optimize import least_squares

    from skroll.rolling import solve_rolling
    from skroll.scene import as_scene

    base = load_scene(None, MESH_24)  # the tiny mesh's contact sets cycle near the minimum (frozen: F_R not unique)
    band = (0.017, 0.019)

    @functools.cache
    def cold(eps):
        return np.array(
            [
                solve_rolling(as_scene(base, {"rubber.epsilon0": eps, "operation.load": load}))["rolling"][
                    "rolling_resistance_N"
                ]
                for load in LOADS
            ]
        )

    def value(x):
        return float(f"{np.exp(x[0]):.10g}")

    def fun(x):
        return residuals(cold(value(x)), LOADS, ("band", band))

    def jac(x):
        eps = value(x)
        inside = fun(x) == 0.0  # the band's residual is flat inside it
        return ((np.log(cold(float(f"{eps * np.exp(0.02):.10g}"))) - np.log(cold(eps))) / 0.02 * ~inside)[:, None]

    x0 = np.log([0.01])
    lo, hi = np.log([1e-4, 1.0])
    sol = least_squares(
        fun, x0, jac=jac, bounds=(lo, hi), method="trf", xtol=1e-3, ftol=1e-10, gtol=1e-10, max_nfev=20, x_scale=1.0
    )
    reference = value(sol.x)

    report = calibrate.calibrate(base, loads=LOADS, band=band, jobs=2, work_dir=tmp_path, progress=False)
    fitted = report["fitted"]["rubber.epsilon0"]
    assert abs(np.log(reference / 0.01)) > 0.1  # the fit moved
    assert fitted == pytest.approx(reference, rel=1e-4)
    assert [r["F_R_N"] for r in report["rows"]] == pytest.approx(list(cold(fitted)), rel=1e-6)
    # the Jacobian columns (2 % steps) start warm; the start and the long first step from rest
    warm = [all(h["warm_started"]) for h in report["history"]]
    cold_ones = [not any(h["warm_started"]) for h in report["history"]]
    assert warm[1] and warm[3] and cold_ones[0] and cold_ones[2] and sum(warm) >= len(warm) - 2


def test_an_executor_given_runs_every_solve(tmp_path):
    """calibrate(executor=...) submits every solve to that executor (make_all's one pool) and fits what
    the solves in this process fit."""
    import concurrent.futures as cf

    class Counting(cf.ThreadPoolExecutor):
        submitted = 0

        def submit(self, fn, *args, **kwargs):
            Counting.submitted += 1
            return super().submit(fn, *args, **kwargs)

    base = load_scene(None, MESH_16)
    kwargs = {"loads": [11500.0], "band": (0.0138, 0.019), "max_evaluations": 2, "progress": False}
    with Counting(1) as pool:
        pooled = calibrate.calibrate(base, executor=pool, **kwargs)
    here = calibrate.calibrate(base, jobs=1, **kwargs)
    assert Counting.submitted == pooled["solves"] > 0
    assert pooled["fitted"] == pytest.approx(here["fitted"], rel=1e-6)

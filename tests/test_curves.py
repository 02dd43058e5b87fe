"""Characteristic curves (skroll.studies.curves, ``skroll curve``) on a coarse mesh.

Each test names the bug it catches; the references are independent solves or symmetries, never
numbers copied from the curve's own output.
"""

import csv
import math

import pytest
from conftest import COARSE_ROLLING, FULL

from skroll.cli import main
from skroll.rolling import solve_rolling
from skroll.scene import load_scene
from skroll.studies.curves import CurveError, curve_values, plan, run_curve

H = 1e-3  # the small slip ratio of the oddness and slope checks (F2 linear to 2e-3 there)


def coarse(*overrides):
    return load_scene(overrides=COARSE_ROLLING + list(overrides))


def by_value(rows, column, mu):
    return {r[column]: r for r in rows if r["mu"] == mu}


@pytest.fixture(scope="module")
def longitudinal():
    # κ = −2h, −h, 0, h, 2h for μ = inf and μ = 1, on two worker processes
    return run_curve(coarse(), "longitudinal", 2 * H, points=5, mus=[1.0], jobs=2, progress=False)


@pytest.fixture(scope="module")
def lateral():
    return run_curve(coarse(*FULL), "lateral", 1.0, points=3, mus=[1.0], jobs=2, progress=False)


@pytest.fixture(scope="module")
def free_half():
    return solve_rolling(coarse())


def test_values_and_chains():
    # catches: 0 missing from the values (no free-rolling root), chains not walking outward from it
    assert curve_values(0.1, 5) == [-0.1, -0.05, 0.0, 0.05, 0.1]
    assert curve_values(0.1, 3, symmetric=False) == [0.0, 0.05, 0.1]
    tasks, chains, _ = plan(coarse(), "longitudinal", 0.1, 5, [1.0])
    assert [[tasks[i][:2] for i in c] for c in chains] == [
        [(math.inf, 0.0), (math.inf, 0.05), (math.inf, 0.1)],
        [(math.inf, 0.0), (math.inf, -0.05), (math.inf, -0.1)],
        [(1.0, 0.0), (1.0, 0.05), (1.0, 0.1)],
        [(1.0, 0.0), (1.0, -0.05), (1.0, -0.1)],
    ]
    for mu, kappa, scene in tasks:
        assert scene["operation"]["drive"] == "slip_ratio" and scene["operation"]["slip_ratio"] == kappa
        assert scene["contact"]["friction_coefficient"] == mu


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kind": "sideways"}, "longitudinal, lateral"),
        ({"max_value": 1.0}, r"--max .*\(0, 1\)"),
        ({"max_value": 0.0}, "--max"),
        ({"max_value": math.inf}, "--max"),
        ({"points": 4}, "--points .*odd"),
        ({"points": 1}, "--points"),
        ({"mus": [0.0]}, "--mu"),
        ({"mus": [math.nan]}, "--mu"),
    ],
)
def test_plan_refuses_bad_specifications(kwargs, match):
    args = {"kind": "longitudinal", "max_value": 0.1, "points": 5, "mus": [1.0], **kwargs}
    with pytest.raises(CurveError, match=match):
        plan(coarse(), args["kind"], args["max_value"], args["points"], args["mus"])


def test_lateral_refuses_the_half_model():
    with pytest.raises(CurveError, match="mesh.half_model") as err:
        plan(coarse(), "lateral", 2.0)
    assert "operation.slip_angle" in str(err.value)
    with pytest.raises(CurveError, match=r"--max .*\(0, 45\)"):
        plan(coarse(*FULL), "lateral", 45.0)


def test_longitudinal_force_is_odd_to_first_order(longitudinal):
    # catches: an even term of first order in F2(κ) (κ applied on one side only, rows mixed up):
    # the even part F2(κ) + F2(−κ) − 2 F2(0) is O(κ²), so its ratio to the odd part is O(κ)
    ratio = {}
    for mu in (math.inf, 1.0):
        f = {k: r["F2_N"] for k, r in by_value(longitudinal, "kappa", mu).items()}
        for k in (H, 2 * H):
            ratio[mu, k] = abs(f[k] + f[-k] - 2 * f[0.0]) / abs(f[k] - f[-k])
        assert f[H] < f[0.0] < f[-H]  # κ > 0 drives: the drum's force on the tire turns backward
        assert ratio[mu, 2 * H] < 2e-3
        assert 1.5 < ratio[mu, 2 * H] / ratio[mu, H] < 2.6  # the even part falls one order faster


def test_zero_slip_point_is_free_rolling(longitudinal, free_half):
    # catches: the chain root κ = 0 solved with another reference radius or another drive; F2 to
    # 1e-5 only: the prescribed-slip solve is its own fixed point, and F2 the small net of the
    # patch's opposing tractions (measured 2.4e-6 apart; a wrong radius moves it by 10 %)
    for mu in (math.inf, 1.0):
        zero = by_value(longitudinal, "kappa", mu)[0.0]
        assert zero["converged"] == 1
        assert zero["F2_N"] == pytest.approx(free_half["traction"]["longitudinal_force_N"], rel=1e-5)
        assert zero["F_R_N"] == pytest.approx(free_half["rolling"]["rolling_resistance_N"], rel=1e-6)


def test_slope_at_free_rolling_is_the_adhesion_stiffness(longitudinal):
    # catches: a curve whose κ and F2 do not belong together, or a friction solve that loses the
    # adhesion stiffness at small slip; reference: a central difference of two independent adhesion
    # solves at another step
    h = H / 2
    adhesion = {
        s: solve_rolling(coarse('operation.drive="slip_ratio"', f"operation.slip_ratio={s * h}")) for s in (1, -1)
    }
    stiffness = (adhesion[1]["traction"]["longitudinal_force_N"] - adhesion[-1]["traction"]["longitudinal_force_N"]) / (
        2 * h
    )
    for mu in (math.inf, 1.0):
        rows = by_value(longitudinal, "kappa", mu)
        assert all(rows[k]["converged"] and rows[k]["trusted"] for k in (H, -H))
        slope = (rows[H]["F2_N"] - rows[-H]["F2_N"]) / (2 * H)
        assert slope == pytest.approx(stiffness, rel=2e-3)


@pytest.mark.slow
def test_results_do_not_depend_on_jobs():
    # catches: chains that depend on the number of processes, rows finished in the wrong place
    runs = [run_curve(coarse(), "longitudinal", H, points=3, jobs=j, progress=False) for j in (1, 2)]
    assert [[{k: v for k, v in r.items() if k != "seconds"} for r in rows] for rows in runs] == [
        [{k: v for k, v in r.items() if k != "seconds"} for r in runs[0]]
    ] * 2


def test_lateral_force_and_moment_are_odd(lateral):
    # catches: the drift applied with a sign of |α|, rows put at the wrong α
    for mu, tol in ((math.inf, 1e-6), (1.0, 1e-3)):
        rows = by_value(lateral, "alpha_deg", mu)
        for a in (1.0,):
            plus, minus = rows[a], rows[-a]
            assert plus["converged"] and minus["converged"]
            assert abs(plus["F3_N"]) > 100 and abs(plus["Mz_Nmm"]) > 1000
            for column in ("F3_N", "Mz_Nmm"):
                assert abs(plus[column] + minus[column]) <= tol * abs(plus[column] - minus[column])


def test_zero_slip_angle_on_the_full_model_is_free_rolling_on_the_half(lateral, free_half):
    # catches: a full-model curve whose α = 0 is not today's half model (mirror, drift at α = 0)
    for mu in (math.inf, 1.0):
        zero = by_value(lateral, "alpha_deg", mu)[0.0]
        assert zero["F_R_N"] == pytest.approx(free_half["rolling"]["rolling_resistance_N"], rel=1e-6)
        assert zero["F1_N"] == pytest.approx(free_half["load_N"], rel=1e-6)
        assert abs(zero["F3_N"]) < 1e-6 * zero["F1_N"]


def test_cli_writes_the_curve(tmp_path):
    out = tmp_path / "c"
    argv = ["curve", "longitudinal", "--max", "0.001", "--points", "2", "--one-sided", "--jobs", "1", "--quiet"]
    assert main(argv + ["--out", str(out)] + [f"--set={s}" for s in COARSE_ROLLING]) == 0
    with open(out / "longitudinal.csv", newline="") as file:
        rows = list(csv.DictReader(file))
    assert [(r["kappa"], r["mu"], r["converged"]) for r in rows] == [("0.0", "inf", "1"), ("0.001", "inf", "1")]
    assert (out / "longitudinal.png").stat().st_size > 10_000


def test_cli_keeps_unconverged_points_marked(tmp_path):
    # catches: an unconverged point dropped, or written without its reason, or exit 0
    out = tmp_path / "c"
    argv = ["curve", "longitudinal", "--max", "0.001", "--points", "2", "--one-sided", "--jobs", "1", "--quiet"]
    assert main(argv + ["--out", str(out)] + [f"--set={s}" for s in COARSE_ROLLING + ["rolling.max_iterations=2"]]) == 3
    with open(out / "longitudinal.csv", newline="") as file:
        rows = list(csv.DictReader(file))
    assert len(rows) == 2
    for r in rows:
        assert r["converged"] == "0" and "rolling.max_iterations = 2" in r["reason"]
        assert math.isfinite(float(r["F2_N"]))


def test_cli_keeps_failed_points_with_their_error(tmp_path):
    # catches: a point that raised dropped from the table, or given numbers, or exit 0
    out = tmp_path / "c"
    argv = ["curve", "longitudinal", "--max", "0.001", "--points", "2", "--one-sided", "--jobs", "1", "--quiet"]
    assert main(argv + ["--out", str(out)] + [f"--set={s}" for s in COARSE_ROLLING + ["operation.load=60000"]]) == 1
    with open(out / "longitudinal.csv", newline="") as file:
        rows = list(csv.DictReader(file))
    assert [r["kappa"] for r in rows] == ["0.0", "0.001"]
    for r in rows:
        assert r["F2_N"] == "" and r["converged"] == "0" and r["reason"].startswith("ScopeError: operation.load")


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["lateral", "--max", "2"], ("mesh.half_model", "operation.slip_angle")),
        (["longitudinal", "--max", "1.5"], ("--max", "(0, 1)")),
        (["lateral", "--max", "60", "--set", "mesh.half_model=false"], ("--max", "(0, 45)")),
        (["longitudinal", "--max", "0.1", "--points", "4"], ("--points", "odd")),
        (["longitudinal", "--max", "0.1", "--mu", "-1"], ("--mu", "> 0")),
        (["longitudinal", "--max", "0.1", "--set", "contact.friction_coefficient=0"], ("friction_coefficient",)),
    ],
)
def test_cli_errors_name_the_option(tmp_path, capsys, args, names):
    out = tmp_path / "c"
    assert main(["curve", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("skroll curve: error:") and len(err.strip().splitlines()) == 1
    for name in names:
        assert name in err
    assert not out.exists()  # refused before anything is made


def test_cli_jobs_must_be_positive(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["curve", "longitudinal", "--max", "0.1", "--jobs", "0"])
    assert exit_.value.code == 2 and "--jobs" in capsys.readouterr().err


@pytest.mark.slow
def test_longitudinal_force_saturates_at_mu_load():
    # brush model: the patch slides whole once the linear force would pass 3 μ F1 (κ ≈ 0.08 at
    # μ = 0.3 on this mesh); driving at κ = 0.12
    mu = 0.3
    rows = run_curve(coarse(), "longitudinal", 0.12, points=2, mus=[mu], symmetric=False, jobs=2, progress=False)
    r = by_value(rows, "kappa", mu)[0.12]
    assert r["converged"] == 1
    assert -r["F2_N"] == pytest.approx(mu * r["F1_N"], rel=0.02)
    assert r["sliding_fraction"] == pytest.approx(1.0, abs=1e-9)  # reported as a fully sliding patch


def test_csv_round_trip(tmp_path):
    # what write_csv writes, read_csv gives back (friction_curves --from-csv draws from it)
    from skroll.studies.curves import read_csv, write_csv

    rows = [
        {"kappa": -0.05, "mu": math.inf, "F2_N": 6526.1, "F3_N": 0.0, "Mz_Nmm": None, "F1_N": 11500.0,
         "sliding_fraction": 0.25, "friction_force_N": 1.5, "F_R_N": 196.2, "converged": 1, "trusted": 0,
         "iterations": 15, "seconds": 6.2, "reason": "the contact set cycled, 2 points"},
    ]  # fmt: skip
    path = write_csv(rows, "longitudinal", tmp_path / "c.csv")
    assert read_csv(path, "longitudinal") == rows


def test_a_chain_point_goes_on_from_its_neighbours_slip_ratio(monkeypatch):
    # the sweep chain hands the next point the whole result, so a slip-ratio solve continues from its
    # neighbour's κ and R_e; handed only result.start it re-solved free rolling and walked from κ = 0
    import skroll.rolling.driver as rolling
    from skroll.studies.sweep import solve_chain

    seen = []
    original = rolling._same_but_slip_ratio
    monkeypatch.setattr(rolling, "_same_but_slip_ratio", lambda *a: seen.append(original(*a)) or seen[-1])
    drive = 'operation.drive="slip_ratio"'
    scenes = [coarse(drive, f"operation.slip_ratio={k}") for k in (0.01, 0.02)]
    rows = solve_chain([(s, "roll", None, False) for s in scenes])
    assert all(r["status"] == "ok" for r in rows)
    assert seen[0] is None and seen[1] is not None
    assert seen[1]["traction"]["slip_ratio"] == 0.01

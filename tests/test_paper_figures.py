"""paper_figures/: every script in smoke mode (coarse mesh, few points), checked on the physics of its data."""

import csv
import math
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from paper_figures import common, fig4, make_all  # noqa: E402
from skroll.scene import load_scene  # noqa: E402
from skroll.studies.sweep import run_sweep  # noqa: E402


@pytest.fixture(scope="module")
def everything(tmp_path_factory):
    """make_all in smoke mode: the calibration (one load, few evaluations), then every figure script."""
    out = tmp_path_factory.mktemp("paper_figures")
    return make_all.main(smoke=True, out_dir=out, quiet=True)


@pytest.fixture(scope="module")
def f3(everything):
    return everything["fig3"]


@pytest.fixture(scope="module")
def f4(everything):
    return everything["fig4"]


@pytest.fixture(scope="module")
def f5(everything):
    return everything["fig5"]


@pytest.fixture(scope="module")
def fd(everything):
    return everything["drum_radius"]


def _files(data, n_rows=None):
    png, table = Path(data["png"]), Path(data["csv"])
    assert png.is_file() and png.stat().st_size > 10_000
    with open(table, newline="") as f:
        rows = list(csv.reader(f))
    if n_rows is not None:
        assert len(rows) == n_rows + 1
    return rows


@pytest.mark.slow
def test_fig3_profiles(f3):
    rows = _files(f3)
    assert {r[0] for r in rows[1:]} == {"rolling", "rolling_mu1", "static_drum", "static_flat"}
    for case in ("rolling", "static"):
        d = f3[case]
        # the pressures over the whole patch carry the load exactly (load control) ...
        assert d["load_N"] == pytest.approx(11500.0, rel=1e-6)
        # ... and the central profile, times the patch width, carries it within the mesh's accuracy
        # (the pressure falls off toward the tread edges, so the central line over-estimates a little)
        assert d["profile_load_estimate_N"] == pytest.approx(11500.0, rel=0.15)
        p = np.asarray(d["pressure_MPa"])
        assert p.min() >= 0 and p.max() == pytest.approx(d["central_peak_pressure_MPa"], rel=1e-12)
        # the patch maximum is over the whole tread, the central line is part of it
        assert d["patch_peak_pressure_MPa"] >= d["central_peak_pressure_MPa"] * (1 - 1e-12)
    # static footprint on a flat plate: symmetric about x2 = 0
    assert abs(f3["static"]["central_peak_x2_mm"]) < 1e-6
    assert abs(f3["static"]["pressure_centroid_x2_mm"]) < 1e-6
    # on the convex drum the same load is carried on a shorter patch at a higher pressure
    assert f3["static_drum"]["central_peak_pressure_MPa"] > f3["static"]["central_peak_pressure_MPa"]
    assert f3["static_drum"]["contact_length_mm"] < f3["static"]["contact_length_mm"]
    # docs/model.md §7: rolling moves the pressure toward the inlet (x2 < 0)
    assert f3["rolling"]["pressure_centroid_x2_mm"] < f3["static"]["pressure_centroid_x2_mm"]
    assert f3["rolling_reference"]["pressure_centroid_x2_mm"] < f3["static"]["pressure_centroid_x2_mm"]
    # the edge ratios are those of the profile: |p_t2|/p_n at the first and last contact points
    x, pn, pt = (np.asarray(f3["rolling"][k]) for k in ("x2_mm", "pressure_MPa", "shear_MPa"))
    inside = np.flatnonzero(pn > 0)
    for (xe, ratio), i in zip(f3["rolling"]["inlet_edge"] + f3["rolling"]["outlet_edge"], [*inside[:3], *inside[-3:]]):
        assert xe == x[i] and ratio == pytest.approx(abs(pt[i]) / pn[i], rel=1e-12)
    # Coulomb friction with mu = 1 changes F_R little (few points slide) and never exceeds the disc
    mu = f3["rolling_mu"]
    assert mu["F_R"] == pytest.approx(f3["rolling"]["F_R"], rel=0.02)
    with open(f3["csv"], newline="") as f:
        coulomb = [r for r in csv.DictReader(f) if r["case"] == "rolling_mu1" and float(r["pressure_MPa"]) > 0]
    assert all(float(r["shear_over_pressure"]) <= 1.0 + 1e-6 for r in coulomb)
    assert f3["rolling"]["F_R"] > 0


def test_fig4_speed(f4):
    _files(f4, n_rows=4 + len(f4["hot"]))
    assert not f4["failed"] and len(f4["hot"]) == 2
    # B/omega constant: the flow law is rate-independent, F_R does not depend on speed
    for rise in f4["speed_rise"].values():
        assert rise < 1e-6
    by_load = {}
    for r in f4["rows"]:
        by_load.setdefault(r["load_N"], []).append(r)
        # the dissipated power scales with the speed: P = F_R V
        assert r["power_W"] == pytest.approx(r["F_R"] * r["speed_kmh"] / 3.6, rel=1e-9)
    loads = sorted(by_load)
    assert by_load[loads[0]][0]["F_R"] < by_load[loads[-1]][0]["F_R"]
    assert "speed-independent" in f4["caption"]
    # self-heating: its own cold solve equals the sweep's cold point (two independent runs of one scene)
    cold = {r["speed_kmh"]: r["F_R"] for r in by_load[f4["hot_load_N"]]}
    hot = f4["hot"]
    for h in hot:
        assert h["F_R_cold_N"] == pytest.approx(cold[h["speed_kmh"]], rel=1e-5)
        assert h["peak_temperature_C"] > 20.0 and h["F_R_hot_N"] != pytest.approx(h["F_R_cold_N"], rel=1e-3)
    # more power at the higher speed: the tire runs hotter
    assert hot[-1]["peak_temperature_C"] > hot[0]["peak_temperature_C"]


def test_fig5_load(f5):
    rows = f5["rows"]
    _files(f5, n_rows=len(rows) + len(f5["reference"]["rows"]) + len(f5["shipped"]["rows"]))
    assert not f5["failed"] and len(rows) == 3 and not f5["reference"]["failed"]
    for key in ("F_R_drum_N", "F_R_flat_N"):
        values = [r[key] for r in rows]
        assert all(a < b for a, b in zip(values, values[1:])), f"{key} grows with F1: {values}"
        assert f5["fits"][key]["r2"] > 0.97  # close to a straight line
    for r in rows:
        assert r["F_R_flat_N"] < r["F_R_drum_N"]  # F_R∞ < F_R
        assert 0.5 < r["flat_over_drum"] < 1.0
        assert 0.005 < r["coefficient_drum"] < 0.03
    assert f5["clark_ratio"] == pytest.approx(math.sqrt(1000 / 1312.8))
    # the paper's working range: compression u0 under 8 % of the rubber thickness at the largest load
    assert f5["max_compression_fraction"] < 0.08


def test_drum_radius(fd):
    rows = fd["rows"]
    _files(fd, n_rows=len(rows))
    assert not fd["failed"] and [r["drum_radius_mm"] for r in rows] == [400.0, 1000.0, 2500.0, math.inf]
    values = [r["F_R_N"] for r in rows]
    assert all(a > b for a, b in zip(values, values[1:])), f"F_R falls as Rd grows: {values}"
    ratios = [r["flat_over_drum"] for r in rows]
    assert all(a < b for a, b in zip(ratios, ratios[1:])) and ratios[-1] == 1.0
    assert 0.5 < fd["flat_over_drum_1000"] < 1.0
    assert fd["clark_1000"] == pytest.approx(0.8728, abs=1e-4)


def test_fig5_and_drum_radius_agree(f5, fd):
    """The same scene (11.5 kN on the 1000 mm drum) solved in two sweeps gives the same F_R."""
    a = next(r["F_R_drum_N"] for r in f5["rows"] if r["load_N"] == 11500.0)
    b = next(r["F_R_N"] for r in fd["rows"] if r["drum_radius_mm"] == 1000.0)
    # each solved to rolling.tolerance = 1e-6; one of them may be warm-started from a neighbour
    assert a == pytest.approx(b, rel=1e-6)


@pytest.mark.slow
def test_a_scene_two_figures_share_is_solved_once(everything, f3, f5, fd):
    """make_all solves 11.5 kN on the 1000 mm drum (calibrated) once: fig3's rolling case, fig4's cold solve
    (at the scene's 60 km/h), fig5's and drum_radius's rows are that one solve, bit for bit; every other point is
    solved (fresh output)."""
    points = everything["points"]
    assert points["shared"] >= 4 and points["solved"] + points["shared"] == points["points"]
    a = next(r["F_R_drum_N"] for r in f5["rows"] if r["load_N"] == 11500.0)
    b = next(r["F_R_N"] for r in fd["rows"] if r["drum_radius_mm"] == 1000.0)
    c = next(r["F_R"] for r in everything["fig4"]["rows"] if r["load_N"] == 11500.0)
    assert a == b == c == f3["rolling"]["F_R"]
    assert len(points["rolling_solve_times_s"]) == points["solved"] - 2  # the two static solves have none


def test_overlapped_steps_claim_shared_scenes_in_step_order(monkeypatch, tmp_path):
    """make_all's overlapped steps: a later step starts only once the one before has claimed its scenes, so
    a scene both sweep is solved by the earlier step (even if that one waits before its sweep) and the later
    one takes its row."""
    calls = []

    def fake_run_sweep(base, points, **kwargs):
        calls.append([p["operation.load"] for p in points])
        time.sleep(0.05)
        return [{**p, "status": "ok", "solved": 1, "wall_time_s": 0, "F_R": p["operation.load"] / 100} for p in points]

    for name, value in (("run_sweep", fake_run_sweep), ("SOLVED", {}), ("PENDING", {}), ("STATS", {**common.STATS})):
        monkeypatch.setattr(common, name, value)
    common.STATS.update(points=0, solved=0, shared=0, rolling_solve_times_s=[])

    def first():
        with common.waiting():  # lets the other steps run before this one has claimed anything
            time.sleep(0.2)
        return common.sweep(None, {"operation.load": [6000.0, 8000.0]}, tmp_path, "first")

    def second():
        return common.sweep(None, {"operation.load": [8000.0, 9000.0]}, tmp_path, "second")

    results, _ = make_all._overlapped({"first": (first, {}), "second": (second, {})})
    assert calls == [[6000.0, 8000.0], [9000.0]]
    shared = results["second"][0][0]
    assert shared["F_R"] == 80.0 and shared["solved"] == 0 and common.STATS["shared"] == 1


@pytest.mark.slow
def test_overlapped_steps_give_the_tables_of_steps_in_turn(everything, tmp_path):
    """make_all on its pool runs the figure steps overlapped; in this process (jobs = 1) one after another:
    the same points in the same chains, so every table agrees (to rounding: a worker reuses the symbolic
    factorization of whatever it solved last)."""
    from benchmarks.compare_figures import TABLES, compare

    make_all.main(smoke=True, out_dir=tmp_path, jobs=1, quiet=True)
    assert everything["points"]["shared"] == common.STATS["shared"]
    for name in TABLES:
        worst, where, problems = compare(Path(everything["fig3"]["csv"]).parent / name, tmp_path / name)
        assert not problems and worst < 1e-9, (name, where)


def test_fig4_cold_rows_at_every_speed_are_the_solve_at_one(tmp_path):
    """fig4 solves each load once: a cold solve at 70 km/h is the one at 30 km/h (F_R, energy balance, to
    rounding), its ω and P those of 30 km/h scaled by the speed (cold_rows)."""
    base = load_scene(None, ["mesh.n_fine=16", "mesh.n_radial=3", "mesh.n_axial=2"])
    solved = {
        v: run_sweep(base, {"operation.load": [6000.0], "operation.speed_kmh": [v]}, jobs=1, progress=False)[0]
        for v in (30.0, 70.0)
    }
    for v, r in solved.items():
        (row,) = fig4.cold_rows([solved[30.0]], [v], 30.0)
        rolling = r["summary"]["rolling"]
        expected = (6000.0, v, r["F_R"], r["coefficient"], rolling["dissipated_power_W"], rolling["omega_rad_s"])
        assert row[:6] == pytest.approx(expected, rel=1e-12)
        assert row[6] == pytest.approx(r["energy_balance_error"], rel=1e-9)


def test_each_csv_holds_the_columns_its_plot_draws(everything):
    for name in ("fig3", "fig4", "fig5", "drum_radius"):
        data = everything[name]
        with open(data["csv"], newline="") as f:
            table = list(csv.DictReader(f))
        assert table, name
        for column in data["plotted"]:
            assert column in table[0], f"{name}.csv lacks {column}"
            values = [r[column] for r in table]
            assert all(v != "" for v in values), f"{name}.csv: {column} has empty cells"
            if column not in ("case", "state", "parameters"):
                assert np.isfinite([float(v) for v in values if v not in ("nan", "inf")]).all()


def _rows(text):
    return [line for line in text.splitlines() if line.startswith("| ") and not line.startswith("| result")]


def _row(text, words):
    (line,) = [line for line in _rows(text) if words in line]
    return line


def test_make_all_reproduction(everything):
    """REPRODUCTION.md: one row per docs/model.md §7 result, its numbers those of the run; calibrated scene usable."""
    path = Path(everything["reproduction"])
    assert path.parent != ROOT / "paper_figures"  # a smoke run never overwrites the committed table
    text = path.read_text()
    table = _rows(text)
    assert len(table) == 11 and all(line.count(" | ") == 5 for line in table)
    assert "SMOKE" in text and "make_all.py --smoke" in text
    f5 = everything["fig5"]
    assert f"calibrated {f5['flat_over_drum_at_max_load']:.3f}" in text
    cal = everything["calibration"]
    assert f"ε0 = {cal['fitted']['rubber.epsilon0']:.4g}" in text
    fitted = load_scene(cal["scene_file"])
    assert fitted["rubber"]["epsilon0"] == cal["fitted"]["rubber.epsilon0"]
    # the figures ran on the calibrated scene
    assert everything["fig3"]["scene"]["rubber"]["epsilon0"] == fitted["rubber"]["epsilon0"]
    assert (path.parent / "summary.json").is_file()
    for name in ("fig3", "fig4", "fig5", "drum_radius"):
        assert Path(everything[name]["png"]).name in text


def test_reproduction_carries_both_parameter_sets(everything):
    """Where calibration matters, each row gives the calibrated and the computed-band fit value, from their own runs."""
    text = Path(everything["reproduction"]).read_text()
    f3, f5 = everything["fig3"], everything["fig5"]
    u5 = f5["reference"]
    # the uncalibrated run really is the paper's G* with the stated eps0, not the calibrated rubber
    assert u5["rubber"]["viscous_shear_modulus"] == 3.2
    assert u5["rubber"]["epsilon0"] == everything["uncalibrated"]["overrides"]["rubber.epsilon0"]
    assert u5["rubber"] != f5["scene"]["rubber"]
    r, u = f3["rolling"], f3["rolling_reference"]
    peak = _row(text, "moves the peak pressure toward the inlet")
    assert f"calibrated peak {r['central_peak_pressure_MPa']:.3f} MPa" in peak
    assert f"computed-band fit peak {u['central_peak_pressure_MPa']:.3f} MPa" in peak
    line = _row(text, "close to a straight line (fig. 5)")
    for label, fits in (("calibrated", f5["fits"]), ("computed-band fit", u5["fits"])):
        assert f"{label} F_R = {fits['F_R_drum_N']['slope']:.5f}·F1" in line
    band = _row(text, "F_R/F1 on the 1000 mm drum")
    for label, rows in (("calibrated", f5["rows"]), ("computed-band fit", u5["rows"])):
        c = [x["coefficient_drum"] for x in rows]
        assert f"{label} {min(c):.4f}–{max(c):.4f}" in band
    assert "fitted to the measured band" in band
    ratio = _row(text, "Flat-road correction")
    assert f"calibrated {f5['flat_over_drum_at_max_load']:.3f}" in ratio
    assert f"computed-band fit {u5['rows'][-1]['flat_over_drum']:.3f}" in ratio
    # the study's numbers are those of the committed JSON, with its command and commit
    study = everything["ratio_study"]
    assert study["command"] in ratio and str(study["commit"]) in ratio
    for v in study["variants"]:
        assert v["label"] in ratio
        if "ratio" in v:
            assert f"{v['ratio']:.3f}" in ratio


def test_peak_row_quotes_measures_converged_under_refinement(everything):
    """The quantities the peak row names as quoted change by less than 1 % on the next finer mesh (same run)."""
    text = Path(everything["reproduction"]).read_text()
    f3 = everything["fig3"]
    r, rf = f3["rolling"], f3["rolling_finer"]
    assert rf["patch_peak_pressure_MPa"] > 0 and f3["finer_mesh"] != f3["mesh"]
    peak = _row(text, "moves the peak pressure toward the inlet")
    quoted = peak.split("Quoted: ")[1].split(", which change")[0]
    keys = {"the central peak": "central_peak_pressure_MPa", "the pressure centroid": "pressure_centroid_x2_mm"}
    named = [k for k in keys if k in quoted]
    assert named, quoted
    for name in named:
        change = rf[keys[name]] / r[keys[name]] - 1
        assert abs(change) < 0.01, (name, change)
        assert f"{100 * change:+.2f} %" in peak


def test_every_figure_csv_marks_the_quality_gate(everything):
    """Each figure's CSV has a trusted column (0/1) per point; the page counts the untrusted solves."""
    for name, columns in (
        ("fig3", ["trusted"]),
        ("fig4", ["trusted"]),
        ("fig5", ["trusted", "trusted_drum", "trusted_flat"]),
        ("drum_radius", ["trusted", "ratio_trusted"]),
    ):
        with open(everything[name]["csv"], newline="") as f:
            table = list(csv.DictReader(f))
        for column in columns:
            assert {r[column] for r in table} <= {"0", "1"}, (name, column)
        for r in table:  # an untrusted point says why
            assert (r["trusted"] == "1") == (r["untrusted_reasons"] == ""), (name, r)
    text = Path(everything["reproduction"]).read_text()
    gates = make_all._gates(everything)
    assert f"{sum(t for *_, t in gates)} of {len(gates)} drawn solves trusted" in text


def test_straight_line_row_quotes_the_loglog_slopes_of_the_csv(everything):
    """The straight-line row quotes d ln F_R / d ln F1 of each parameter set, as fitted from fig5.csv here."""
    with open(everything["fig5"]["csv"], newline="") as f:
        table = list(csv.DictReader(f))
    line = _row(Path(everything["reproduction"]).read_text(), "close to a straight line (fig. 5)")
    for name, label in (
        ("calibrated", "calibrated"),
        ("computed_band_fit", "computed-band fit"),
        ("shipped", "shipped ε0 = 0.01"),
    ):
        rows = [r for r in table if r["parameters"] == name]
        x = np.log([float(r["load_N"]) for r in rows])
        y = np.log([float(r["F_R_drum_N"]) for r in rows])
        slope = np.polyfit(x, y, 1)[0]
        assert f"{label} {slope:.2f}" in line.split("Log–log slope")[1], (name, slope)
    assert everything["fig5"]["shipped"]["rubber"]["epsilon0"] == 0.01


def test_sliding_shares_are_from_this_run(everything):
    """Both μ = 1 and μ = 0.8 sliding shares in the adhesion row come from fig3's own Coulomb solves."""
    f3 = everything["fig3"]
    line = _row(Path(everything["reproduction"]).read_text(), "same order as the pressure there")
    for case in ("rolling_mu", "rolling_mu_low"):
        mu = f3[case]
        assert f"μ = {mu['mu']:g}: " in line
        assert f"{100 * (mu['sliding_fraction'] or 0.0):.1f} %" in line

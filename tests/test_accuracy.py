"""Accuracy on request (skroll/studies/accuracy.py): the extrapolation on manufactured sequences, the ladder on
the coarse paper scene against one finer solve, the sector study, the fine zone, the rung transfer, the CLI."""

import argparse
import json
import math

import pytest
from conftest import MESH_24, MESH_36

from skroll.cli import main as skroll
from skroll.cli.solve import accuracy_value
from skroll.model import resolve
from skroll.numerics.discretize import discretize
from skroll.rolling import solve_rolling
from skroll.scene import load_scene
from skroll.studies import accuracy
from skroll.studies.accuracy import (
    coarse_counts,
    extrapolate,
    fine_zone_for,
    footprint,
    rung_counts,
    sector_study,
    solve_accurate,
    transfer,
    with_mesh,
)
from skroll.studies.points import SweepError, read_csv
from skroll.studies.sweep import run_sweep

# --- the extrapolation alone --------------------------------------------------------------------


@pytest.mark.parametrize("order", [1.0, 2.0, 2.4])
def test_richardson_recovers_limit_and_order(order):
    h = [0.1 / 1.5**k for k in range(3)]
    f = [10.0 + 3.0 * x**order for x in h]
    e = extrapolate(h, f)
    assert e["method"] == "richardson"
    assert e["order"] == pytest.approx(order, rel=1e-6)
    assert e["extrapolated"] == pytest.approx(10.0, rel=1e-9)
    true_error = abs(f[-1] - 10.0)
    assert e["estimate"] == pytest.approx(1.25 * true_error, rel=1e-6)  # Roache's factor for three grids
    assert e["order_used"] == e["order"] and "observed order" in e["note"]


def test_an_observed_order_above_the_elements_order_is_capped_to_it():
    # f = 10 + 3 h^3.5: observed 3.5 > ORDER_CAP 2.5, Richardson with the formal order 2
    h = [0.1 / 1.5**k for k in range(3)]
    f = [10.0 + 3.0 * x**3.5 for x in h]
    e = extrapolate(h, f)
    assert accuracy.ORDER_CAP == 2.5 and accuracy.FORMAL_ORDER == 2.0
    assert e["method"] == "richardson" and e["order"] == pytest.approx(3.5, rel=1e-6) and e["order_used"] == 2.0
    assert "above 2.5" in e["note"] and "order 2" in e["note"]
    d23 = f[1] - f[2]
    f_inf2 = f[2] - d23 * h[2] ** 2 / (h[1] ** 2 - h[2] ** 2)  # Richardson with p = 2
    assert e["extrapolated"] == pytest.approx(f_inf2, rel=1e-12)
    assert e["estimate"] == pytest.approx(1.25 * abs(f[2] - f_inf2), rel=1e-9)
    true_error = abs(f[2] - 10.0)
    assert e["estimate"] > 2.0 * true_error  # bounds it (with p = 3.5 it would be 1.25x)
    # below the cap the observed order is trusted
    g = [10.0 + 3.0 * x**2.45 for x in h]
    assert extrapolate(h, g)["order_used"] == pytest.approx(2.45, rel=1e-6)
    assert e["relative_estimate"] == pytest.approx(e["estimate"] / f[-1])


def test_richardson_uses_the_last_three_of_a_longer_ladder_and_uneven_ratios():
    h = [0.2, 0.13, 0.09, 0.05]
    f = [5.0 - 2.0 * x**2 + (0.3 if x == 0.2 else 0.0) for x in h]  # the first rung is off the curve
    e = extrapolate(h, f)
    assert e["method"] == "richardson" and e["order"] == pytest.approx(2.0, rel=1e-6)
    assert e["extrapolated"] == pytest.approx(5.0, rel=1e-9)


def test_non_monotone_ladder_falls_back_to_the_spread_and_says_so():
    e = extrapolate([0.1, 0.0667, 0.0444], [196.54, 196.90, 195.77])
    assert e["method"] == "spread"
    assert "not monotone" in e["note"]
    assert e["estimate"] == pytest.approx(196.90 - 195.77)
    assert e["order"] is None


def test_an_order_outside_the_sane_range_falls_back_to_the_spread():
    h = [0.1 / 1.5**k for k in range(3)]
    f = [1.0 + 50.0 * x**7 for x in h]  # order 7 > ORDER_RANGE[1]
    e = extrapolate(h, f)
    assert e["method"] == "spread" and "outside" in e["note"]
    assert e["order"] == pytest.approx(7.0, rel=1e-6)
    assert e["estimate"] == pytest.approx(abs(f[0] - f[-1]))


def test_two_rungs_assume_order_one_and_one_rung_gives_no_estimate():
    e = extrapolate([0.1, 0.05], [2.0, 1.5])
    assert e["method"] == "two rungs" and e["extrapolated"] == pytest.approx(1.0)
    assert e["estimate"] == pytest.approx(0.5)
    assert extrapolate([0.1], [2.0])["estimate"] is None


def test_mesh_counts():
    assert rung_counts((24, 4, 3), 1.5, 0) == (24, 4, 3)
    assert rung_counts((24, 4, 3), 1.5, 2) == (54, 9, 7)
    assert rung_counts((24, 4, 1), 1.5, 2, plane_strain=True) == (54, 9, 1)
    acc = load_scene()["accuracy"]
    tire = load_scene()["tire"]
    # the paper's static footprint (62.5 mm): the coarse mesh of the defaults study
    assert coarse_counts(acc, tire, 62.5, 0.3) == (24, 4, 3)
    # a contact three times shorter: three times finer along φ, the radial elements at most 3 h_c
    n_fine, n_radial, n_axial = coarse_counts(acc, tire, 62.5 / 3, 0.3)
    assert n_fine == 72 and n_radial >= 6 and n_axial >= 4


# --- the fine zone follows the patch ----------------------------------------------------------


def test_fine_zone_rule():
    assert fine_zone_for(0.1, 0.3, math.pi / 3) == (0.3, False)
    a, adapted = fine_zone_for(0.2, 0.3, math.pi / 3)
    assert adapted and a == pytest.approx(0.4)
    assert fine_zone_for(0.6, 0.3, math.pi / 3)[0] == pytest.approx(0.9 * math.pi / 3)


def test_a_patch_reaching_the_graded_zone_is_detected_and_the_zone_adapted():
    # a fine zone of ±0.08 rad around a patch of ±0.1 rad: the patch is in the graded zone
    scene = load_scene(overrides=["mesh.fine_half_angle=0.08"])
    length, patch, a, notes = footprint(accuracy._Solver(), scene)
    assert patch > 0.08
    assert a >= accuracy.FINE_MARGIN * 0.08 and a >= patch
    assert notes and "widened" in notes[0]
    # on the default zone nothing changes
    _, _, a_default, notes_default = footprint(accuracy._Solver(), load_scene())
    assert a_default == 0.3 and not notes_default


@pytest.mark.slow
def test_a_rolling_patch_outgrowing_the_fine_zone_restarts_the_ladder_on_a_wider_zone():
    # the scene's mesh as the coarsest rung, its fine zone ±0.1 rad: the rolling patch (~0.1 rad) fills it
    scene = load_scene(
        overrides=[
            "mesh.n_fine=12",
            "mesh.n_radial=4",
            "mesh.n_axial=3",
            "mesh.fine_half_angle=0.1",
            "accuracy.mesh_from_physics=false",
            "accuracy.sector_study=false",
            "accuracy.max_rungs=3",
            "accuracy.target=0.05",
        ]
    )
    result = solve_accurate(scene)
    e = result["error_estimate"]
    assert e["fine_zone_restarts"] == 1 and "ladder restarted" in e["notes"][0]
    patch = result["contact"]["patch_half_angle_rad"]
    assert e["fine_half_angle_rad"] == pytest.approx(0.2) and e["fine_half_angle_rad"] >= accuracy.FINE_MARGIN * patch
    assert e["rungs"][0] == [24, 4, 3]  # as fine a spacing on the twice wider zone
    assert result["scene"]["mesh"]["fine_half_angle"] == pytest.approx(0.2)
    rungs = [s for s in e["cost"]["solves"] if s["what"].startswith("rung")]
    assert [s["warm"] for s in rungs] == [False, False, True, True]  # each rung from the one before


# --- the rung transfer --------------------------------------------------------------------------


def test_transfer_warm_starts_the_finer_rung_to_the_cold_answer():
    coarse = solve_rolling(load_scene(overrides=MESH_24))
    fine_scene = load_scene(overrides=MESH_36)
    cold = solve_rolling(fine_scene)
    start = transfer(coarse, discretize(resolve(fine_scene).geometry))
    n = start.disc.n_dofs
    assert start.x[n] == pytest.approx(coarse.start.x[coarse.start.disc.n_dofs])  # u0 taken over
    warm = solve_rolling(fine_scene, start=start)
    assert warm["converged"]
    F_cold, F_warm = cold["rolling"]["rolling_resistance_N"], warm["rolling"]["rolling_resistance_N"]
    assert F_warm == pytest.approx(F_cold, rel=1e-4)
    assert warm["solver"]["iterations"] < cold["solver"]["iterations"]


# --- the sector study -----------------------------------------------------------------------------


@pytest.mark.parametrize("epsilon0, grows", [(0.1, True), (0.01, False)])
def test_the_sector_grows_for_slow_flow_only(epsilon0, grows):
    scene = load_scene(overrides=[f"rubber.epsilon0={epsilon0}"])
    half, estimate, rows, _ = sector_study(accuracy._Solver(), scene, 0.02, (24, 4, 3), 0.3)
    assert (half != math.pi / 3) == grows, rows
    assert estimate <= 0.02 / 3
    assert rows[0]["energy_out_over_F_R"] > 0.02 / 3 if grows else rows[0]["energy_out_over_F_R"] < 0.02 / 3
    if not grows:
        assert rows[0]["check_change"] < 0.02 / 3  # checked by one enlarged sector


class _Answer(dict):
    """A result double: its sections by key (as results.json) and by attribute (as a RollingResult)."""

    def __getattr__(self, name):
        value = self[name]
        return _Answer(value) if isinstance(value, dict) else value


class _SectorSolver:
    """F_R and E_out per sector, no solve: ±π/3 leaks (E_out/F_R 1 %), ±π/2 leaks little but the
    enlarged ±2π/3 changes F_R by 0.8 %, ±2π/3 is within 0.1 % of the ring."""

    TABLE = {math.pi / 3: (100.0, 1.0), math.pi / 2: (100.5, 0.3), 2 * math.pi / 3: (101.3, 0.1), None: (101.35, 0.0)}

    def __init__(self):
        self.sectors = []

    def roll(self, scene, start=None, label=""):
        half = accuracy.sector_half_angle(scene)
        key = None if half is None else min(self.TABLE.keys() - {None}, key=lambda h: abs(h - half))
        self.sectors.append(key)
        F, E = self.TABLE[key]
        return _Answer(rolling={"rolling_resistance_N": F, "energy_out_N": E})


def test_the_sector_study_grows_on_the_energy_out_and_on_the_enlarged_check():
    solver = _SectorSolver()
    half, estimate, rows, first = sector_study(solver, load_scene(), 0.02, (24, 4, 3), 0.3)  # limit 0.667 %
    assert [r["accepted"] for r in rows] == [False, False, True]
    assert "check_change" not in rows[0]  # E_out/F_R = 1 % over the limit: grown without a check solve
    assert rows[1]["check_change"] == pytest.approx(0.8 / 100.5)  # E_out below, the check over: grown
    assert half == pytest.approx(2 * math.pi / 3) and estimate == pytest.approx(0.1 / 101.3)
    assert solver.sectors == [math.pi / 3, math.pi / 2, 2 * math.pi / 3, None]
    assert first["rolling"]["rolling_resistance_N"] == 101.3  # the chosen sector's solve, the first rung


# --- the ladder on the coarse paper scene ---------------------------------------------------------


@pytest.mark.slow
def test_ladder_on_the_coarse_paper_scene_bounds_the_difference_to_one_finer_solve():
    scene = load_scene(overrides=["accuracy.elements_per_contact_length=6", "accuracy.target=0.02"])
    result = solve_accurate(scene)
    e = result["error_estimate"]
    assert e["met"] and e["relative_estimate"] < 0.02
    assert len(e["rungs"]) >= 3 and e["sector"]["chosen"] == "±1.047 rad"
    for name in accuracy.QUANTITIES:
        q = e["quantities"][name]
        assert len(q["rungs"]) == len(e["rungs"]) and q["method"] in ("richardson", "spread")
    assert e["cost"]["solves"][0]["what"] == "static footprint"
    rungs = [s for s in e["cost"]["solves"] if s["what"].startswith("rung")]
    assert all(s["warm"] for s in rungs) and len(rungs) == len(e["rungs"]) - 1  # rung 0 is the sector solve
    base = e["rungs"][0]
    finer = rung_counts(base, e["refinement"], len(e["rungs"]))
    reference = solve_rolling(with_mesh(scene, finer, e["fine_half_angle_rad"]))
    F, F_ref = result["rolling"]["rolling_resistance_N"], reference["rolling"]["rolling_resistance_N"]
    assert F == e["value_N"]
    assert abs(F - F_ref) <= e["estimate_N"]


# --- the CLI option -------------------------------------------------------------------------------


def test_accuracy_option_values():
    assert accuracy_value("1%") == pytest.approx(0.01)
    assert accuracy_value("0.02") == pytest.approx(0.02)
    for bad in ("0", "150%", "one", "-1%"):
        with pytest.raises(argparse.ArgumentTypeError):
            accuracy_value(bad)


def test_plain_run_stays_one_solve():
    assert load_scene()["accuracy"]["target"] == 0.0
    with pytest.raises(ValueError):
        solve_accurate(load_scene())


def test_estimate_line():
    summary = {"error_estimate": {"value_N": 196.23, "estimate_N": 0.81, "met": True, "target": 0.01}}
    assert accuracy.estimate_line(summary) == "F_R = 196.2 ± 0.8 N (estimated)"


# --- a sweep with accuracy ------------------------------------------------------------------------

ERROR_COLUMNS = (
    "accuracy_target",
    "F_R_error_estimate",
    "F_R_relative_error_estimate",
    "F_R_extrapolated",
    "error_method",
    "accuracy_met",
    "accuracy_mesh",
)
# a cheap ladder: coarsest rung 12 x 4 x 3 from the footprint, three rungs, the scene's sector
CHEAP_LADDER = MESH_24 + [
    "accuracy.elements_per_contact_length=4",
    "accuracy.sector_study=false",
    "accuracy.max_rungs=3",
]


@pytest.mark.slow
def test_sweep_with_accuracy_fills_the_error_columns_and_resumes(tmp_path):
    argv = ["--vary", "operation.load=8000,11500", "--jobs", "1", "--quiet", "--no-fields"]
    argv += [a for s in CHEAP_LADDER for a in ("--set", s)]
    assert skroll(["sweep", *argv, "--out", str(tmp_path / "acc"), "--accuracy", "5%"]) == 0
    rows = read_csv(tmp_path / "acc" / "sweep.csv")
    assert [r["status"] for r in rows] == ["ok", "ok"]
    for r in rows:
        summary = json.loads((tmp_path / "acc" / r["point"] / "results.json").read_text())
        e = summary["error_estimate"]
        assert r["accuracy_target"] == pytest.approx(0.05)
        assert r["F_R"] == pytest.approx(e["value_N"], rel=1e-12)
        assert r["F_R_error_estimate"] == pytest.approx(e["estimate_N"], rel=1e-12) and r["F_R_error_estimate"] > 0
        assert r["F_R_relative_error_estimate"] == pytest.approx(e["relative_estimate"], rel=1e-12)
        assert r["error_method"] == e["quantities"]["rolling_resistance_N"]["method"] in ("richardson", "spread")
        assert r["accuracy_met"] == int(e["met"])
        assert r["accuracy_mesh"] == "x".join(map(str, e["rungs"][-1])) and len(e["rungs"]) == 3
        assert e["requested_scene"]["accuracy"]["target"] == 0.05
    # resumed: the ladder points are read back (their results.json answers the requested scene)
    again = run_sweep(
        load_scene(overrides=CHEAP_LADDER),
        {"operation.load": [8000, 11500]},
        out=tmp_path / "acc",
        jobs=1,
        progress=False,
        accuracy=0.05,
    )
    assert [r["solved"] for r in again] == [0, 0]
    assert [r["F_R_error_estimate"] for r in again] == [r["F_R_error_estimate"] for r in rows]
    # without accuracy: one solve per point, the error columns empty
    plain = run_sweep(load_scene(overrides=CHEAP_LADDER), {"operation.load": [8000, 11500]}, jobs=1, progress=False)
    assert [r["status"] for r in plain] == ["ok", "ok"]
    assert all("error_estimate" not in r["summary"] for r in plain)
    assert all(r.get(c) is None for r in plain for c in ERROR_COLUMNS)
    assert skroll(["sweep", *argv, "--out", str(tmp_path / "plain")]) == 0
    for r in read_csv(tmp_path / "plain" / "sweep.csv"):
        assert all(r[c] in (None, "") for c in ERROR_COLUMNS)  # empty cells (text columns read back as "")
    with pytest.raises(SweepError, match="only for mode roll"):
        run_sweep(load_scene(overrides=MESH_24), {"operation.load": [8000]}, mode="static", accuracy=0.05)

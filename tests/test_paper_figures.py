"""paper_figures/: every script in smoke mode (coarse mesh, few points), checked on the physics of its data."""

import csv
import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from paper_figures import make_all  # noqa: E402
from skroll.scene import load_scene  # noqa: E402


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


def test_fig3_profiles(f3):
    rows = _files(f3)
    assert {r[0] for r in rows[1:]} == {"rolling", "static_flat"}
    for case in ("rolling", "static"):
        d = f3[case]
        # the pressures over the whole patch carry the load exactly (load control) ...
        assert d["load_N"] == pytest.approx(11500.0, rel=1e-6)
        # ... and the central profile, times the patch width, carries it within the mesh's accuracy
        # (the pressure falls off toward the tread edges, so the central line over-estimates a little)
        assert d["profile_load_estimate_N"] == pytest.approx(11500.0, rel=0.15)
        p = np.asarray(d["pressure_MPa"])
        assert p.min() >= 0 and p.max() == pytest.approx(d["peak_pressure_MPa"], rel=0.05)
    # static footprint on a flat plate: symmetric about x2 = 0
    assert abs(f3["static"]["peak_pressure_x2_mm"]) < 1e-6
    assert abs(f3["static"]["pressure_centroid_x2_mm"]) < 1e-6
    # docs/model.md §7: rolling moves the peak pressure toward the inlet (x2 < 0)
    assert f3["rolling"]["peak_pressure_x2_mm"] < f3["static"]["peak_pressure_x2_mm"]
    assert f3["rolling"]["pressure_centroid_x2_mm"] < f3["static"]["pressure_centroid_x2_mm"]
    # adhesion stresses exist at inlet and outlet, below the pressure peak
    assert 0 < f3["rolling"]["outlet_max_shear_MPa"] < f3["rolling"]["peak_pressure_MPa"]
    assert 0 < f3["rolling"]["inlet_max_shear_MPa"] < f3["rolling"]["peak_pressure_MPa"]
    assert f3["rolling"]["F_R"] > 0


def test_fig4_speed(f4):
    _files(f4, n_rows=4)
    assert not f4["failed"]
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


def test_fig5_load(f5):
    rows = f5["rows"]
    _files(f5, n_rows=len(rows))
    assert not f5["failed"] and len(rows) == 3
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


def test_make_all_reproduction(everything):
    """REPRODUCTION.md: one row per docs/model.md §7 result, its numbers those of the run; calibrated scene usable."""
    path = Path(everything["reproduction"])
    assert path.parent != ROOT / "paper_figures"  # a smoke run never overwrites the committed table
    text = path.read_text()
    table = [line for line in text.splitlines() if line.startswith("| ") and not line.startswith("| result")]
    assert len(table) == 11 and all(line.count(" | ") == 5 for line in table)
    assert "SMOKE" in text and "make_all.py --smoke" in text
    f5 = everything["fig5"]
    assert f"{f5['flat_over_drum_at_max_load']:.3f} at 11.5 kN" in text
    assert f"{everything['fig3']['rolling']['peak_pressure_x2_mm']:.1f} mm rolling" in text
    cal = everything["calibration"]
    assert f"ε0 = {cal['fitted']['rubber.epsilon0']:.4g}" in text
    fitted = load_scene(cal["scene_file"])
    assert fitted["rubber"]["epsilon0"] == cal["fitted"]["rubber.epsilon0"]
    # the figures ran on the calibrated scene
    assert everything["fig3"]["scene"]["rubber"]["epsilon0"] == fitted["rubber"]["epsilon0"]
    assert (path.parent / "summary.json").is_file()
    for name in ("fig3", "fig4", "fig5", "drum_radius"):
        assert Path(everything[name]["png"]).name in text

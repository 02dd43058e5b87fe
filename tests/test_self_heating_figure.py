"""paper_figures/self_heating.py in its fast mode (coarse mesh): the CSVs hold what the plot draws,
and their data obey what the model implies."""

import csv
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from paper_figures import self_heating  # noqa: E402

# what the three panels draw: (a) the section map, (b) peak and mean against time per load,
# (c) F_R cold and hot against speed per load
DRAWN = {
    "self_heating_section.csv": ["r_mm", "x3_mm", "temperature_C", "trusted"],
    "self_heating_warmup.csv": ["load_N", "time_s", "peak_temperature_C", "mean_temperature_C", "F_R_N"],
    "self_heating_speed.csv": ["load_N", "speed_kmh", "F_R_cold_N", "F_R_hot_N", "peak_temperature_C", "trusted"],
}


@pytest.fixture(scope="module")
def fast(tmp_path_factory):
    out = tmp_path_factory.mktemp("self_heating")
    data = self_heating.main(fast=True, out_dir=out)
    tables = {}
    for name in DRAWN:
        with open(out / name, newline="") as f:
            rows = list(csv.DictReader(f))
        tables[name] = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    return out, data, tables


@pytest.mark.slow
def test_the_csvs_hold_the_columns_the_plot_draws(fast, tmp_path):
    out, data, tables = fast
    assert Path(data["png"]).stat().st_size > 10_000
    for name, columns in DRAWN.items():
        assert set(columns) <= set(tables[name]), name
        assert (out / name).parent == Path(data["png"]).parent  # next to the PNG
    # the plot drawn again from those columns alone
    for name, columns in DRAWN.items():
        with open(tmp_path / name, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(columns)
            w.writerows(zip(*(tables[name][c] for c in columns)))
    assert Path(self_heating.plot(tmp_path, (11500.0, 60.0), "test")).is_file()


@pytest.mark.slow
def test_the_data_obey_the_model(fast):
    _, _, t = fast
    ambient = 25.0
    w = t["self_heating_warmup.csv"]
    for load in np.unique(w["load_N"]):
        sel = w["load_N"] == load
        assert w["time_s"][sel][0] == 0 and w["time_s"][sel][-1] == pytest.approx(self_heating.FAST_MINUTES * 60)
        assert np.all(np.diff(w["peak_temperature_C"][sel]) > 0)
        assert np.all(w["peak_temperature_C"][sel] >= w["mean_temperature_C"][sel])
        assert np.all(np.diff(w["F_R_N"][sel]) <= 0)  # warming rubber dissipates less
    v = t["self_heating_speed.csv"]
    assert np.all(v["F_R_hot_N"] < v["F_R_cold_N"])
    for load in np.unique(v["load_N"]):
        sel = v["load_N"] == load
        cold, hot, speed = v["F_R_cold_N"][sel], v["F_R_hot_N"][sel], v["speed_kmh"][sel]
        assert np.ptp(cold) < 1e-4 * cold.mean()  # B ∝ ω: cold F_R is speed-independent by construction
        assert hot[np.argmax(speed)] < hot[np.argmin(speed)]  # faster: more power P = F_R V, hotter
    s = t["self_heating_section.csv"]
    assert s["temperature_C"].min() > ambient
    at_map = (v["load_N"] == v["load_N"].max()) & (v["speed_kmh"] == self_heating.MAP_SPEED)
    assert s["temperature_C"].max() == pytest.approx(v["peak_temperature_C"][at_map][0], abs=1e-9)


@pytest.mark.slow
def test_the_quality_gate_and_the_rubber_are_recorded(fast):
    """Each steady state's quality gate is in the CSVs (0/1), and the caption names the rubber's G, G*, ε0."""
    _, _, t = fast
    for name in ("self_heating_section.csv", "self_heating_speed.csv"):
        assert set(np.unique(t[name]["trusted"])) <= {0.0, 1.0}, name
    base = self_heating.as_scene(self_heating.common.base_scene(None, True), self_heating.CALIBRATED)
    text = self_heating.caption(base, True)
    assert "G* = 4.85 MPa" in text and "ε0 = 0.0032" in text and "G = 3.9 MPa" in text

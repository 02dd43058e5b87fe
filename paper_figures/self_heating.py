"""Self-heating (docs/model.md §10): the steady temperature of the section at 11.5 kN and 60 km/h,
the warm-up curves at 6, 8.5 and 11.5 kN (60 km/h), and F_R cold against hot over 30–70 km/h (the
axes of the paper's Fig. 4: with heating F_R is no longer speed-independent).

On the calibrated rubber of the other figures (ε0 = 0.0032, G* = 4.85 MPa) unless ``--scene`` is
given, the defaults of ``[thermal]``.  Writes self_heating.png and, next to it, the data it draws:
self_heating_section.csv (the steady temperature at the section's nodes), self_heating_warmup.csv
and self_heating_speed.csv.

    python paper_figures/self_heating.py [--fast] [--out DIR] [--scene FILE] [--minutes M]

``--fast``: the coarse mesh, two loads, two speeds, 5 minutes (what the test runs).
"""

import argparse
import csv
import logging
import time
from pathlib import Path

try:
    from . import common
except ImportError:  # run as a script
    import common

from skroll import solve_rolling  # noqa: E402
from skroll.checks.size import discretization  # noqa: E402
from skroll.model import resolve  # noqa: E402
from skroll.output import atomic_write  # noqa: E402
from skroll.scene import as_scene  # noqa: E402
from skroll.thermal.heating import steady_heating, warm_up  # noqa: E402

log = logging.getLogger(__name__)

CALIBRATED = {"rubber.epsilon0": 0.0032, "rubber.viscous_shear_modulus": 4.85}
LOADS = [6000.0, 8500.0, 11500.0]
SPEEDS = [30.0, 40.0, 50.0, 60.0, 70.0]
MAP_SPEED = 60.0  # km/h: the temperature map and the warm-up curves
FAST_LOADS, FAST_SPEEDS, FAST_MINUTES = [6000.0, 11500.0], [30.0, 60.0], 5.0
#: the columns of each CSV the plot draws (the test checks them)
COLUMNS = {
    "section": ["r_mm", "x3_mm", "temperature_C"],
    "warmup": ["load_N", "time_s", "peak_temperature_C", "mean_temperature_C", "F_R_N"],
    "speed": ["load_N", "speed_kmh", "F_R_cold_N", "F_R_hot_N", "peak_temperature_C"],
}
FILES = {name: f"self_heating_{name}.csv" for name in COLUMNS}


def main(fast=False, out_dir=common.DEFAULT_OUT, scene=None, minutes=30.0):
    """Solve, write the three CSVs, draw self_heating.png from them; returns the paths and the wall time."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    base = common.base_scene(scene, fast)
    if scene is None:
        base = as_scene(base, CALIBRATED)
    loads, speeds = (FAST_LOADS, FAST_SPEEDS) if fast else (LOADS, SPEEDS)
    minutes = FAST_MINUTES if fast else minutes
    th = base["thermal"]
    # a cold solve at T_air is the scene's own rubber: warm-started across speeds (B ∝ ω: the same state)
    chain = th["ambient_temperature"] == th["reference_temperature"] or th["shift_law"] == "none"
    t0 = time.perf_counter()
    disc, section, warm_rows, speed_rows = None, None, [], []
    for load in loads:
        previous = None
        for speed in [MAP_SPEED] + [v for v in speeds if v != MAP_SPEED]:
            sc = as_scene(base, {"operation.load": load, "operation.speed_kmh": speed})
            disc = discretization(resolve(sc), disc)
            cold = solve_rolling(sc, disc, start=previous) if chain else None
            previous = cold
            if speed == MAP_SPEED:
                w = warm_up(sc, minutes, disc=disc, cold=cold)
                warm_rows += [(load, *row[:4]) for row in w.curve]
                log.info("warm-up %g N: peak %.1f degC after %g min", load, w.curve[-1][1], minutes)
            h = steady_heating(sc, disc=disc, cold=cold)
            t = h.thermal
            if speed in speeds:
                speed_rows.append(
                    (
                        load,
                        speed,
                        t["rolling_resistance_cold_N"],
                        t["rolling_resistance_hot_N"],
                        t["peak_temperature_C"],
                        t["mean_temperature_C"],
                        t["coupling_iterations"],
                        t["film_coefficients_W_m2K"]["tread"],
                    )
                )
            if load == loads[-1] and speed == MAP_SPEED:
                mesh = h.coupling.section.mesh
                section = [(r * 1e3, x * 1e3, T) for r, x, T in zip(mesh.p[0], mesh.p[1], h.T)]
            log.info(
                "%g N, %g km/h: F_R cold %.4g N, hot %.4g N, peak %.1f degC (%.0f s)",
                load,
                speed,
                t["rolling_resistance_cold_N"],
                t["rolling_resistance_hot_N"],
                t["peak_temperature_C"],
                time.perf_counter() - t0,
            )
    speed_rows.sort()
    paths = {
        "section": common.write_table(out_dir / FILES["section"], COLUMNS["section"], section),
        "warmup": common.write_table(out_dir / FILES["warmup"], COLUMNS["warmup"], warm_rows),
        "speed": common.write_table(
            out_dir / FILES["speed"],
            COLUMNS["speed"] + ["mean_temperature_C", "coupling_iterations", "h_tread_W_m2K"],
            speed_rows,
        ),
    }
    png = plot(out_dir, (loads[-1], MAP_SPEED), caption(base, scene is None))
    return {"png": png, "csv": paths, "seconds": time.perf_counter() - t0}


def caption(scene, calibrated):
    """The figure's one-line statement of what was solved."""
    th = scene["thermal"]
    law = {
        "wlf": f"WLF shift (C1 = {th['wlf_c1']:g}, C2 = {th['wlf_c2']:g} K)",
        "arrhenius": f"Arrhenius shift (E_a = {th['activation_energy']:g} kJ/mol)",
        "none": "no shift",
    }[th["shift_law"]]
    rubber = "calibrated rubber (ε0 = 0.0032, G* = 4.85 MPa)" if calibrated else "the given scene's rubber"
    return (
        f"{rubber}, {law} about {th['reference_temperature']:g} °C, ambient {th['ambient_temperature']:g} °C, "
        f"k = {th['conductivity']:g} W/(m K); mesh {common.mesh_label(scene)}."
    )


def read(path):
    """A CSV written by ``main`` as {column: [float, ...]}."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: [float(r[k]) for r in rows] for k in rows[0]}


def plot(out_dir, map_case, text):
    """self_heating.png from the CSVs in out_dir (only the columns of ``COLUMNS``)."""
    import matplotlib.pyplot as plt
    import matplotlib.tri as mtri
    import numpy as np

    data = {name: read(Path(out_dir) / FILES[name]) for name in COLUMNS}
    plt.rcParams.update({"font.size": 9, "axes.titlesize": 9, "legend.fontsize": 8})
    fig = plt.figure(figsize=(10.0, 7.6))
    grid = fig.add_gridspec(2, 2, height_ratios=[0.75, 1])
    ax = [fig.add_subplot(grid[0, :]), fig.add_subplot(grid[1, 0]), fig.add_subplot(grid[1, 1])]

    # (a) the steady temperature of the section, mirrored about the symmetry plane x3 = 0
    s = data["section"]
    r, x3, T = (np.asarray(s[k]) for k in COLUMNS["section"])
    mirror = x3 > 0
    tri = mtri.Triangulation(np.concatenate([x3, -x3[mirror]]), np.concatenate([r, r[mirror]]))
    c = ax[0].tricontourf(tri, np.concatenate([T, T[mirror]]), levels=16, cmap="inferno")
    fig.colorbar(c, ax=ax[0], label="temperature T (°C)", shrink=0.9)
    k = int(np.argmax(T))
    peak = f"peak {T[k]:.1f} °C at r = {r[k]:.0f} mm, |$x_3$| = {x3[k]:.0f} mm"
    ax[0].plot([x3[k], -x3[k]], [r[k], r[k]], "x", color="cyan", ms=7, mew=2, label=peak)
    ax[0].legend(loc="lower center")
    ax[0].set(
        xlabel="axial position $x_3$ (mm)",
        ylabel="radius r (mm)",
        title=f"(a) steady temperature of the cross-section (rim below, tread above), "
        f"{map_case[0] / 1e3:g} kN, {map_case[1]:g} km/h",
        aspect="equal",
    )

    # (b) warm-up: a colour per load, peak solid and mean dashed, the steady peak at the right edge
    w, v = data["warmup"], data["speed"]
    loads = sorted(set(w["load_N"]))
    for i, load in enumerate(loads):
        sel = [j for j, x in enumerate(w["load_N"]) if x == load]
        minutes = [w["time_s"][j] / 60 for j in sel]
        ax[1].plot(minutes, [w["peak_temperature_C"][j] for j in sel], "-", color=f"C{i}", label=f"{load / 1e3:g} kN")
        ax[1].plot(minutes, [w["mean_temperature_C"][j] for j in sel], "--", color=f"C{i}")
        steady = [
            v["peak_temperature_C"][j]
            for j, x in enumerate(v["load_N"])
            if x == load and v["speed_kmh"][j] == map_case[1]
        ]
        ax[1].plot([1.03 * minutes[-1]] * len(steady), steady, "<", color=f"C{i}", ms=7)
    first = ax[1].legend(title="load $F_1$", loc="upper left")
    ax[1].add_artist(first)
    styles = [ax[1].plot([], [], m, color="k")[0] for m in ("-", "--", "<")]
    ax[1].legend(styles, ["peak", "volume mean", "steady-state peak"], loc="lower right")
    ax[1].set(
        xlabel="time t (min)", ylabel="temperature T (°C)", title=f"(b) warm-up from ambient at {map_case[1]:g} km/h"
    )
    ax[1].grid(alpha=0.3)

    # (c) F_R cold (a_T = 1) against hot (steady state) over speed, a colour per load
    for i, load in enumerate(sorted(set(v["load_N"]))):
        sel = [j for j, x in enumerate(v["load_N"]) if x == load]
        speed = [v["speed_kmh"][j] for j in sel]
        ax[2].plot(speed, [v["F_R_cold_N"][j] for j in sel], "o--", color=f"C{i}", mfc="none")
        ax[2].plot(speed, [v["F_R_hot_N"][j] for j in sel], "s-", color=f"C{i}", label=f"{load / 1e3:g} kN")
    first = ax[2].legend(title="load $F_1$", loc="upper left", ncol=len(loads))
    ax[2].add_artist(first)
    styles = [ax[2].plot([], [], "o--", color="k", mfc="none")[0], ax[2].plot([], [], "s-", color="k")[0]]
    ax[2].legend(
        styles,
        ["cold ($a_T$ = 1; B ∝ ω: speed-independent)", "hot (steady state)"],
        loc="center right",
        bbox_to_anchor=(1, 0.3),
    )
    ax[2].set(
        xlabel="drum surface speed V (km/h)",
        ylabel="rolling resistance $F_R$ (N)",
        title="(c) $F_R$ cold and hot against speed",
        ylim=(0, 1.25 * max(v["F_R_cold_N"])),
    )
    ax[2].grid(alpha=0.3)
    fig.text(0.01, 0.01, text[0].upper() + text[1:], fontsize=8)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    png = atomic_write(Path(out_dir) / "self_heating.png", lambda tmp: fig.savefig(tmp, dpi=150, format="png"))
    plt.close(fig)
    return png


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fast", action="store_true", help="coarse mesh, two loads, two speeds, 5 minutes")
    p.add_argument("--out", default=str(common.DEFAULT_OUT))
    p.add_argument("--scene", default=None)
    p.add_argument("--minutes", type=float, default=30.0)
    a = p.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    log.setLevel(logging.INFO)
    data = main(a.fast, a.out, a.scene, a.minutes)
    print(f"written {data['png']}, {', '.join(map(str, data['csv'].values()))} in {data['seconds']:.0f} s")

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
import textwrap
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
    "section": ["r_mm", "x3_mm", "temperature_C", "trusted"],
    "warmup": ["load_N", "time_s", "peak_temperature_C", "mean_temperature_C", "F_R_N"],
    "speed": ["load_N", "speed_kmh", "F_R_cold_N", "F_R_hot_N", "peak_temperature_C", "trusted"],
}
FILES = {name: f"self_heating_{name}.csv" for name in COLUMNS}


def _speed_row(load, speed, h):
    """One row of self_heating_speed.csv from a steady heating (trusted: its hot solve's quality gate)."""
    t = h.thermal
    trusted, reasons = common.quality(h.result.summary)
    if not trusted:
        log.warning("%g N, %g km/h: hot solve not trusted: %s", load, speed, reasons)
    return (
        load, speed, t["rolling_resistance_cold_N"], t["rolling_resistance_hot_N"], t["peak_temperature_C"], trusted,
        t["mean_temperature_C"], t["coupling_iterations"], t["film_coefficients_W_m2K"]["tread"],
    )  # fmt: skip


def _solve(base, loads, speeds, minutes, t0):
    """Per load the warm-up (at MAP_SPEED) and the steady state at every speed; returns (section, warm-up rows,
    speed rows), the section's temperature of the largest load at MAP_SPEED."""
    th = base["thermal"]
    # a cold solve at T_air is the scene's own rubber: warm-started across speeds (B ∝ ω: the same state)
    chain = th["ambient_temperature"] == th["reference_temperature"] or th["shift_law"] == "none"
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
            if speed in speeds:
                speed_rows.append(_speed_row(load, speed, h))
            if load == loads[-1] and speed == MAP_SPEED:
                mesh, ok = h.coupling.section.mesh, common.quality(h.result.summary)[0]
                section = [(r * 1e3, x * 1e3, T, ok) for r, x, T in zip(mesh.p[0], mesh.p[1], h.T)]
            t = h.thermal
            log.info(
                "%g N, %g km/h: F_R cold %.4g N, hot %.4g N, peak %.1f degC (%.0f s)", load, speed,
                t["rolling_resistance_cold_N"], t["rolling_resistance_hot_N"], t["peak_temperature_C"],
                time.perf_counter() - t0,
            )  # fmt: skip
    return section, warm_rows, sorted(speed_rows)


def main(fast=False, out_dir=common.DEFAULT_OUT, scene=None, minutes=30.0):
    """Solve, write the three CSVs, draw self_heating.png from them; returns the paths and the wall time."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    base = common.base_scene(scene, fast)
    if scene is None:
        base = as_scene(base, CALIBRATED)
    loads, speeds = (FAST_LOADS, FAST_SPEEDS) if fast else (LOADS, SPEEDS)
    minutes = FAST_MINUTES if fast else minutes
    t0 = time.perf_counter()
    section, warm_rows, speed_rows = _solve(base, loads, speeds, minutes, t0)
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
    name = "calibrated (ε0, G* of make_all's fit, rounded)" if calibrated else None
    return (
        f"{common.rubber_label(scene, name)}; {law} about {th['reference_temperature']:g} °C, "
        f"ambient {th['ambient_temperature']:g} °C, "
        f"k = {th['conductivity']:g} W/(m K); mesh {common.mesh_label(scene)}."
    )


def read(path):
    """A CSV written by ``main`` as {column: [float, ...]}."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: [float(r[k]) for r in rows] for k in rows[0]}


def _section_panel(fig, ax, s, map_case):
    """(a) the steady temperature of the section, mirrored about the symmetry plane x3 = 0."""
    import matplotlib.tri as mtri
    import numpy as np

    r, x3, T = (np.asarray(s[k]) for k in COLUMNS["section"][:3])
    mirror = x3 > 0
    tri = mtri.Triangulation(np.concatenate([x3, -x3[mirror]]), np.concatenate([r, r[mirror]]))
    c = ax.tricontourf(tri, np.concatenate([T, T[mirror]]), levels=16, cmap="inferno")
    fig.colorbar(c, ax=ax, label="temperature T (°C)", shrink=0.9)
    k = int(np.argmax(T))
    peak = f"peak {T[k]:.1f} °C at r = {r[k]:.0f} mm, |$x_3$| = {x3[k]:.0f} mm"
    if not all(s["trusted"]):
        peak += " (hot solve NOT trusted)"
    ax.plot([x3[k], -x3[k]], [r[k], r[k]], "x", color="cyan", ms=7, mew=2, label=peak)
    ax.legend(loc="lower center")
    ax.set(
        xlabel="axial position $x_3$ (mm)",
        ylabel="radius r (mm)",
        title=f"(a) steady temperature of the cross-section (rim below, tread above), "
        f"{map_case[0] / 1e3:g} kN, {map_case[1]:g} km/h",
        aspect="equal",
    )


def _warmup_panel(ax, w, v, map_case):
    """(b) warm-up: a colour per load, peak solid and mean dashed, the steady peak at the right edge."""
    loads = sorted(set(w["load_N"]))
    for i, load in enumerate(loads):
        sel = [j for j, x in enumerate(w["load_N"]) if x == load]
        minutes = [w["time_s"][j] / 60 for j in sel]
        ax.plot(minutes, [w["peak_temperature_C"][j] for j in sel], "-", color=f"C{i}", label=f"{load / 1e3:g} kN")
        ax.plot(minutes, [w["mean_temperature_C"][j] for j in sel], "--", color=f"C{i}")
        at = [j for j, x in enumerate(v["load_N"]) if x == load and v["speed_kmh"][j] == map_case[1]]
        common.plot_marked(ax, [1.03 * minutes[-1]] * len(at), [v["peak_temperature_C"][j] for j in at],
                           [v["trusted"][j] for j in at], "<", f"C{i}", ms=7)  # fmt: skip
    first = ax.legend(title="load $F_1$", loc="upper left")
    ax.add_artist(first)
    styles = [ax.plot([], [], m, color="k")[0] for m in ("-", "--", "<")]
    ax.legend(styles, ["peak", "volume mean", "steady-state peak"], loc="lower right")
    ax.set(
        xlabel="time t (min)", ylabel="temperature T (°C)", title=f"(b) warm-up from ambient at {map_case[1]:g} km/h"
    )
    ax.grid(alpha=0.3)


def _speed_panel(ax, v):
    """(c) F_R cold (a_T = 1) against hot (steady state) over speed, a colour per load; open: hot not trusted."""
    loads = sorted(set(v["load_N"]))
    bad = False
    for i, load in enumerate(loads):
        sel = [j for j, x in enumerate(v["load_N"]) if x == load]
        speed = [v["speed_kmh"][j] for j in sel]
        ax.plot(speed, [v["F_R_cold_N"][j] for j in sel], "^--", color=f"C{i}", ms=4)
        bad |= common.plot_marked(ax, speed, [v["F_R_hot_N"][j] for j in sel], [v["trusted"][j] for j in sel], "s-",
                                  f"C{i}", label=f"{load / 1e3:g} kN")  # fmt: skip
    first = ax.legend(title="load $F_1$", loc="upper left", ncol=len(loads))
    ax.add_artist(first)
    styles = [ax.plot([], [], "^--", color="k", ms=4)[0], ax.plot([], [], "s-", color="k")[0]]
    labels = ["cold ($a_T$ = 1; B ∝ ω: speed-independent)", "hot (steady state)"]
    styles.append(ax.plot([], [], "s", color="k", mfc="white")[0] if bad else ax.plot([], [], " ")[0])
    labels.append(common.UNTRUSTED_LABEL if bad else "every hot point trusted (quality gate passed)")
    ax.legend(styles, labels, loc="center right", bbox_to_anchor=(1, 0.3))
    ax.set(
        xlabel="drum surface speed V (km/h)",
        ylabel="rolling resistance $F_R$ (N)",
        title="(c) $F_R$ cold and hot against speed",
        ylim=(0, 1.25 * max(v["F_R_cold_N"])),
    )
    ax.grid(alpha=0.3)


def plot(out_dir, map_case, text):
    """self_heating.png from the CSVs in out_dir (only the columns of ``COLUMNS``)."""
    import matplotlib.pyplot as plt

    data = {name: read(Path(out_dir) / FILES[name]) for name in COLUMNS}
    plt.rcParams.update({"font.size": 9, "axes.titlesize": 9, "legend.fontsize": 8})
    fig = plt.figure(figsize=(10.0, 7.6))
    grid = fig.add_gridspec(2, 2, height_ratios=[0.75, 1])
    ax = [fig.add_subplot(grid[0, :]), fig.add_subplot(grid[1, 0]), fig.add_subplot(grid[1, 1])]
    _section_panel(fig, ax[0], data["section"], map_case)
    _warmup_panel(ax[1], data["warmup"], data["speed"], map_case)
    _speed_panel(ax[2], data["speed"])
    lines = textwrap.wrap(text[0].upper() + text[1:], 150)
    fig.text(0.01, 0.01, "\n".join(lines), fontsize=8)
    fig.tight_layout(rect=(0, 0.015 + 0.018 * len(lines), 1, 1))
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

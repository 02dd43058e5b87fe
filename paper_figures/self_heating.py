"""Self-heating (docs/model.md §10): the steady temperature of the section, the warm-up curves at
6, 8.5 and 11.5 kN (60 km/h), and F_R cold against hot over 30–70 km/h (the axes of the paper's
Fig. 4: with heating F_R is no longer speed-independent).

On the calibrated rubber of the other figures (ε0 = 0.0032, G* = 4.85 MPa) unless ``--scene`` is
given.  Writes self_heating.png, self_heating_warmup.csv and self_heating_speed.csv.

    python paper_figures/self_heating.py [--smoke] [--out DIR] [--scene FILE] [--minutes M]
"""

import argparse
import time
from pathlib import Path

try:
    from . import common
except ImportError:  # run as a script
    import common

from skroll.heating import steady_heating, warm_up  # noqa: E402
from skroll.output import atomic_write  # noqa: E402
from skroll.scene import as_scene  # noqa: E402

CALIBRATED = {"rubber.epsilon0": 0.0032, "rubber.viscous_shear_modulus": 4.85}
LOADS = [6000.0, 8500.0, 11500.0]
SPEEDS = [30.0, 40.0, 50.0, 60.0, 70.0]
SMOKE_LOADS, SMOKE_SPEEDS, SMOKE_MINUTES = [11500.0], [30.0, 70.0], 10.0


def main(smoke=False, out_dir=common.DEFAULT_OUT, scene=None, minutes=30.0, quiet=False):
    """Run the three panels; returns their data and the file paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    base = common.base_scene(scene, smoke)
    if scene is None:
        base = as_scene(base, CALIBRATED)
    loads, speeds = (SMOKE_LOADS, SMOKE_SPEEDS) if smoke else (LOADS, SPEEDS)
    minutes = SMOKE_MINUTES if smoke else minutes
    t0 = time.perf_counter()
    curves, steady = {}, None
    for load in loads:
        sc = as_scene(base, {"operation.load": load, "operation.speed_kmh": 60.0})
        h = warm_up(sc, minutes)
        curves[load] = h.curve
        if load == loads[-1]:
            steady = steady_heating(sc, disc=h.coupling.disc, cold=h.cold)
        if not quiet:
            print(f"warm-up {load:g} N: peak {h.thermal['peak_temperature_C']:.1f} degC after {minutes:g} min")
    speed_rows = []
    for speed in speeds:
        sc = as_scene(base, {"operation.load": loads[-1], "operation.speed_kmh": speed})
        h = steady_heating(sc)
        t = h.thermal
        speed_rows.append(
            (
                speed,
                t["rolling_resistance_cold_N"],
                t["rolling_resistance_hot_N"],
                t["peak_temperature_C"],
                t["mean_temperature_C"],
                t["coupling_iterations"],
            )
        )
        if not quiet:
            print(f"{speed:g} km/h: F_R cold {speed_rows[-1][1]:.4g} N, hot {speed_rows[-1][2]:.4g} N")
    warm_csv = common.write_table(
        out_dir / "self_heating_warmup.csv",
        ["load_N", "time_s", "peak_temperature_C", "mean_temperature_C", "F_R_N", "power_W", "rolling_solves"],
        [(load, *row) for load, curve in curves.items() for row in curve],
    )
    speed_csv = common.write_table(
        out_dir / "self_heating_speed.csv",
        ["speed_kmh", "F_R_cold_N", "F_R_hot_N", "peak_temperature_C", "mean_temperature_C", "coupling_iterations"],
        speed_rows,
    )

    import matplotlib.pyplot as plt
    import matplotlib.tri as mtri

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
    mesh = steady.coupling.section.mesh
    quads = mesh.t.T
    tri = mtri.Triangulation(
        mesh.p[1] * 1e3, mesh.p[0] * 1e3, [q for t in quads for q in ([t[0], t[1], t[2]], [t[0], t[2], t[3]])]
    )
    c = ax[0].tricontourf(tri, steady.T, levels=20, cmap="inferno")
    fig.colorbar(c, ax=ax[0], label="T (°C)")
    ax[0].set(xlabel="x3 (mm)", ylabel="r (mm)", title=f"steady temperature, {loads[-1] / 1e3:g} kN, 60 km/h")
    for load, curve in curves.items():
        t = [row[0] / 60 for row in curve]
        ax[1].plot(t, [row[1] for row in curve], label=f"{load / 1e3:g} kN peak")
        ax[1].plot(t, [row[2] for row in curve], "--", label=f"{load / 1e3:g} kN mean")
    ax[1].set(xlabel="time (min)", ylabel="T (°C)", title="warm-up at 60 km/h")
    ax[1].legend(fontsize=7)
    ax[2].plot([r[0] for r in speed_rows], [r[1] for r in speed_rows], "o-", label="cold (a_T = 1)")
    ax[2].plot([r[0] for r in speed_rows], [r[2] for r in speed_rows], "s-", label="hot (steady)")
    ax[2].set(xlabel="V (km/h)", ylabel="F_R (N)", title=f"F_R at {loads[-1] / 1e3:g} kN", ylim=(0, None))
    ax[2].legend()
    fig.tight_layout()
    png = atomic_write(out_dir / "self_heating.png", lambda tmp: fig.savefig(tmp, dpi=120))
    plt.close(fig)
    return {
        "curves": curves,
        "speed": speed_rows,
        "steady": steady.thermal,
        "files": [png, warm_csv, speed_csv],
        "seconds": time.perf_counter() - t0,
    }


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--smoke", action="store_true", help="coarse mesh, one load, two speeds, 10 minutes")
    p.add_argument("--out", default=str(common.DEFAULT_OUT))
    p.add_argument("--scene", default=None)
    p.add_argument("--minutes", type=float, default=30.0)
    a = p.parse_args()
    data = main(a.smoke, a.out, a.scene, a.minutes)
    print(f"written {', '.join(map(str, data['files']))} in {data['seconds']:.0f} s")

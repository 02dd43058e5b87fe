"""Figure 4: rolling resistance F_R against speed, 30–70 km/h, for several loads (1000 mm drum).

B/ω is held constant over speed, as in the paper (B ∝ ω): cold, F_R is speed-independent by
assumption, so each load is solved once, at the scene's speed, and its rows at the other speeds
follow from it (ω ∝ V, P = F_R·V: :func:`cold_rows`).  With self-heating
(``skroll.thermal.heating.steady_heating``, docs/model.md §10) the steady temperature of the section rises
with the speed and lowers the flow coefficient: the hot F_R at the largest load over the same
speeds.  The grey wedges are the paper's measured limit (a rise < 10 % from 30 to 70 km/h) drawn on
skroll's own 30 km/h value of each load: the paper gives no measured F_R to draw.  Every point is
marked by its solve's quality gate (``trusted`` column, open markers).  Writes fig4.png and fig4.csv.

    python paper_figures/fig4.py [--smoke] [--out DIR] [--scene FILE]
"""

import os
from pathlib import Path

try:
    from . import common
except ImportError:  # run as a script
    import common

from skroll.post import KMH  # noqa: E402
from skroll.scene import as_scene  # noqa: E402
from skroll.studies.processes import process_pool  # noqa: E402
from skroll.thermal.heating import steady_heating  # noqa: E402  (common put the repo on sys.path)

LOADS = [6000.0, 8000.0, 10000.0, 11500.0]
SPEEDS = [30.0, 40.0, 50.0, 60.0, 70.0]
SMOKE_LOADS = [6000.0, 11500.0]
SMOKE_SPEEDS = [30.0, 70.0]

CAPTION = (
    "Cold: B/ω is held constant (B ∝ ω), as in the paper: the flow law is then rate-independent in steady "
    "rolling, speed only scales ω and the dissipated power P = F_R·V, and the computed F_R is "
    "speed-independent by assumption, not by prediction. The measured rise (< 10 % from 30 to 70 km/h) is "
    "outside what this assumption can show. Hot: the steady self-heated state (default [thermal] section, "
    "WLF shift of B/ω), whose temperature grows with P. The grey wedges are the paper's limit (+10 % from 30 to "
    "70 km/h) drawn on skroll's own 30 km/h value of each load: the paper gives no measured F_R to compare with."
)
CSV_COLUMNS = [
    "state",
    "load_N",
    "speed_kmh",
    "F_R_N",
    "coefficient",
    "dissipated_power_W",
    "omega_rad_s",
    "energy_balance_error",
    "peak_temperature_C",
    "mean_temperature_C",
    "trusted",
    "untrusted_reasons",
]
#: the legend entry of the grey wedges: the paper's limit, drawn on skroll's values
BAND_LABEL = "paper's measured limit, rise < 10 % (30–70 km/h),\ndrawn on skroll's own 30 km/h value"
#: the CSV columns the plot draws (tests/test_paper_figures.py checks them)
PLOTTED = ["state", "load_N", "speed_kmh", "F_R_N", "peak_temperature_C"]


def hot_curve(base, load, speeds, quiet=True):
    """Steady self-heated F_R at one load over speeds: rows (speed, F_R hot, F_R cold, peak T, mean T, P, ...)."""
    rows, disc = [], None
    for speed in speeds:
        h = steady_heating(as_scene(base, {"operation.load": load, "operation.speed_kmh": speed}), disc=disc)
        disc = h.coupling.disc  # the same mesh at every speed
        t, r = h.thermal, h.result["rolling"]
        rows.append(
            {
                "speed_kmh": speed,
                "F_R_hot_N": t["rolling_resistance_hot_N"],
                "F_R_cold_N": t["rolling_resistance_cold_N"],
                "coefficient_hot": t["coefficient_hot"],
                "peak_temperature_C": t["peak_temperature_C"],
                "mean_temperature_C": t["mean_temperature_C"],
                "dissipated_power_W": float(r["dissipated_power_W"]),
                "omega_rad_s": float(r["omega_rad_s"]),
                "energy_balance_error": float(r["energy_balance_error"]),
                "coupling_iterations": t["coupling_iterations"],
                "trusted": common.quality(h.result.summary)[0],
                "untrusted_reasons": common.quality(h.result.summary)[1],
            }
        )
        if not quiet:
            print(f"fig4 hot {load:g} N, {speed:g} km/h: F_R {t['rolling_resistance_hot_N']:.1f} N")
    return rows


def cold_rows(solved, speeds, speed):
    """Rows (load, V, F_R, F_R/F1, P, ω, energy-balance error, trusted, reasons) at every speed V of speeds
    from the cold solves (sweep rows) at one speed per load (trusted, reasons: that solve's quality gate).

    Cold, the solve does not depend on the speed: B/ω is held fixed (B ∝ ω) and the steady problem is
    posed in the rotation angle, so u, e^v, F_R and the energy balance are those of any speed; the
    speed enters the post-processing only (skroll/post.py), as ω = V/travel ∝ V and P = F_R·V.
    ``tests/test_paper_figures.py`` checks this against solves at two speeds.
    """
    rows = []
    for r in solved:
        omega = r["summary"]["rolling"]["omega_rad_s"]
        trusted, reasons = common.quality(r["summary"])
        for v in speeds:
            power = r["F_R"] * (v * KMH) * 1e-3  # as skroll/post.py: F_R · V (N · mm/s · 1e-3 = W)
            rows.append((r["operation.load"], v, r["F_R"], r["coefficient"], power, omega * v / speed,
                         r["energy_balance_error"], trusted, reasons))  # fmt: skip
    return rows


def _hot_in_parallel(base, load, speeds, jobs, quiet):
    """hot_curve over the speeds; returns a callable that returns its rows.

    On make_all's pool (``common.EXECUTOR``) one task per speed, submitted at once so that they run
    beside the cold sweep; each speed's coupling starts from rest (hot_curve shares only the mesh
    between speeds), so the split changes no number.  Else ``jobs`` chunks of speeds, one worker
    process each, solved now.
    """
    if common.EXECUTOR is not None:
        futures = [common.EXECUTOR.submit(hot_curve, base, load, [v], quiet) for v in speeds]
        return lambda: [row for f in futures for row in f.result()]
    n = max(1, min(jobs or os.cpu_count() or 1, len(speeds)))
    size = -(-len(speeds) // n)
    chunks = [speeds[k : k + size] for k in range(0, len(speeds), size)]
    if len(chunks) == 1:
        rows = hot_curve(base, load, speeds, quiet)
        return lambda: rows
    with process_pool(len(chunks)) as pool:
        parts = list(pool.map(hot_curve, [base] * len(chunks), [load] * len(chunks), chunks, [quiet] * len(chunks)))
    return lambda: [row for part in parts for row in part]


def _write_csv(out_dir, rows, hot_rows, hot_load):
    nan = float("nan")
    hot_keys = ("F_R_hot_N", "coefficient_hot", "dissipated_power_W", "omega_rad_s", "energy_balance_error",
                "peak_temperature_C", "mean_temperature_C", "trusted", "untrusted_reasons")  # fmt: skip
    return common.write_table(
        out_dir / "fig4.csv",
        CSV_COLUMNS,
        [("cold", *r[:7], nan, nan, *r[7:]) for r in rows]
        + [("hot", hot_load, h["speed_kmh"], *(h[k] for k in hot_keys)) for h in hot_rows],
    )


def _plot(base, series, hot_rows, hot_load, rise, speeds, out_dir):
    """fig4.png: cold F_R per load over speed, the wedges of the paper's limit on skroll's values, hot F_R."""
    import textwrap

    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 5.8))
    bad = False
    for k, (load, pts) in enumerate(sorted(series.items())):
        pts.sort()
        bad |= common.plot_marked(ax, [p[0] for p in pts], [p[1] for p in pts], [p[2] for p in pts], "o-",
                                  f"C{k}", label=f"cold, F1 = {load / 1000:g} kN")  # fmt: skip
        # the paper's measured limit of speed dependence, drawn on skroll's own 30 km/h value: +10 %
        f30 = pts[0][1]
        ax.fill_between([pts[0][0], pts[-1][0]], [f30, f30], [f30, f30 * 1.10], color="0.5", alpha=0.2, lw=0)
    if hot_rows:
        k = sorted(series).index(hot_load)
        v = [h["speed_kmh"] for h in hot_rows]
        bad |= common.plot_marked(ax, v, [h["F_R_hot_N"] for h in hot_rows], [h["trusted"] for h in hot_rows], "D--",
                                  f"C{k}", label=f"hot (self-heated, steady), F1 = {hot_load / 1000:g} kN")  # fmt: skip
        for h in hot_rows:
            ax.annotate(f"{h['peak_temperature_C']:.0f} °C", (h["speed_kmh"], h["F_R_hot_N"]),
                        textcoords="offset points", xytext=(0, -13), ha="center", fontsize=8)  # fmt: skip
    ax.set_xlabel("drum surface speed V (km/h)")
    ax.set_ylabel("rolling resistance $F_R$ (N)")
    ax.set_xlim(min(speeds) - 3, max(speeds) + 3)
    ax.set_ylim(bottom=0)
    ax.set_title(
        f"Fig. 4: $F_R$ against speed, drum $R_d$ = {common.fmt_radius(base['drum']['radius'])}; "
        f"largest cold rise {100 * max(rise.values()):.2f} %",
        fontsize=9,
    )
    ax.fill_between([], [], [], color="0.5", alpha=0.2, lw=0, label=BAND_LABEL)
    if hot_rows:
        ax.plot([], [], " ", label="numbers: peak temperature of the section (°C)")
    common.legend_untrusted(ax, bad)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax.grid(alpha=0.3)
    text = CAPTION + f" Mesh {common.mesh_label(base)}; {common.rubber_label(base)}."
    fig.text(0.01, 0.01, "\n".join(textwrap.wrap(text, 150)), fontsize=8)
    fig.tight_layout(rect=(0, 0.13, 1, 1))
    png = out_dir / "fig4.png"
    fig.savefig(png, dpi=130)
    plt.close(fig)
    return png


def main(smoke=False, out_dir=common.DEFAULT_OUT, scene=None, jobs=None, quiet=False, hot=True):
    """Run fig4; returns {"rows": [...], "speed_rise": {load: (max−min)/min}, "hot": [...], ...} and the paths.

    hot : also the self-heated F_R at the largest load over the speeds.
    """
    out_dir = Path(out_dir)
    base = common.base_scene(scene, smoke)
    loads, speeds = (SMOKE_LOADS, SMOKE_SPEEDS) if smoke else (LOADS, SPEEDS)
    hot_rows = _hot_in_parallel(base, max(loads), speeds, jobs, quiet) if hot else list
    ok, failed = common.sweep(base, {"operation.load": loads}, out_dir, "fig4", jobs=jobs, quiet=quiet)
    rows = cold_rows(ok, speeds, base["operation"]["speed_kmh"])
    with common.waiting():
        hot_rows = hot_rows()
    csv_path = _write_csv(out_dir, rows, hot_rows, max(loads))
    series = {}
    for load, speed, fr, *rest in rows:
        series.setdefault(load, []).append((speed, fr, rest[4]))
    rise = {
        load: (max(p[1] for p in pts) - min(p[1] for p in pts)) / min(p[1] for p in pts) for load, pts in series.items()
    }
    png = _plot(base, series, hot_rows, max(loads), rise, speeds, out_dir)
    names = ["load_N", "speed_kmh", "F_R", "coefficient", "power_W", "omega", "ebe", "trusted"]
    return {
        "png": str(png),
        "csv": str(csv_path),
        "mesh": common.mesh_label(base),
        "scene": base,
        "rows": [dict(zip(names, r)) for r in rows],
        "failed": [r["point"] for r in failed],
        "plotted": PLOTTED,
        "hot": hot_rows,
        "hot_load_N": max(loads),
        "speed_rise": rise,
        "caption": CAPTION,
        "wall_time_s": common.wall_time(ok),
    }


def cli(argv=None):
    return common.cli(main, "fig4", __doc__, argv)


if __name__ == "__main__":
    raise SystemExit(cli())

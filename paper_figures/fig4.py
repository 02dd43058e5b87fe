"""Figure 4: rolling resistance F_R against speed, 30–70 km/h, for several loads (1000 mm drum).

B/ω is held constant over speed, as in the paper (B ∝ ω).  Writes fig4.png and fig4.csv.

    python paper_figures/fig4.py [--smoke] [--out DIR] [--scene FILE]
"""

from pathlib import Path

try:
    from . import common
except ImportError:  # run as a script
    import common

LOADS = [6000.0, 8000.0, 10000.0, 11500.0]
SPEEDS = [30.0, 40.0, 50.0, 60.0, 70.0]
SMOKE_LOADS = [6000.0, 11500.0]
SMOKE_SPEEDS = [30.0, 70.0]

CAPTION = (
    "B/ω is held constant (B ∝ ω), as in the paper: the flow law is then rate-independent in steady "
    "rolling, speed only scales ω and the dissipated power P = F_R·V, and the computed F_R is "
    "speed-independent by construction. The measured rise (< 10 % from 30 to 70 km/h) is outside "
    "what this assumption can show."
)


def main(smoke=False, out_dir=common.DEFAULT_OUT, scene=None, jobs=None, quiet=False):
    """Run fig4; returns {"rows": [...], "speed_rise": {load: (max−min)/min}, ...} and the file paths."""
    out_dir = Path(out_dir)
    base = common.base_scene(scene, smoke)
    loads, speeds = (SMOKE_LOADS, SMOKE_SPEEDS) if smoke else (LOADS, SPEEDS)
    ok, failed = common.sweep(
        base, {"operation.load": loads, "operation.speed_kmh": speeds}, out_dir, "fig4", jobs=jobs, quiet=quiet
    )
    rows = [
        (
            r["operation.load"],
            r["operation.speed_kmh"],
            r["F_R"],
            r["coefficient"],
            r["summary"]["rolling"]["dissipated_power_W"],
            r["summary"]["rolling"]["omega_rad_s"],
            r["energy_balance_error"],
        )
        for r in ok
    ]
    csv_path = common.write_table(
        out_dir / "fig4.csv",
        ["load_N", "speed_kmh", "F_R_N", "coefficient", "dissipated_power_W", "omega_rad_s", "energy_balance_error"],
        rows,
    )
    series = {}
    for load, speed, fr, *_ in rows:
        series.setdefault(load, []).append((speed, fr))
    rise = {
        load: (max(f for _, f in pts) - min(f for _, f in pts)) / min(f for _, f in pts) for load, pts in series.items()
    }

    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    for k, (load, pts) in enumerate(sorted(series.items())):
        pts.sort()
        ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", color=f"C{k}", label=f"F1 = {load / 1000:g} kN")
        # the paper's measured band of speed dependence: within +10 % of the 30 km/h value
        f30 = pts[0][1]
        ax.fill_between([pts[0][0], pts[-1][0]], [f30, f30], [f30, f30 * 1.10], color=f"C{k}", alpha=0.08, lw=0)
    ax.set_xlabel("drum surface speed V (km/h)")
    ax.set_ylabel("rolling resistance $F_R$ (N)")
    ax.set_xlim(min(speeds) - 3, max(speeds) + 3)
    ax.set_ylim(bottom=0)
    ax.set_title(
        f"Fig. 4: $F_R$ against speed, drum $R_d$ = {common.fmt_radius(base['drum']['radius'])}; "
        f"largest computed rise {100 * max(rise.values()):.2g} %",
        fontsize=9,
    )
    ax.plot([], [], color="gray", alpha=0.3, lw=8, label="paper: measured rise < 10 % (band above 30 km/h value)")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)
    import textwrap

    fig.text(0.01, 0.01, "\n".join(textwrap.wrap(CAPTION + f" Mesh {common.mesh_label(base)}.", 130)), fontsize=6.5)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    png = out_dir / "fig4.png"
    fig.savefig(png, dpi=130)
    plt.close(fig)
    return {
        "png": str(png),
        "csv": str(csv_path),
        "mesh": common.mesh_label(base),
        "scene": base,
        "rows": [dict(zip(["load_N", "speed_kmh", "F_R", "coefficient", "power_W", "omega", "ebe"], r)) for r in rows],
        "failed": [r["point"] for r in failed],
        "speed_rise": rise,
        "caption": CAPTION,
        "wall_time_s": common.wall_time(ok),
    }


def cli(argv=None):
    return common.cli(main, "fig4", __doc__, argv)


if __name__ == "__main__":
    raise SystemExit(cli())

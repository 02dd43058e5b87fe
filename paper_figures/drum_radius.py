"""Drum radius: rolling resistance F_R against the drum radius Rd (400–5000 mm and ∞) at a fixed load.

Beside it the ratio F_R∞/F_R(Rd) with the ISO 28580 / SAE J1269 (Clark) drum correction
√(Rd/(Rd + R0)) and the paper's F_R∞/F_R ≈ 0.75 at Rd = 1000 mm.  Every point is marked by its
solve's quality gate (``trusted`` column, open markers; a ratio is trusted when both of its solves
are).  Writes drum_radius.png and drum_radius.csv.

    python paper_figures/drum_radius.py [--smoke] [--out DIR] [--scene FILE]
"""

import math
from pathlib import Path

import numpy as np

try:
    from . import common
except ImportError:  # run as a script
    import common

LOAD = 11500.0
#: the CSV columns the plot draws (tests/test_paper_figures.py checks them)
PLOTTED = ["drum_radius_mm", "F_R_N", "flat_over_drum", "clark_ratio"]
RADII = [400.0, 600.0, 1000.0, 1500.0, 2500.0, 5000.0, math.inf]
SMOKE_RADII = [400.0, 1000.0, 2500.0, math.inf]


def _rows(ok, radii, R0):
    by = {r["drum.radius"]: r for r in ok}
    flat = by.get(math.inf)
    rows = []
    for rd in radii:
        r = by.get(rd)
        if r is None:
            continue
        ratio = flat["F_R"] / r["F_R"] if flat else math.nan
        trusted, reasons = common.quality(r["summary"])
        rows.append(
            {
                "drum_radius_mm": rd,
                "F_R_N": r["F_R"],
                "coefficient": r["coefficient"],
                "flat_over_drum": ratio,
                "clark_ratio": common.clark_ratio(rd, R0),
                "approach_mm": r["approach_mm"],
                "contact_length_mm": r["summary"]["contact"]["length_mm"],
                "energy_balance_error": r["energy_balance_error"],
                "trusted": trusted,
                "ratio_trusted": trusted * (common.quality(flat["summary"])[0] if flat else 0),
                "untrusted_reasons": reasons,
            }
        )
    return rows, flat


def _force_panel(a1, finite, flat, R0):
    rd = np.array([r["drum_radius_mm"] for r in finite])
    bad = common.plot_marked(a1, rd, [r["F_R_N"] for r in finite], [r["trusted"] for r in finite], "o-", "C0",
                             label="skroll, drum")  # fmt: skip
    if flat:
        note = "" if common.quality(flat["summary"])[0] else " (NOT trusted)"
        a1.axhline(flat["F_R"], color="C2", ls="--", label=f"skroll, flat road (Rd = ∞): {flat['F_R']:.1f} N{note}")
        grid = np.geomspace(rd.min() * 0.9, rd.max() * 1.1, 100)
        a1.plot(grid, flat["F_R"] / np.sqrt(grid / (grid + R0)), ":", color="C3",
                label="flat-road value / Clark √(Rd/(Rd+R0))")  # fmt: skip
    a1.set_xscale("log")
    a1.set_xlabel("drum radius $R_d$ (mm)")
    a1.set_ylabel("rolling resistance $F_R$ (N)")
    a1.set_title(f"$F_R$ against drum radius, $F_1$ = {LOAD / 1000:g} kN", fontsize=9)
    common.legend_untrusted(a1, bad)
    a1.legend(fontsize=8)
    return bad


def _ratio_panel(a2, finite, ratio_1000, R0):
    rd = np.array([r["drum_radius_mm"] for r in finite])
    grid = np.geomspace(rd.min() * 0.9, rd.max() * 1.1, 100)
    bad = common.plot_marked(a2, rd, [r["flat_over_drum"] for r in finite], [r["ratio_trusted"] for r in finite],
                             "o-", "C0", label="skroll $F_R∞/F_R$")  # fmt: skip
    a2.plot(grid, np.sqrt(grid / (grid + R0)), ":", color="C3", label="ISO 28580 / SAE (Clark) √(Rd/(Rd+R0))")
    a2.plot([1000.0], [common.PAPER["flat_over_drum"]], "*", ms=14, color="C1", label="paper: 0.75 at Rd = 1000 mm")
    a2.annotate(f"skroll {ratio_1000:.3f}\nClark {common.clark_ratio(1000.0, R0):.3f}", (1000.0, ratio_1000),
                textcoords="offset points", xytext=(10, -25), fontsize=8)  # fmt: skip
    a2.axhline(1.0, color="k", lw=0.5)
    a2.set_xscale("log")
    a2.set_xlabel("drum radius $R_d$ (mm)")
    a2.set_ylabel("flat-road ratio $F_R∞ / F_R(R_d)$ (1)")
    a2.set_title("drum-to-road correction", fontsize=9)
    common.legend_untrusted(a2, bad)
    a2.legend(fontsize=8, loc="lower right")


def _plot(base, rows, flat, ratio_1000, out_dir):
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    R0 = base["tire"]["outer_radius"]
    finite = [r for r in rows if math.isfinite(r["drum_radius_mm"])]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.8))
    _force_panel(a1, finite, flat, R0)
    _ratio_panel(a2, finite, ratio_1000, R0)
    for a in (a1, a2):
        a.set_xticks([400, 600, 1000, 2000, 5000])
        a.xaxis.set_major_formatter(ScalarFormatter())
        a.xaxis.set_minor_formatter(NullFormatter())
        a.grid(alpha=0.3, which="both")
    fig.text(
        0.01,
        0.01,
        f"R0 = {R0:g} mm, {base['operation']['speed_kmh']:g} km/h, mesh {common.mesh_label(base)}\n"
        + common.rubber_label(base),
        fontsize=7,
    )
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    png = out_dir / "drum_radius.png"
    fig.savefig(png, dpi=130)
    plt.close(fig)
    return png


def main(smoke=False, out_dir=common.DEFAULT_OUT, scene=None, jobs=None, quiet=False):
    """Run the drum-radius series; returns rows (Rd, F_R, F_R∞/F_R, Clark), the 1000 mm ratio and paths."""
    out_dir = Path(out_dir)
    base = common.base_scene(scene, smoke)
    radii = SMOKE_RADII if smoke else RADII
    ok, failed = common.sweep(
        base, {"operation.load": [LOAD], "drum.radius": radii}, out_dir, "drum_radius", jobs=jobs, quiet=quiet
    )
    R0 = base["tire"]["outer_radius"]
    rows, flat = _rows(ok, radii, R0)
    header = list(rows[0]) if rows else ["drum_radius_mm"]
    csv_path = common.write_table(out_dir / "drum_radius.csv", header, [[r[k] for k in header] for r in rows])
    ratio_1000 = next((r["flat_over_drum"] for r in rows if r["drum_radius_mm"] == 1000.0), math.nan)
    png = _plot(base, rows, flat, ratio_1000, out_dir)
    return {
        "png": str(png),
        "csv": str(csv_path),
        "mesh": common.mesh_label(base),
        "scene": base,
        "plotted": PLOTTED,
        "rows": rows,
        "flat_over_drum_1000": ratio_1000,
        "clark_1000": common.clark_ratio(1000.0, R0),
        "failed": [r["point"] for r in failed],
        "wall_time_s": common.wall_time(ok),
    }


def cli(argv=None):
    return common.cli(main, "drum_radius", __doc__, argv)


if __name__ == "__main__":
    raise SystemExit(cli())

"""Figure 5: rolling resistance F_R against the load F1, on the 1000 mm drum and on a flat road.

The paper's measured coefficient band F_R/F1 = 0.017–0.019 and its computed band 0.015–0.018 are
drawn in, and the flat-road band the paper's ratio implies, 0.75 × the computed band; the flat-road
ratio F_R∞/F_R is printed (paper ≈ 0.75, Clark's √(Rd/(Rd+R0)) ≈ 0.87).  With ``reference`` (the
paper's G* with the ε0 fitted to the paper's computed band) and ``shipped`` (the paper's G* with
skroll's default ε0 = 0.01) their curves are drawn beside those of the scene.  Per set the log–log
slope d ln F_R / d ln F1 is fitted (1: F_R/F1 constant; R² of a straight line does not test that).
Every point is marked by its solves' quality gate (``trusted`` columns, open markers).  Writes
fig5.png and fig5.csv.

    python paper_figures/fig5.py [--smoke] [--out DIR] [--scene FILE]
"""

import math
from pathlib import Path

import numpy as np

try:
    from . import common
except ImportError:  # run as a script
    import common

LOADS = [5000.0, 6000.0, 7000.0, 8000.0, 9000.0, 10000.0, 11500.0]
SMOKE_LOADS = [6000.0, 8500.0, 11500.0]
DRUM = 1000.0


#: the CSV columns the plot draws (tests/test_paper_figures.py checks them)
PLOTTED = ["parameters", "load_N", "F_R_drum_N", "F_R_flat_N", "flat_over_drum"]


RUBBER = ("epsilon0", "viscous_shear_modulus")


def _series(base, rubbers, loads, out_dir, jobs, quiet):
    """Per rubber (name → scene dict) and load: F_R on the drum, on the road, the ratio, the coefficients.

    One sweep over every rubber, load and radius (so that all run in parallel); returns
    ({name: rows}, {name: failed points}, {name: summed solve time (s)}).
    """
    rub = {name: {f"rubber.{k}": sc["rubber"][k] for k in RUBBER} for name, sc in rubbers.items()}
    points = [
        {**r, "operation.load": load, "drum.radius": rd}
        for r in rub.values()
        for load in loads
        for rd in (DRUM, math.inf)
    ]
    points = [p for k, p in enumerate(points) if p not in points[:k]]  # two sets may be one rubber (smoke)
    ok, failed = common.sweep(base, points, out_dir, "fig5", jobs=jobs, quiet=quiet)
    rows, lost, wall = {}, {}, {}
    for name, r_ in rub.items():
        mine = [r for r in ok if all(r[k] == v for k, v in r_.items())]
        lost[name] = [r for r in failed if all(r[k] == v for k, v in r_.items())]
        wall[name] = common.wall_time(mine)
        by = {(r["operation.load"], r["drum.radius"]): r for r in mine}
        rows[name] = []
        for load in loads:
            d, f = by.get((load, DRUM)), by.get((load, math.inf))
            if d is None or f is None:
                continue
            rows[name].append(
                {
                    "load_N": load,
                    "F_R_drum_N": d["F_R"],
                    "F_R_flat_N": f["F_R"],
                    "coefficient_drum": d["coefficient"],
                    "coefficient_flat": f["coefficient"],
                    "flat_over_drum": f["F_R"] / d["F_R"],
                    "approach_drum_mm": d["approach_mm"],
                    "approach_flat_mm": f["approach_mm"],
                    "energy_balance_error_drum": d["energy_balance_error"],
                    "energy_balance_error_flat": f["energy_balance_error"],
                    "trusted": common.quality(d["summary"])[0] * common.quality(f["summary"])[0],
                    "trusted_drum": common.quality(d["summary"])[0],
                    "trusted_flat": common.quality(f["summary"])[0],
                    "untrusted_reasons": "; ".join(
                        f"{where}: {common.quality(r['summary'])[1]}"
                        for where, r in (("drum", d), ("flat", f))
                        if not common.quality(r["summary"])[0]
                    ),
                }
            )
    return rows, lost, wall


def _fits(rows):
    F1 = np.array([r["load_N"] for r in rows])
    fits = {}
    for key in ("F_R_drum_N", "F_R_flat_N"):
        y = np.array([r[key] for r in rows])
        if len(rows) >= 2:
            slope, intercept = np.polyfit(F1, y, 1)
            pred = slope * F1 + intercept
            ss = float(((y - y.mean()) ** 2).sum())
            r2 = 1.0 - float(((y - pred) ** 2).sum()) / ss if ss > 0 else 1.0
            loglog = float(np.polyfit(np.log(F1), np.log(y), 1)[0])
            fits[key] = {"slope": float(slope), "intercept_N": float(intercept), "r2": r2, "loglog_slope": loglog}
    return fits


#: per parameter set: (CSV name, legend name, line style, markers drum and road); filled markers, open
#: ones are reserved for solves that failed the quality gate
SETS = {
    "scene": ("calibrated", "calibrated", "-", "os"),
    "reference": ("computed_band_fit", "paper's G*, ε0 fitted to the computed band", ":", "^v"),
    "shipped": ("shipped", "shipped ε0 = 0.01, paper's G*", "-.", "Dd"),
}


def _write_csv(out_dir, all_rows, named):
    rows = all_rows["scene"]
    header = list(rows[0]) if rows else ["load_N"]
    table = []
    for key, set_rows in all_rows.items():
        name = SETS[key][0] if named else "scene"
        table += [[name, *[r[k] for k in header]] for r in set_rows]
    return common.write_table(out_dir / "fig5.csv", ["parameters", *header], table)


def _bands(ax, xs):
    """The paper's bands: measured, computed on the drum, the flat road they imply."""
    kn = xs / 1000.0  # the axis in kN, as the paper's
    lo, hi = common.PAPER["measured_band"]
    ax.fill_between(kn, lo * xs, hi * xs, color="C1", alpha=0.18, lw=0, label=f"paper, measured $F_R/F_1$ = {lo}–{hi}")
    lo, hi = common.PAPER["computed_band"]
    ax.fill_between(
        kn, lo * xs, hi * xs, facecolor="none", edgecolor="C7", hatch="///", lw=0.0,
        label=f"paper, computed on the drum $F_R/F_1$ = {lo}–{hi}",
    )  # fmt: skip
    q = common.PAPER["flat_over_drum"]
    ax.fill_between(
        kn, q * lo * xs, q * hi * xs, facecolor="none", edgecolor="C2", hatch="\\\\", lw=0.0,
        label=f"paper, flat road implied: {q} × computed = {q * lo:.4f}–{q * hi:.4f}",
    )  # fmt: skip


def _curves(ax, all_rows, fits, named):
    """F_R on the drum and the road per parameter set, open markers at untrusted solves; returns any untrusted."""
    bad = False
    for key, rows in all_rows.items():
        _, name, ls, markers = SETS[key]
        name = name if named else "skroll"
        F1k = np.array([r["load_N"] for r in rows]) / 1000.0
        slope = fits[key].get("F_R_drum_N", {}).get("loglog_slope", math.nan)
        for column, trusted, marker, color, where in (
            ("F_R_drum_N", "trusted_drum", markers[0], "C0" if key != "shipped" else "C4", f"drum $R_d$ = {DRUM:g} mm"),
            ("F_R_flat_N", "trusted_flat", markers[1], "C2" if key != "shipped" else "C6", "flat road $R_d$ = ∞"),
        ):
            label = f"{name}, {where}" + (f" (log–log slope {slope:.2f})" if column == "F_R_drum_N" else "")
            bad |= common.plot_marked(ax, F1k, [r[column] for r in rows], [r[trusted] for r in rows], marker + ls,
                                      color, label=label)  # fmt: skip
    return bad


def _plot(base, all_rows, fits, loads, ratio_at_max, clark, out_dir, rubbers):
    import matplotlib.pyplot as plt

    rows, named = all_rows["scene"], len(rubbers) > 1
    fig, ax = plt.subplots(figsize=(9, 6.3))
    _bands(ax, np.linspace(0.0, max(loads) * 1.05, 50))
    bad = _curves(ax, all_rows, fits, named)
    ax.set_xlabel("load $F_1$ (kN)")
    ax.set_ylabel("rolling resistance $F_R$ (N)")
    ax.set_xlim(0.9 * min(loads) / 1000 - 0.5, max(loads) * 1.05 / 1000)
    top = max(r["F_R_drum_N"] for rs in all_rows.values() for r in rs) if rows else 0.0
    ax.set_ylim(0, max(0.0195 * max(loads), top) * 1.05)
    ax.set_title(
        f"Fig. 5: $F_R$ against $F_1$; $F_R∞/F_R$ at {rows[-1]['load_N'] / 1000:g} kN = {ratio_at_max:.3f} "
        f"(paper 0.75, Clark √(Rd/(Rd+R0)) = {clark:.3f})"
        if rows
        else "Fig. 5",
        fontsize=9,
    )
    for r in rows:
        ax.annotate(f"{r['flat_over_drum']:.2f}", (r["load_N"] / 1000.0, r["F_R_flat_N"]), textcoords="offset points",
                    xytext=(7, -3), ha="left", fontsize=7, color="C2")  # fmt: skip
    common.legend_untrusted(ax, bad)
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)
    name = SETS["scene"][1] if named else None
    lines = [
        f"numbers beside the {name or 'skroll'} flat-road points: F_R∞/F_R at that load; "
        f"mesh {common.mesh_label(base)}",
        *(common.rubber_label(sc, SETS[key][1] if named else None) for key, sc in rubbers.items()),
    ]
    fig.text(0.01, 0.01, "\n".join(lines), fontsize=8)
    fig.tight_layout(rect=(0, 0.03 + 0.018 * len(lines), 1, 1))
    png = out_dir / "fig5.png"
    fig.savefig(png, dpi=130)
    plt.close(fig)
    return png


def _set_result(rows, failed, rubber, thickness):
    return {
        "rows": rows,
        "fits": _fits(rows),
        "rubber": rubber,
        "failed": [r["point"] for r in failed],
        "max_compression_fraction": max((r["approach_drum_mm"] for r in rows), default=math.nan) / thickness,
    }


def main(smoke=False, out_dir=common.DEFAULT_OUT, scene=None, jobs=None, quiet=False, reference=None, shipped=None):
    """Run fig5; returns the table rows (per load: F_R on the drum, on the road, the ratio), fits and paths.

    reference : a second scene (dict, TOML path), the computed-band fit, differing from the scene in ε0 and G*
        only, solved at the same loads (``reference`` in the returned dict: its rows and fits).
    shipped : a third such scene, the shipped defaults (``shipped`` in the returned dict).
    """
    out_dir = Path(out_dir)
    base = common.base_scene(scene, smoke)
    loads = SMOKE_LOADS if smoke else LOADS
    rubbers = {"scene": base}
    for key, sc in (("reference", reference), ("shipped", shipped)):
        if sc is not None:
            rubbers[key] = common.base_scene(sc, smoke)
    all_rows, all_failed, walls = _series(base, rubbers, loads, out_dir, jobs, quiet)
    rows, failed = all_rows["scene"], all_failed["scene"]
    named = len(rubbers) > 1
    csv_path = _write_csv(out_dir, all_rows, named)
    fits = {key: _fits(r) for key, r in all_rows.items()}
    R0 = base["tire"]["outer_radius"]
    clark = common.clark_ratio(DRUM, R0)
    ratio_at_max = rows[-1]["flat_over_drum"] if rows else math.nan
    png = _plot(base, all_rows, fits, loads, ratio_at_max, clark, out_dir, rubbers)
    thickness = R0 - base["tire"]["inner_radius"]
    out = {
        "png": str(png),
        "csv": str(csv_path),
        "mesh": common.mesh_label(base),
        "scene": base,
        "plotted": PLOTTED,
        "rows": rows,
        "fits": fits["scene"],
        "clark_ratio": clark,
        "flat_over_drum_at_max_load": ratio_at_max,
        "failed": [r["point"] for r in failed],
        "wall_time_s": sum(walls.values()),
        "max_compression_fraction": max((r["approach_drum_mm"] for r in rows), default=math.nan) / thickness,
    }
    for key in ("reference", "shipped"):
        out[key] = (
            None
            if key not in rubbers
            else _set_result(all_rows[key], all_failed[key], rubbers[key]["rubber"], thickness)
        )
    return out


def cli(argv=None):
    return common.cli(main, "fig5", __doc__, argv)


if __name__ == "__main__":
    raise SystemExit(cli())

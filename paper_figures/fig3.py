"""Figure 3: contact stresses along the central circumferential section (x3 = 0).

Rolling at 60 km/h under 11.5 kN on the 1000 mm drum: normal pressure p_n(x2) and
circumferential adhesion stress p_t2(x2); and the static footprint pressure of the immovable
tire pressed on a flat plate by the same force.  Writes fig3.png and fig3.csv.

    python paper_figures/fig3.py [--smoke] [--out DIR] [--scene FILE]
"""

import math
from pathlib import Path

import numpy as np

try:
    from . import common
except ImportError:  # run as a script
    import common

LOAD = 11500.0
SPEED = 60.0


def _profile(summary):
    p = summary["profile"]
    x = np.asarray(p["x2_mm"], float)
    pn = np.asarray(p["pressure_MPa"], float)
    pt = np.asarray(p["shear_MPa"], float) if "shear_MPa" in p else np.zeros_like(x)
    return x, pn, pt


def _measures(summary):
    """Patch measures of one profile: peak, centroid, ∫p dx2 × width against the load."""
    x, pn, pt = _profile(summary)
    c = summary["contact"]
    line_force = float(np.trapezoid(pn, x))  # N/mm
    centroid = float(np.trapezoid(pn * x, x) / line_force) if line_force > 0 else math.nan
    inside = pn > 0
    xs = x[inside]
    out = {
        "load_N": summary["load_N"],
        "approach_mm": summary["approach_mm"],
        "peak_pressure_MPa": c["peak_pressure_MPa"],
        "peak_pressure_x2_mm": c["peak_pressure_x2_mm"],
        "profile_peak_x2_mm": float(x[np.argmax(pn)]),
        "pressure_centroid_x2_mm": centroid,
        "contact_length_mm": c["length_mm"],
        "contact_width_mm": c["width_mm"],
        "x2_start_mm": c["x2_start_mm"],
        "x2_end_mm": c["x2_end_mm"],
        "profile_load_estimate_N": line_force * c["width_mm"],
    }
    if xs.size:
        # adhesion against pressure in the inlet and outlet quarters of the patch
        lo, hi = c["x2_start_mm"], c["x2_end_mm"]
        quarter = 0.25 * (hi - lo)
        for zone, mask in (("inlet", inside & (x <= lo + quarter)), ("outlet", inside & (x >= hi - quarter))):
            if mask.any():
                out[f"{zone}_max_shear_MPa"] = float(np.abs(pt[mask]).max())
                out[f"{zone}_max_pressure_MPa"] = float(pn[mask].max())
    return out


def main(smoke=False, out_dir=common.DEFAULT_OUT, scene=None, jobs=None, quiet=False):
    """Run fig3; returns a dict with the profiles, the patch measures and the file paths."""
    out_dir = Path(out_dir)
    base = common.base_scene(scene, smoke)
    point = {"operation.load": LOAD, "operation.speed_kmh": SPEED}
    rolling, failed_r = common.sweep(
        base, [{**point, "drum.radius": base["drum"]["radius"]}], out_dir, "fig3_rolling", jobs=1, quiet=quiet
    )
    static, failed_s = common.sweep(
        base, [{**point, "drum.radius": math.inf}], out_dir, "fig3_static", jobs=1, mode="static", quiet=quiet
    )
    if failed_r or failed_s:
        raise RuntimeError("fig3: " + "; ".join(r["error"] for r in failed_r + failed_s))
    roll, stat = rolling[0]["summary"], static[0]["summary"]
    xr, pr, tr = _profile(roll)
    xs, ps, _ = _profile(stat)
    rows = [("rolling", a, b, c) for a, b, c in zip(xr, pr, tr)] + [("static_flat", a, b, 0.0) for a, b in zip(xs, ps)]
    csv_path = common.write_table(out_dir / "fig3.csv", ["case", "x2_mm", "pressure_MPa", "shear_MPa"], rows)

    import matplotlib.pyplot as plt

    rd = base["drum"]["radius"]
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    ax.plot(xr, pr, "o-", color="C0", label=f"rolling, pressure $p_n$ (drum $R_d$ = {common.fmt_radius(rd)})")
    ax.plot(xr, tr, "s-", color="C3", label="rolling, circumferential adhesion stress $p_{t2}$")
    ax.plot(xs, ps, "^--", color="C2", label="immovable tire on a flat plate, pressure $p_n$")
    mr, ms = _measures(roll), _measures(stat)
    ax.axvline(mr["peak_pressure_x2_mm"], color="C0", lw=0.8, ls=":")
    ax.axvline(ms["peak_pressure_x2_mm"], color="C2", lw=0.8, ls=":")
    ax.axhline(0.0, color="k", lw=0.5)
    lo = min(mr["x2_start_mm"], ms["x2_start_mm"])
    hi = max(mr["x2_end_mm"], ms["x2_end_mm"])
    if math.isfinite(lo) and math.isfinite(hi):
        pad = 0.35 * (hi - lo)
        ax.set_xlim(lo - pad, hi + pad)
    ax.annotate("inlet", xy=(0.02, 0.04), xycoords="axes fraction")
    ax.annotate("outlet", xy=(0.98, 0.04), xycoords="axes fraction", ha="right")
    ax.set_xlabel("circumferential coordinate $x_2$ (mm)   (material enters at $x_2 < 0$)")
    ax.set_ylabel("contact stress (MPa)")
    ax.set_title(
        f"Fig. 3: central section, {LOAD / 1000:g} kN, {SPEED:g} km/h "
        f"(peak: rolling x2 = {mr['peak_pressure_x2_mm']:.1f} mm, static {ms['peak_pressure_x2_mm']:.1f} mm)",
        fontsize=9,
    )
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    fig.text(0.01, 0.005, f"mesh {common.mesh_label(base)}; paper: the rolling peak moves toward the inlet", fontsize=7)
    fig.tight_layout(rect=(0, 0.02, 1, 1))
    png = out_dir / "fig3.png"
    fig.savefig(png, dpi=130)
    plt.close(fig)
    return {
        "png": str(png),
        "csv": str(csv_path),
        "mesh": common.mesh_label(base),
        "scene": base,
        "load_N": LOAD,
        "speed_kmh": SPEED,
        "rolling": {
            "x2_mm": xr,
            "pressure_MPa": pr,
            "shear_MPa": tr,
            **mr,
            "F_R": roll["rolling"]["rolling_resistance_N"],
            "energy_balance_error": roll["rolling"]["energy_balance_error"],
            "wall_time_s": roll["solver"]["wall_time_s"],
        },
        "static": {"x2_mm": xs, "pressure_MPa": ps, **ms, "wall_time_s": stat["solver"]["wall_time_s"]},
    }


def cli(argv=None):
    return common.cli(main, "fig3", __doc__, argv)


if __name__ == "__main__":
    raise SystemExit(cli())

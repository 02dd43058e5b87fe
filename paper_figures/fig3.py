"""Figure 3: contact stresses along the central circumferential section (x3 = 0).

Rolling at 60 km/h under 11.5 kN on the 1000 mm drum: normal pressure p_n(x2) (curve 1) and
circumferential adhesion stress p_t2(x2) (curve 2); the immovable tire pressed by the same force on
a flat plate (curve 3), numbered as in the paper, whose curve 4 is the pressure-mat measurement
(no data in skroll: not drawn); beside them, not in the paper, the immovable tire on the drum
(curve 3d).  Beside full adhesion the same rolling case with Coulomb friction μ = 1 and μ = 0.8
(docs/model.md §9; the figure draws μ = 1), and a second panel with the local |p_t2|/p_n against the
friction coefficients 0.8 and 1.0.  The rolling case is also solved on the next finer mesh (1.5× in
every direction) to show which patch measures converge: the central-section peak and the pressure
centroid do, the patch maximum at the tread corner (a corner singularity of the trapezoid section)
does not.  With ``reference`` (a second scene, the computed-band fit) its rolling case is solved too
(quoted in REPRODUCTION.md, not drawn).  Every curve's solve is marked by its quality gate: a
``trusted`` column in the CSV, open markers in the plot.  Writes fig3.png and fig3.csv.

    python paper_figures/fig3.py [--smoke] [--out DIR] [--scene FILE]
"""

import math
from pathlib import Path

import numpy as np

try:
    from . import common
except ImportError:  # run as a script
    import common

from skroll.scene import as_scene  # noqa: E402  (common put the repo on sys.path)

LOAD = 11500.0
SPEED = 60.0
MU = 1.0
#: the second friction coefficient solved (REPRODUCTION.md quotes its sliding share; not drawn)
MU_LOW = 0.8
MU_LINES = common.MU_LINES
#: contact points of the central line quoted at each edge of the patch
EDGE_POINTS = 3
CSV_COLUMNS = [
    "case", "x2_mm", "pressure_MPa", "shear_MPa", "shear_over_pressure", "friction_bound_MPa", "sliding", "trusted",
    "untrusted_reasons",
]  # fmt: skip
#: the CSV columns the plot draws (tests/test_paper_figures.py checks them)
PLOTTED = ["x2_mm", "pressure_MPa", "shear_MPa", "shear_over_pressure", "sliding"]


def _profile(summary):
    p = summary["profile"]
    x = np.asarray(p["x2_mm"], float)
    pn = np.asarray(p["pressure_MPa"], float)
    pt = np.asarray(p["shear_MPa"], float) if "shear_MPa" in p else np.zeros_like(x)
    bound = np.asarray(p["friction_bound_MPa"], float) if "friction_bound_MPa" in p else np.full_like(x, math.inf)
    sliding = np.asarray(p["sliding"], bool) if "sliding" in p else np.zeros_like(x, bool)
    return x, pn, pt, bound, sliding


def _ratio(pn, pt):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(pn > 0, np.abs(pt) / pn, math.nan)


def _measures(summary):
    """Patch measures of one profile: central peak and centroid, patch maximum, edge ratios, load check."""
    x, pn, pt, _, sliding = _profile(summary)
    c = summary["contact"]
    line_force = float(np.trapezoid(pn, x))  # N/mm
    inside = np.flatnonzero(pn > 0)
    ratio = _ratio(pn, pt)
    out = {
        "load_N": summary["load_N"],
        "approach_mm": summary["approach_mm"],
        "central_peak_pressure_MPa": float(pn.max()),
        "central_peak_x2_mm": float(x[np.argmax(pn)]),
        "pressure_centroid_x2_mm": float(np.trapezoid(pn * x, x) / line_force) if line_force > 0 else math.nan,
        "patch_peak_pressure_MPa": c["peak_pressure_MPa"],
        "patch_peak_x2_mm": c["peak_pressure_x2_mm"],
        "patch_peak_x3_mm": c.get("peak_pressure_x3_mm", math.nan),
        "contact_length_mm": c["length_mm"],
        "contact_width_mm": c["width_mm"],
        "x2_start_mm": c["x2_start_mm"],
        "x2_end_mm": c["x2_end_mm"],
        "profile_load_estimate_N": line_force * c["width_mm"],
        "sliding_points": int(sliding.sum()),
    }
    if inside.size:
        k = min(EDGE_POINTS, inside.size)
        out["inlet_edge"] = [(float(x[i]), float(ratio[i])) for i in inside[:k]]
        out["outlet_edge"] = [(float(x[i]), float(ratio[i])) for i in inside[-k:]]
        out["max_shear_over_pressure"] = float(np.nanmax(ratio))
    return out


def _finer(scene):
    m = scene["mesh"]
    return {
        "mesh.n_fine": int(round(1.5 * m["n_fine"])),
        "mesh.n_radial": int(round(1.5 * m["n_radial"])),
        "mesh.n_axial": int(round(1.5 * m["n_axial"])),
    }


def _check(failed):
    if failed:
        raise RuntimeError("fig3: " + "; ".join(r["error"] for r in failed))


def _solve(base, reference, out_dir, jobs, quiet):
    """The rolling cases (one sweep, in parallel) and the static ones; returns {case: summary}."""
    rd = base["drum"]["radius"]
    point = {"operation.load": LOAD, "operation.speed_kmh": SPEED, "drum.radius": rd}
    # the rolling cases in one sweep, so that they run in parallel: adhesion, then μ = 1 warm-started from
    # it (one chain), the next finer mesh, the reference rubber; every point names the same fields
    m, rub = base["mesh"], base["rubber"]
    own = {
        "contact.friction_coefficient": math.inf,
        **{f"mesh.{k}": m[k] for k in ("n_fine", "n_radial", "n_axial")},
        **{f"rubber.{k}": rub[k] for k in ("epsilon0", "viscous_shear_modulus")},
        **point,
    }
    cases = {
        "adhesion": own,
        "mu": {**own, "contact.friction_coefficient": MU},
        "mu_low": {**own, "contact.friction_coefficient": MU_LOW},
        "finer": {**own, **_finer(base)},
    }
    if reference is not None:
        ref_rubber = reference["rubber"]
        cases["reference"] = {**own, **{f"rubber.{k}": ref_rubber[k] for k in ("epsilon0", "viscous_shear_modulus")}}
    ok, failed = common.sweep(base, list(cases.values()), out_dir, "fig3_rolling", jobs=jobs, quiet=quiet)
    _check(failed)
    solved = dict(zip(cases, (r["summary"] for r in ok)))
    ok, failed = common.sweep(
        base, {**{k: [v] for k, v in point.items() if k != "drum.radius"}, "drum.radius": [rd, math.inf]}, out_dir,
        "fig3_static", jobs=jobs, mode="static", quiet=quiet,
    )  # fmt: skip
    _check(failed)
    by_rd = {r["drum.radius"]: r["summary"] for r in ok}
    solved["static_drum"], solved["static_flat"] = by_rd[rd], by_rd[math.inf]
    return solved


def _write_csv(curves, out_dir):
    """fig3.csv: every drawn profile, point by point, with its solve's quality gate."""
    rows = []
    for case, summary in curves.items():
        x, pn, pt, bound, sliding = _profile(summary)
        ratio = _ratio(pn, pt)
        trusted, reasons = common.quality(summary)
        rows += [(case, *v, trusted, reasons) for v in zip(x, pn, pt, ratio, bound, sliding.astype(int))]
    return common.write_table(out_dir / "fig3.csv", CSV_COLUMNS, rows)


def _label(text, summary):
    return text if common.quality(summary)[0] else text + " (NOT trusted)"


def _pressure_panel(ax, solved, rd):
    """The left panel: curves 1, 2, 3 (the paper's numbers), 3d and the Coulomb case; returns any untrusted."""
    roll, roll_mu, stat_drum, stat = (solved[k] for k in ("adhesion", "mu", "static_drum", "static_flat"))
    xr, pr, tr, _, _ = _profile(roll)
    xm, pm, tm, _, sm = _profile(roll_mu)
    xd, pd, _, _, _ = _profile(stat_drum)
    xs, ps, _, _, _ = _profile(stat)
    drum = common.fmt_radius(rd)
    bad = False
    for xx, yy, fmt, color, text, summary in (
        (xr, pr, "o-", "C0", f"1  rolling, pressure $p_n$, adhesion (drum {drum})", roll),
        (xr, tr, "s-", "C3", "2  rolling, circumferential stress $p_{t2}$, adhesion", roll),
        (xs, ps, "^--", "C2", "3  immovable tire on a flat plate, $p_n$ (computed)", stat),
        (xd, pd, "v-.", "C1", f"3d immovable tire on the drum ({drum}), $p_n$ (not in the paper)", stat_drum),
    ):
        trusted = [common.quality(summary)[0]] * len(xx)
        bad |= common.plot_marked(ax, xx, yy, trusted, fmt, color, label=_label(text, summary), ms=4)
    ax.plot([], [], " ", label="4  (paper: pressure-mat measurement; no data in skroll, not drawn)")
    ax.plot(xm, pm, "-", color="C0", lw=1.0, alpha=0.6, label=_label(f"1′ rolling, $p_n$, Coulomb μ = {MU:g}", roll_mu))
    ax.plot(xm, tm, "-", color="C3", lw=1.0, alpha=0.6,
            label=_label(f"2′ rolling, $p_{{t2}}$, Coulomb μ = {MU:g}", roll_mu))  # fmt: skip
    if sm.any():
        ax.plot(xm[sm], tm[sm], "x", color="k", ms=7, label=f"sliding points, μ = {MU:g}")
    for xx, yy, n in ((xr, pr, "1"), (xr, tr, "2"), (xs, ps, "3"), (xd, pd, "3d")):
        k = int(np.argmax(np.abs(yy)))
        ax.annotate(
            n, (xx[k], yy[k]), textcoords="offset points", xytext=(6, 4), fontsize=10, fontweight="bold",
            bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8},
        )  # fmt: skip
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_ylim(min(0.0, tr.min(), tm.min()) - 0.1, 1.65 * max(pr.max(), ps.max(), pd.max()))  # room for the legend
    return bad


def _ratio_panel(bx, solved, mr):
    """The right panel: |p_t2|/p_n of the adhesion and Coulomb cases against μ = 0.8, 1; returns any untrusted."""
    bad = False
    for case, kw, label in (
        ("adhesion", {"marker": "o", "ms": 7, "color": "C0"}, "adhesion"),
        ("mu", {"marker": "s", "ms": 4, "color": "C1", "lw": 0.8}, f"Coulomb μ = {MU:g}"),
    ):
        x_, pn_, pt_, _, _ = _profile(solved[case])
        trusted = [common.quality(solved[case])[0]] * len(x_)
        color = kw.pop("color")
        fmt = kw.pop("marker") + "-"
        bad |= common.plot_marked(
            bx, x_, _ratio(pn_, pt_), trusted, fmt, color, label=_label(f"|$p_{{t2}}$|/$p_n$, {label}", solved[case]),
            **kw,
        )  # fmt: skip
    for k, m_ in enumerate(MU_LINES):
        bx.axhline(m_, color="k", ls=[":", "--"][k % 2], lw=1.0, label=f"μ = {m_:g}")
    top = max(1.6, 1.1 * max(MU_LINES))
    bx.set_ylim(0, top)
    clipped = [x for x, r in mr.get("outlet_edge", []) if r > top]
    if clipped:
        bx.annotate(
            "adhesion exit value off scale: " + ", ".join(f"{r:.2g}" for _, r in mr["outlet_edge"] if r > top),
            xy=(0.98, 0.96), xycoords="axes fraction", ha="right", va="top", fontsize=8,
        )  # fmt: skip
    bx.set_xlabel("$x_2$ (mm), contact points of the central line")
    bx.set_ylabel("|$p_{t2}$| / $p_n$ (1)")
    bx.set_title("circumferential stress over pressure, against μ", fontsize=9)
    return bad


def _plot(base, solved, mr, ms, out_dir):
    """fig3.png: the two panels, the rubber and the mesh in the caption."""
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 5.6), gridspec_kw={"width_ratios": [1.35, 1]})
    bad = _pressure_panel(ax, solved, base["drum"]["radius"])
    bad |= _ratio_panel(bx, solved, mr)
    lo = min(mr["x2_start_mm"], ms["x2_start_mm"])
    hi = max(mr["x2_end_mm"], ms["x2_end_mm"])
    if math.isfinite(lo) and math.isfinite(hi):
        pad = 0.3 * (hi - lo)
        ax.set_xlim(lo - pad, hi + pad)
        bx.set_xlim(lo - 0.08 * (hi - lo), hi + 0.08 * (hi - lo))
    ax.annotate("inlet", xy=(0.02, 0.04), xycoords="axes fraction", fontsize=9)
    ax.annotate("outlet", xy=(0.98, 0.04), xycoords="axes fraction", ha="right", fontsize=9)
    ax.set_xlabel("circumferential coordinate $x_2$ (mm)   (material enters at $x_2 < 0$)")
    ax.set_ylabel("contact stress (MPa)")
    ax.set_title(
        f"Fig. 3: central section $x_3$ = 0, {LOAD / 1000:g} kN, {SPEED:g} km/h; pressure centroid "
        f"rolling {mr['pressure_centroid_x2_mm']:.1f} mm, "
        f"static {round(ms['pressure_centroid_x2_mm'], 1) + 0.0:.1f} mm",  # + 0.0: no "-0.0"
        fontsize=9,
    )
    for a, where in ((ax, "upper right"), (bx, "upper center")):
        common.legend_untrusted(a, bad)
        a.legend(fontsize=7, loc=where)
        a.grid(alpha=0.3)
    fig.text(
        0.01,
        0.005,
        f"{common.rubber_label(base)}; mesh {common.mesh_label(base)}\npaper: the rolling peak moves toward the "
        "inlet; curves 1–3 numbered as in the paper (its 4 is the pressure-mat measurement), 3d not in the paper; "
        "1′, 2′ the same with Coulomb friction",
        fontsize=8,
    )
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    png = out_dir / "fig3.png"
    fig.savefig(png, dpi=130)
    plt.close(fig)
    return png


def _coulomb(summary, mu):
    """The patch measures of a Coulomb case, its F_R, sliding share and zones."""
    tr_mu = summary.get("traction", {})
    return {
        "mu": mu,
        **_measures(summary),
        "F_R": summary["rolling"]["rolling_resistance_N"],
        "sliding_fraction": tr_mu.get("sliding_fraction"),
        "slip_zones": tr_mu.get("slip_zones"),
        "friction_power_W": tr_mu.get("friction_power_W"),
        "energy_balance_error": summary["rolling"]["energy_balance_error"],
        "trusted": common.quality(summary)[0],
    }


def main(smoke=False, out_dir=common.DEFAULT_OUT, scene=None, jobs=None, quiet=False, reference=None):
    """Run fig3; returns a dict with the profiles, the patch measures and the file paths.

    reference : a second scene (dict, TOML path) differing from the scene in ε0 and G* only (the computed-band
        fit), whose rolling case is solved too.
    """
    out_dir = Path(out_dir)
    base = common.base_scene(scene, smoke)
    reference = None if reference is None else common.base_scene(reference, smoke)
    solved = _solve(base, reference, out_dir, jobs, quiet)
    roll, stat, finer, ref = solved["adhesion"], solved["static_flat"], solved["finer"], solved.get("reference")
    curves = {
        "rolling": roll,
        f"rolling_mu{MU:g}": solved["mu"],
        "static_drum": solved["static_drum"],
        "static_flat": stat,
    }
    csv_path = _write_csv(curves, out_dir)
    mr, ms = _measures(roll), _measures(stat)
    png = _plot(base, solved, mr, ms, out_dir)
    xr, pr, tr, _, _ = _profile(roll)
    xs, ps, _, _, _ = _profile(stat)
    return {
        "png": str(png),
        "csv": str(csv_path),
        "plotted": PLOTTED,
        "mesh": common.mesh_label(base),
        "finer_mesh": common.mesh_label(as_scene(base, _finer(base))),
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
            "trusted": common.quality(roll)[0],
        },  # fmt: skip
        "rolling_finer": {**_measures(finer), "F_R": finer["rolling"]["rolling_resistance_N"]},
        "rolling_mu": _coulomb(solved["mu"], MU),
        "rolling_mu_low": _coulomb(solved["mu_low"], MU_LOW),
        "rolling_reference": None
        if ref is None
        else {**_measures(ref), "F_R": ref["rolling"]["rolling_resistance_N"], "scene_rubber": ref["scene"]["rubber"]},
        "static": {"x2_mm": xs, "pressure_MPa": ps, **ms, "wall_time_s": stat["solver"]["wall_time_s"]},
        "static_drum": {**_measures(solved["static_drum"])},
        "quality": {case: common.quality(sm) for case, sm in solved.items()},
    }


def cli(argv=None):
    return common.cli(main, "fig3", __doc__, argv)


if __name__ == "__main__":
    raise SystemExit(cli())

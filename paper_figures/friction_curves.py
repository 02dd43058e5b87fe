"""Characteristic curves of the paper's tire at 11.5 kN: F2(κ), F3(α) and M_z(α) for μ = inf, 1.0, 0.8.

The longitudinal force against the slip ratio on the half model, the lateral force and the
aligning moment against the slip angle on the full model (``skroll.studies.curves``: warm chains from
free rolling outward).  Writes friction_curves.png, friction_curves_longitudinal.csv and
friction_curves_lateral.csv.  Points that did not converge or failed the quality gate are kept in the
CSV with their reason and drawn as open markers on dashed segments; every axis is scaled to the
trusted points (a flagged point beyond it is counted in the panel), and the caption counts the
flagged points per curve and the energy-balance misses their reasons give.  The rubber is named in
the title (the paper's scene as shipped unless ``--scene``).

    python paper_figures/friction_curves.py [--fast] [--out DIR] [--scene FILE] [--jobs N] [--from-csv | --only KIND]
"""

import argparse
import math
import re
import textwrap
from pathlib import Path

try:
    from . import common
except ImportError:  # run as a script
    import common

from skroll.output import atomic_write
from skroll.scene import as_scene
from skroll.studies.curves import KINDS, mu_label, read_csv, run_curve, write_csv

MUS = [1.0, 0.8]
#: (max, points) of the full run and of --fast (coarse mesh)
LONGITUDINAL = {False: (0.1, 11), True: (0.3, 5)}
LATERAL = {False: (6.0, 7), True: (2.0, 3)}

CAPTION = (
    "F2 is the drum's force on the tire along the direction the tread moves through the patch "
    "(> 0 braking, < 0 driving; kappa > 0 drives); dashed horizontal lines: ±mu F1. Each curve is solved as two "
    "warm chains from free rolling outward. Filled markers on solid segments: trusted points; open markers on "
    "dashed segments: points not converged or not trusted (the reason in the CSV); the axes are scaled to the "
    "trusted points. In adhesion a point just past the exit has no consistent contact state when the patch is "
    "driven, braked or steered hard (in, held by tension; out, pressed in), so those points are flagged; with "
    "finite mu the exit slides."
)
#: the panels per kind: (CSV column, scale, axis label)
PANELS = {
    "longitudinal": [("F2_N", 1.0, "$F_2$ (N), drum on tire along $e_2$")],
    "lateral": [("F3_N", 1.0, "lateral force $F_3$ (N)"), ("Mz_Nmm", 1e-3, "aligning moment $M_z$ (N·m)")],
}


def _ok(r):
    return r["converged"] == 1 and r["trusted"] == 1


def _flagged(rows):
    """Per curve (kind, μ): 'n of m flagged' and the energy-balance misses their reasons quote."""
    parts = []
    for kind, rs in rows.items():
        for mu in dict.fromkeys(r["mu"] for r in rs):
            pts = [r for r in rs if r["mu"] == mu]
            bad = [r for r in pts if not _ok(r)]
            if not bad:
                continue
            misses = [float(m) for r in bad for m in re.findall(r"misses by ([0-9.]+) %", r.get("reason") or "")]
            miss = ""
            if misses:
                lo, hi = round(min(misses)), round(max(misses))
                miss = f", energy balance off by {lo}" + (f"–{hi}" if hi > lo else "") + " %"
            parts.append(f"{kind} {mu_label(mu)}: {len(bad)} of {len(pts)} flagged{miss}")
    return "Flagged: " + "; ".join(parts) + "." if parts else "Every point trusted."


def _panel(ax, rows, kind, column, scale, ylabel, load):
    """One panel: per μ trusted points filled on solid segments, flagged ones open on dashed segments;
    the y axis from the trusted points (and ±μ F1 on the force panels)."""
    var = KINDS[kind]
    mus = list(dict.fromkeys(r["mu"] for r in rows))
    keep, bad_y = [0.0], []
    for k, mu in enumerate(mus):
        pts = sorted((r for r in rows if r["mu"] == mu and r[column] is not None), key=lambda r: r[var.column])
        x, y, ok = [r[var.column] for r in pts], [scale * r[column] for r in pts], [_ok(r) for r in pts]
        color = f"C{k}"
        for i in range(len(pts) - 1):
            solid = ok[i] and ok[i + 1]
            ax.plot(x[i : i + 2], y[i : i + 2], "-" if solid else "--", color=color, lw=1.2 if solid else 0.8)
        ax.plot([a for a, c in zip(x, ok) if c], [b for b, c in zip(y, ok) if c], "o", color=color, ms=4,
                label=f"{mu_label(mu)}, trusted")  # fmt: skip
        bad = [(a, b) for a, b, c in zip(x, y, ok) if not c]
        if bad:
            ax.plot(
                *zip(*bad), "o", mfc="white", color=color, ms=5, label=f"{mu_label(mu)}: not converged or untrusted"
            )
        keep += [b for b, c in zip(y, ok) if c]
        bad_y += [b for _, b in bad]
        if math.isfinite(mu) and column != "Mz_Nmm":
            for sign in (1, -1):
                ax.axhline(sign * mu * load, color=color, ls="--", lw=0.8)
            keep += [mu * load, -mu * load]
    if any(math.isfinite(mu) for mu in mus) and column != "Mz_Nmm":
        ax.plot([], [], "k--", lw=0.8, label="±μ $F_1$")
    lo, hi = min(keep), max(keep)
    pad = 0.08 * (hi - lo or 1.0)
    ax.set_ylim(lo - pad, hi + pad)
    off = sum(not lo - pad <= b <= hi + pad for b in bad_y)
    if off:
        ax.annotate(f"{off} flagged point(s) off scale (axis from trusted points)", xy=(0.02, 0.02),
                    xycoords="axes fraction", fontsize=7)  # fmt: skip
    ax.axhline(0.0, color="gray", lw=0.5)
    ax.axvline(0.0, color="gray", lw=0.5)
    ax.set_xlabel(var.label)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)


def main(fast=False, out_dir=common.DEFAULT_OUT, scene=None, jobs=None, quiet=False, from_csv=False, only=None):
    """Run both curves (or, ``from_csv``, read them back from out_dir; ``only``: run that one, read
    the other) and draw them; returns {"longitudinal": rows, "lateral": rows, "png", "csv", ...}."""
    out_dir = Path(out_dir)
    base = as_scene(common.base_scene(scene, fast), {"operation.load": 11500.0})
    full = as_scene(base, {"mesh.half_model": False})
    path = {k: out_dir / f"friction_curves_{k}.csv" for k in ("longitudinal", "lateral")}
    spec = {"longitudinal": (base, *LONGITUDINAL[fast]), "lateral": (full, *LATERAL[fast])}
    rows = {}
    for kind, (sc, vmax, points) in spec.items():
        if from_csv or only not in (None, kind):
            rows[kind] = read_csv(path[kind], kind)
            continue
        rows[kind] = run_curve(sc, kind, vmax, points, MUS, jobs=jobs, progress=not quiet)
        out_dir.mkdir(parents=True, exist_ok=True)
        write_csv(rows[kind], kind, path[kind])
    return {**rows, **draw(rows, base, full, out_dir), "csv": ", ".join(str(p) for p in path.values())}


def draw(rows, base, full, out_dir):
    """friction_curves.png from the rows of both curves; returns {"png", "converged", "caption"}."""
    from matplotlib.figure import Figure

    load = base["operation"]["load"]
    fig = Figure(figsize=(16, 5.9))
    axes = fig.subplots(1, 3)
    for ax, (kind, (column, scale, ylabel)) in zip(
        axes, [(k, p) for k in ("longitudinal", "lateral") for p in PANELS[k]]
    ):
        _panel(ax, rows[kind], kind, column, scale, ylabel, load)
    axes[0].set_title(f"$F_2(\\kappa)$, mesh {common.mesh_label(base)}", fontsize=9)
    axes[1].set_title(f"$F_3(\\alpha)$, mesh {common.mesh_label(full)}", fontsize=9)
    axes[2].set_title(f"$M_z(\\alpha)$, mesh {common.mesh_label(full)}", fontsize=9)
    counts = {k: f"{sum(x['converged'] and x['trusted'] for x in r)}/{len(r)}" for k, r in rows.items()}
    fig.suptitle(
        f"Characteristic curves, the paper's tire at F1 = {load / 1000:g} kN, V = {base['operation']['speed_kmh']:g} "
        f"km/h, drum Rd = {common.fmt_radius(base['drum']['radius'])}; converged and trusted points: "
        f"longitudinal {counts['longitudinal']}, lateral {counts['lateral']}\n{common.rubber_label(base)}",
        fontsize=10,
    )
    caption = CAPTION + " " + _flagged(rows)
    fig.text(0.01, 0.01, "\n".join(textwrap.wrap(caption, 200)), fontsize=7)
    fig.tight_layout(rect=(0, 0.09, 1, 0.93))
    png = atomic_write(Path(out_dir) / "friction_curves.png", lambda tmp: fig.savefig(tmp, dpi=110))
    return {"png": str(png), "converged": counts, "caption": caption}


def cli(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fast", action="store_true", help="coarse mesh (24x4x3), few points")
    parser.add_argument("--out", default=str(common.DEFAULT_OUT), help="output directory")
    parser.add_argument("--scene", default=None, help="base scene TOML (default: the paper's scene)")
    parser.add_argument("--jobs", type=int, default=None, help="worker processes")
    parser.add_argument("--from-csv", action="store_true", help="redraw the figure from the CSVs in --out (no solves)")
    parser.add_argument("--only", choices=("longitudinal", "lateral"), help="solve this curve, read the other's CSV")
    args = parser.parse_args(argv)
    if args.jobs is not None and args.jobs < 1:
        parser.error("--jobs must be >= 1")
    data = main(
        fast=args.fast, out_dir=args.out, scene=args.scene, jobs=args.jobs, from_csv=args.from_csv, only=args.only
    )
    print(f"friction_curves: {data['png']}, {data['csv']}; converged and trusted {data['converged']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(cli())

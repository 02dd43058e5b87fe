"""Characteristic curves of the paper's tire at 11.5 kN: F2(κ), F3(α) and M_z(α) for μ = inf, 1.0, 0.8.

The longitudinal force against the slip ratio on the half model, the lateral force and the
aligning moment against the slip angle on the full model (``skroll.studies.curves``: warm chains from
free rolling outward).  Writes friction_curves.png, friction_curves_longitudinal.csv and
friction_curves_lateral.csv.  Points that did not converge are kept in the CSV with their reason
and drawn as open markers.

    python paper_figures/friction_curves.py [--fast] [--out DIR] [--scene FILE] [--jobs N] [--from-csv | --only KIND]
"""

import argparse
import textwrap
from pathlib import Path

try:
    from . import common
except ImportError:  # run as a script
    import common

from skroll.output import atomic_write
from skroll.scene import as_scene
from skroll.studies.curves import plot, read_csv, run_curve, write_csv

MUS = [1.0, 0.8]
#: (max, points) of the full run and of --fast (coarse mesh)
LONGITUDINAL = {False: (0.1, 11), True: (0.3, 5)}
LATERAL = {False: (6.0, 7), True: (2.0, 3)}

CAPTION = (
    "F2 is the drum's force on the tire along the direction the tread moves through the patch "
    "(> 0 braking, < 0 driving; kappa > 0 drives); dashed: ±mu F1. Each curve is solved as two warm "
    "chains from free rolling outward. Open markers: points not converged or not trusted (the reason in "
    "the CSV). In adhesion a point just past the exit has no consistent contact state when the patch is "
    "driven, braked or steered hard (in, held by tension; out, pressed in), so those points are flagged; "
    "with finite mu the exit slides and the longitudinal curves converge to 70 % sliding; cornering converges "
    "with a consistent contact set at every angle, and at 4 deg (and 6 deg, mu = 1) is flagged by its energy "
    "balance (10-12 %; 8 % and trusted on a finer mesh)."
)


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
    plot(rows["longitudinal"], "longitudinal", load, axes[:1])
    plot(rows["lateral"], "lateral", load, axes[1:])
    axes[0].set_title(f"$F_2(\\kappa)$, mesh {common.mesh_label(base)}", fontsize=9)
    axes[1].set_title(f"$F_3(\\alpha)$, mesh {common.mesh_label(full)}", fontsize=9)
    axes[2].set_title(f"$M_z(\\alpha)$, mesh {common.mesh_label(full)}", fontsize=9)
    counts = {k: f"{sum(x['converged'] and x['trusted'] for x in r)}/{len(r)}" for k, r in rows.items()}
    fig.suptitle(
        f"Characteristic curves, the paper's tire at F1 = {load / 1000:g} kN, V = {base['operation']['speed_kmh']:g} "
        f"km/h, drum Rd = {common.fmt_radius(base['drum']['radius'])}; converged and trusted points: "
        f"longitudinal {counts['longitudinal']}, lateral {counts['lateral']}",
        fontsize=10,
    )
    fig.text(0.01, 0.01, "\n".join(textwrap.wrap(CAPTION, 200)), fontsize=7)
    fig.tight_layout(rect=(0, 0.09, 1, 0.95))
    png = atomic_write(Path(out_dir) / "friction_curves.png", lambda tmp: fig.savefig(tmp, dpi=110))
    return {"png": str(png), "converged": counts, "caption": CAPTION}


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

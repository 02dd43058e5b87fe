"""``skroll curve``: a characteristic curve, F2(κ) or F3(α) and M_z(α), for μ = inf and finite μ.

Command line::

    skroll curve longitudinal|lateral [SCENE.toml] --max X [--points N] [--mu 1.0 --mu 0.8 ...]
                 [--one-sided] [--jobs J] [--out DIR] [--set section.key=value ...] [--quiet]

Writes ``DIR/<kind>.csv`` and ``DIR/<kind>.png`` (:mod:`skroll.studies.curves`; DIR default ``curve``)
and prints one line per μ.  Exit codes: 0 every point converged and trusted, 1 a point failed
without a result or an input file is missing, 2 a bad option or scene (the option or scene field
and its range named), 3 written but a point not converged, 4 an output cannot be written,
6 converged but a point not trusted (--accept-untrusted: 0), 7 the mesh is too large.
"""

from ..scene import SceneError
from ..studies.curves import KINDS, MAX_CURVE_POINTS, CurveError, plan, run_curve, write_curve
from .common import (
    EXIT_FAILED,
    EXIT_NOT_CONVERGED,
    EXIT_OK,
    EXIT_UNTRUSTED,
    add_scene_arguments,
    guarded,
    held,
    out_dir_value,
    read_scene,
)

PROG = "skroll curve"
DESCRIPTION = (
    "A characteristic curve: the longitudinal force F2 against the slip ratio, or the lateral force F3 "
    "and the aligning moment M_z against the slip angle (full model), from -max to max, for mu = inf "
    "(adhesion) and every --mu; DIR/<kind>.csv and DIR/<kind>.png."
)


def add_arguments(parser):
    parser.add_argument("kind", choices=list(KINDS), help="longitudinal: F2(kappa); lateral: F3(alpha), M_z(alpha)")
    add_scene_arguments(parser, base=True)
    parser.add_argument(
        "--max",
        dest="max_value",
        type=float,
        required=True,
        metavar="X",
        help="largest |kappa| (in (0, 1)) or |alpha| (degrees, in (0, 45))",
    )
    parser.add_argument(
        "--points",
        type=int,
        default=11,
        metavar="N",
        help=f"values from -max to max (odd, 3 to {MAX_CURVE_POINTS}; default 11)",
    )
    parser.add_argument(
        "--mu",
        dest="mus",
        type=float,
        action="append",
        default=[],
        metavar="MU",
        help="a friction coefficient > 0 besides mu = inf (always solved; repeatable)",
    )
    parser.add_argument("--one-sided", action="store_true", help="values from 0 to max only (N >= 2)")
    parser.add_argument("--jobs", type=int, default=None, help="local worker processes (default: all cores)")
    parser.add_argument("--out", default="curve", type=out_dir_value, help="output directory (default: curve)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.add_argument("--force", action="store_true", help="solve a mesh the size guard refuses as too large")
    parser.add_argument(
        "--accept-untrusted", action="store_true", help="exit 0 when every point converged, trusted or not"
    )


def run(args, parser):
    """Solve and write the curve of the parsed arguments; print its account; return the exit code."""
    if args.jobs is not None and args.jobs < 1:
        parser.error("--jobs must be >= 1")
    return guarded(PROG, lambda: _curve(args), (SceneError, CurveError))


def _curve(args):
    base = read_scene(args.scene, args.overrides)
    plan(base, args.kind, args.max_value, args.points, args.mus, not args.one_sided)  # bad input: no DIR made
    # before the solves: a bad DIR fails at once, and no curve of an earlier run is left beside a failure
    outputs = (f"{args.kind}.csv", f"{args.kind}.png")
    return held(PROG, args.out, outputs, "curve", lambda out: _solve_curve(args, base, out))


def _solve_curve(args, base, out):
    rows = run_curve(
        base,
        args.kind,
        args.max_value,
        points=args.points,
        mus=args.mus,
        symmetric=not args.one_sided,
        jobs=args.jobs,
        progress=not args.quiet,
        force=args.force,
    )
    csv_path, png = write_curve(rows, args.kind, base["operation"]["load"], out, _title(args, base))
    column = KINDS[args.kind].column
    for mu in dict.fromkeys(r["mu"] for r in rows):
        mine = [r for r in rows if r["mu"] == mu]
        good = sum(r["converged"] for r in mine)
        print(f"curve {args.kind}, mu = {mu:g}: {good}/{len(mine)} converged")
    for r in rows:
        if not (r["converged"] and r["trusted"]):
            print(f"  {column} = {r[column]:g}, mu = {r['mu']:g}: {r['reason'] or 'not trusted'}")
    print(f"  written {csv_path}, {png}")
    if any(r["F2_N"] is None for r in rows):
        return EXIT_FAILED
    if not all(r["converged"] for r in rows):
        return EXIT_NOT_CONVERGED
    if not args.accept_untrusted and not all(r["trusted"] for r in rows):
        return EXIT_UNTRUSTED
    return EXIT_OK


def _title(args, base):
    m = base["mesh"]
    return (
        f"skroll curve {args.kind}: F1 = {base['operation']['load']:g} N, V = {base['operation']['speed_kmh']:g} km/h, "
        f"mesh {m['n_fine']}×{m['n_radial']}×{m['n_axial']} ({'half' if m['half_model'] else 'full'} model)"
    )

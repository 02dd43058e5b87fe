"""``skroll sweep``: one scene solved at every point of a Cartesian product of field values.

Command line::

    skroll sweep [SCENE.toml] --vary operation.load=6000,8000,11500 --vary drum.radius=1000,inf
                 [--range operation.speed_kmh=30:70:5] [--set section.key=value ...]
                 [--mode roll|static] [--jobs N] [--out DIR] [--scheduler ADDRESS] [--no-fields]
                 [--max-points N] [--accuracy TARGET]

Writes what :func:`skroll.studies.sweep.run_sweep` writes into DIR (default ``sweep``) and prints a
one-line account and the failed points.  Exit codes: 0 every point ok, 1 a point failed or an input
file is missing, 2 a bad specification or scene, more points than --max-points, or DIR in use by
another run, 4 an output cannot be written (sweep.csv, or a point's files: a full disk).
"""

import time
from pathlib import Path

from ..output import OutputError
from ..scene import SceneError
from ..studies.points import MAX_POINTS, SweepError, parse_range, parse_vary
from ..studies.sweep import MODES, run_sweep
from .common import EXIT_FAILED, EXIT_OK, EXIT_WRITE, add_scene_arguments, fail, guarded, out_dir_value, read_scene
from .solve import accuracy_value

PROG = "skroll sweep"
DESCRIPTION = (
    "Solve a scene at every point of a Cartesian product of field values "
    "(one directory with results.json per point, plus DIR/sweep.csv)."
)


def add_arguments(parser):
    add_scene_arguments(parser, base=True)
    # --vary and --range share one list so that the product follows the command-line order
    parser.add_argument(
        "--vary",
        dest="variations",
        action="append",
        default=[],
        type=lambda s: ("vary", s),
        metavar="SECTION.KEY=V1,V2,...",
        help="a field and its list of values (repeatable), e.g. --vary drum.radius=1000,inf",
    )
    parser.add_argument(
        "--range",
        dest="variations",
        action="append",
        type=lambda s: ("range", s),
        metavar="SECTION.KEY=START:STOP:STEP",
        help="a field and a range of values, stop included (repeatable); the first varied field changes slowest",
    )
    parser.add_argument("--mode", choices=MODES, default="roll", help="roll (free rolling, default) or static")
    parser.add_argument("--jobs", type=int, default=None, help="local worker processes (default: all cores)")
    parser.add_argument("--out", default="sweep", type=out_dir_value, help="output directory (default: sweep)")
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on this Dask distributed scheduler (needs skroll[dask])",
    )
    parser.add_argument("--no-fields", action="store_true", help="do not write fields.vtu per point")
    parser.add_argument(
        "--max-points",
        type=int,
        default=MAX_POINTS,
        metavar="N",
        help=f"refuse a sweep of more points than N before solving anything (default {MAX_POINTS})",
    )
    parser.add_argument(
        "--accuracy",
        type=accuracy_value,
        default=None,
        metavar="TARGET",
        help="roll: estimated relative error of F_R wanted at every point, e.g. 1%%: each point solved on a "
        "ladder of meshes (as skroll roll --accuracy); sweep.csv gets the error columns",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.add_argument("--force", action="store_true", help="solve points the size guard refuses as too large")


def run(args, parser):
    """Run the sweep of the parsed arguments; print its account; return the exit code."""
    if args.jobs is not None and args.jobs < 1:
        parser.error("--jobs must be >= 1")
    if args.max_points < 1:
        parser.error("--max-points must be >= 1")
    return guarded(PROG, lambda: _sweep(args), (SceneError, SweepError))


def _sweep(args):
    variations = [
        parse_vary(text) if kind == "vary" else parse_range(text, args.max_points) for kind, text in args.variations
    ]
    base = read_scene(args.scene, args.overrides)
    t0 = time.perf_counter()
    rows = run_sweep(
        base,
        variations,
        mode=args.mode,
        jobs=args.jobs,
        out=args.out,
        scheduler=args.scheduler,
        keep_fields=not args.no_fields,
        progress=not args.quiet,
        max_points=args.max_points,
        force=args.force,
        accuracy=args.accuracy,
    )
    failed = [r for r in rows if r["status"] != "ok"]
    solved = sum(r["solved"] for r in rows)
    print(
        f"sweep: {len(rows)} points, {len(rows) - len(failed)} ok, {len(failed)} failed, {solved} solved now, "
        f"{len(rows) - solved} reused, {time.perf_counter() - t0:.1f} s; table {Path(args.out) / 'sweep.csv'}"
    )
    for r in failed:
        print(f"  failed {r['point']}: {r['error']}")
    unwritten = [r for r in failed if r["error"].startswith(f"{OutputError.__name__}: ")]
    if unwritten:  # a full disk, a read-only or vanished --out: the sweep's outputs cannot be written (4)
        what = unwritten[0]["error"].split(": ", 1)[1]
        return fail(PROG, f"{len(unwritten)} of {len(rows)} points not written: {what}", EXIT_WRITE)
    return EXIT_FAILED if failed else EXIT_OK

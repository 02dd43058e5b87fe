"""Shared helpers of the paper-figure scripts: scenes, sweeps, CSV and plotting set-up."""

import csv
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
if str(REPO) not in sys.path:  # run as a script: make skroll and paper_figures importable
    sys.path.insert(0, str(REPO))

from skroll.output import open_atomic  # noqa: E402
from skroll.points import expand, point_dir_name, scene_hash  # noqa: E402
from skroll.scene import as_scene  # noqa: E402
from skroll.sweep import run_sweep  # noqa: E402

DEFAULT_OUT = HERE / "output"
#: the coarse mesh of the smoke modes (about 1 s per rolling solve)
COARSE = {"mesh.n_fine": 24, "mesh.n_radial": 4, "mesh.n_axial": 3}
#: the paper's values (docs/model.md §7)
PAPER = {
    "measured_band": (0.017, 0.019),
    "computed_band": (0.015, 0.018),
    "flat_over_drum": 0.75,
    "speed_rise_measured_max": 0.10,
    "max_compression_fraction": 0.08,
}
#: friction coefficients of rubber on a steel drum, drawn against |p_t2|/p_n (dry, 0.8–1.0)
MU_LINES = (0.8, 1.0)


def base_scene(scene=None, smoke=False):
    """The resolved base scene: a scene dict, a TOML path, or None (the paper's scene); coarse if smoke."""
    return as_scene(scene, COARSE if smoke else {})


def mesh_label(scene):
    m = scene["mesh"]
    half = "half model" if m["half_model"] else "full model"
    return f"{m['n_fine']}×{m['n_radial']}×{m['n_axial']} ({half}, {m['volumetric']})"


def clark_ratio(drum_radius, outer_radius):
    """ISO 28580 / SAE J1269 (Clark) drum-to-flat correction F_R∞/F_R = sqrt(Rd/(Rd + R0))."""
    if math.isinf(drum_radius):
        return 1.0
    return math.sqrt(drum_radius / (drum_radius + outer_radius))


#: running totals over the sweeps of this process (make_all resets and reports them); shared: points
#: whose scene an earlier sweep of this process solved, taken from it instead of solved again
STATS = {"points": 0, "solved": 0, "shared": 0, "rolling_solve_times_s": []}
#: the ok rows of this process's sweeps by scene_hash(resolved scene, mode): the figures share scenes
#: (e.g. 11.5 kN on the 1000 mm drum is in fig3, fig4, fig5 and drum_radius), each is solved once
SOLVED = {}
#: an open executor every sweep runs on (make_all's one pool for all its steps); None: a pool per sweep
EXECUTOR = None


def sweep(base, variations, out_dir, name, jobs=None, mode="roll", quiet=False):
    """run_sweep into out_dir/runs/name of the points no earlier sweep of this process solved; returns
    (ok rows, failed rows) of every point, in point order.

    A point whose resolved scene (and mode) an earlier sweep solved gets that sweep's row, with its own
    varied values and point name (``"solved": 0``, counted in ``STATS["shared"]``).
    """
    base = as_scene(base)
    points, _ = expand(variations)
    scenes = [as_scene(base, p) for p in points]
    keys = [scene_hash(s, mode) for s in scenes]
    todo = [p for p, k in zip(points, keys) if k not in SOLVED]
    out = Path(out_dir) / "runs" / name
    new = iter(
        run_sweep(base, todo, mode=mode, jobs=jobs, out=out, keep_fields=False, progress=not quiet, executor=EXECUTOR)
        if todo
        else []
    )
    rows = []
    for point, scene, key in zip(points, scenes, keys):
        if key in SOLVED:
            rows.append({**SOLVED[key], **point, "point": point_dir_name(point, scene, mode), "solved": 0})
            STATS["shared"] += 1
        else:
            rows.append(next(new))
    for r, key in zip(rows, keys):
        if r["status"] == "ok":
            SOLVED.setdefault(key, r)
    fresh = [r for r in rows if r["solved"]]
    STATS["points"] += len(rows)
    STATS["solved"] += len(fresh)
    if mode == "roll":  # each point's own solve time, stored in its results.json (resume-independent)
        STATS["rolling_solve_times_s"] += [
            r["wall_time_s"] for r, k in zip(rows, keys) if r["status"] == "ok" and SOLVED[k] is r
        ]
    ok = [r for r in rows if r["status"] == "ok"]
    failed = [r for r in rows if r["status"] != "ok"]
    for r in failed:
        print(f"[{name}] point {r['point']} failed: {r['error']}", file=sys.stderr)
    return ok, failed


def write_table(path, header, rows):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open_atomic(path, newline="") as file:  # a complete table or the previous one, never half
        writer = csv.writer(file)
        writer.writerow(header)
        for row in rows:
            writer.writerow(["inf" if isinstance(v, float) and math.isinf(v) else v for v in row])
    return path


def fmt_radius(rd):
    return "∞ (flat road)" if math.isinf(rd) else f"{rd:g} mm"


def wall_time(rows):
    return sum(r.get("wall_time_s") or 0.0 for r in rows)


def cli(main, name, doc, argv=None):
    """The command line every figure script shares: --smoke, --out, --scene, --jobs."""
    import argparse

    parser = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    parser.add_argument("--smoke", action="store_true", help="coarse mesh, few points, for the tests")
    parser.add_argument("--out", default=str(DEFAULT_OUT), help="output directory")
    parser.add_argument("--scene", default=None, help="base scene TOML (default: the paper's scene)")
    parser.add_argument("--jobs", type=int, default=None, help="worker processes")
    args = parser.parse_args(argv)
    data = main(smoke=args.smoke, out_dir=args.out, scene=args.scene, jobs=args.jobs)
    print(f"{name}: {data['png']}, {data['csv']}")
    return 0

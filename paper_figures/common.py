"""Shared helpers of the paper-figure scripts: scenes, sweeps, CSV and plotting set-up."""

import concurrent.futures as cf
import contextlib
import csv
import math
import sys
import threading
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
if str(REPO) not in sys.path:  # run as a script: make skroll and paper_figures importable
    sys.path.insert(0, str(REPO))

from skroll.output import open_atomic  # noqa: E402
from skroll.scene import as_scene  # noqa: E402
from skroll.studies.points import expand, point_dir_name, scene_hash  # noqa: E402
from skroll.studies.sweep import run_sweep  # noqa: E402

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
#: whose scene another sweep of this process solved, taken from it instead of solved again
STATS = {"points": 0, "solved": 0, "shared": 0, "rolling_solve_times_s": []}
#: the ok rows of this process's sweeps by scene_hash(resolved scene, mode): the figures share scenes
#: (e.g. 11.5 kN on the 1000 mm drum is in fig3, fig4, fig5 and drum_radius), each is solved once
SOLVED = {}
#: the scenes a running sweep has claimed (scene hash -> Future of its row), for the steps make_all overlaps
PENDING = {}
#: an open executor every sweep runs on (make_all's one pool for all its steps); None: a pool per sweep
EXECUTOR = None
#: per thread: the lock a make_all step holds outside its waits, and the event it sets once it has claimed
_STEP = threading.local()


def run_step(lock, claimed, main, *args, **kwargs):
    """main(*args, **kwargs) as one of make_all's overlapping steps (in its own thread).

    The step holds ``lock`` except while it waits for solves (:func:`waiting`), so the figure scripts'
    own code, plotting included, never runs in two threads at once; ``claimed`` is set once its first
    sweep has claimed its scenes (or at its end), so make_all can start the next step only then and
    which step solves a shared scene does not depend on timing.
    """
    _STEP.lock, _STEP.claimed = lock, claimed
    try:
        with lock:
            return main(*args, **kwargs)
    finally:
        claimed.set()
        _STEP.lock = _STEP.claimed = None


@contextlib.contextmanager
def waiting():
    """Let make_all's other steps run while this one waits for solves (nothing outside make_all's steps)."""
    lock = getattr(_STEP, "lock", None)
    if lock is None:
        yield
        return
    lock.release()
    try:
        yield
    finally:
        lock.acquire()


def sweep(base, variations, out_dir, name, jobs=None, mode="roll", quiet=False):
    """run_sweep into out_dir/runs/name of the points no other sweep of this process solves; returns
    (ok rows, failed rows) of every point, in point order.

    A point whose resolved scene (and mode) another sweep solved or is solving gets that sweep's row,
    with its own varied values and point name (``"solved": 0``, counted in ``STATS["shared"]``).
    """
    base = as_scene(base)
    points, _ = expand(variations)
    scenes = [as_scene(base, p) for p in points]
    keys = [scene_hash(s, mode) for s in scenes]
    theirs = {k: PENDING[k] for k in keys if k in PENDING}
    mine = {k: cf.Future() for k in keys if k not in SOLVED and k not in theirs}
    PENDING.update(mine)
    if getattr(_STEP, "claimed", None) is not None:
        _STEP.claimed.set()
    todo = [p for p, k in zip(points, keys) if k in mine]
    with waiting():
        new = iter(
            run_sweep(
                base, todo, mode=mode, jobs=jobs, out=Path(out_dir) / "runs" / name, keep_fields=False,
                progress=not quiet, executor=EXECUTOR,
            )
            if todo
            else []
        )  # fmt: skip
    rows = [next(new) if k in mine else None for k in keys]
    for r, k in zip(rows, keys):
        if r is not None and not mine[k].done():
            mine[k].set_result(r)
            del PENDING[k]
            if r["status"] == "ok":
                SOLVED[k] = r
                if mode == "roll":  # each point's own solve time, stored in its results.json (resume-independent)
                    STATS["rolling_solve_times_s"].append(r["wall_time_s"])
    with waiting():
        other = {k: f.result() for k, f in theirs.items()}
    for i, (point, scene, k) in enumerate(zip(points, scenes, keys)):
        if rows[i] is None:
            row = SOLVED.get(k) or other[k]
            rows[i] = {**row, **point, "point": point_dir_name(point, scene, mode), "solved": 0}
            STATS["shared"] += 1
    STATS["points"] += len(rows)
    STATS["solved"] += sum(1 for r in rows if r["solved"])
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

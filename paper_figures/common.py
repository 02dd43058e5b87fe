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


def quality(summary):
    """(trusted, reasons) of one solve from its summary's quality gate (``summary["quality"]``):
    trusted 1 or 0, the reasons of a failed gate joined by "; " (empty when trusted)."""
    q = summary.get("quality") or {}
    return int(bool(q.get("trusted"))), "; ".join(q.get("reasons") or [])


#: the legend entry of the open markers every figure draws for solves that failed the quality gate
UNTRUSTED_LABEL = "open marker: solve not trusted (failed the quality gate; reasons in the CSV)"


def plot_marked(ax, x, y, trusted, fmt, color, label=None, **kw):
    """ax.plot(x, y, fmt) with filled markers at trusted points and open ones (white face) at the others;
    returns whether any point is untrusted (then add ``UNTRUSTED_LABEL`` to the legend: :func:`legend_untrusted`)."""
    ax.plot(x, y, fmt, color=color, label=label, **kw)
    bad = [(a, b) for a, b, t in zip(x, y, trusted) if not t]
    if bad:
        marker = "".join(c for c in fmt if c not in "-.: ") or "o"
        ax.plot(*zip(*bad), marker, ls="none", color=color, mfc="white", ms=kw.get("ms", 6) + 2, mew=1.5)
    return bool(bad)


def legend_untrusted(ax, any_untrusted):
    """The legend's entry on the quality gate: the open-marker entry if any point of ax is untrusted, else
    a line saying that every point passed it."""
    if any_untrusted:
        ax.plot([], [], "o", color="k", mfc="white", label=UNTRUSTED_LABEL)
    else:
        ax.plot([], [], " ", label="every point trusted (quality gate passed)")


#: names of the rubber parameter sets by (ε0, G* in MPa); make_all adds the calibrated one
RUBBER_NAMES = {
    (0.01, 3.2): "shipped defaults (skroll's ε0 = 0.01, the paper's G*)",
    (0.003578, 3.2): "the paper's G*, ε0 fitted to the paper's computed band",
}


def rubber_set(scene):
    """The name of the scene's rubber parameter set (``RUBBER_NAMES``), else "as given by the scene"."""
    r = scene["rubber"]
    key = (round(r["epsilon0"], 6), round(r["viscous_shear_modulus"], 6))
    return RUBBER_NAMES.get(key, "as given by the scene")


def rubber_label(scene, name=None):
    """The caption line naming a figure's rubber: the parameter set and its G, G*, ε0 (and B/ω)."""
    r = scene["rubber"]
    name = rubber_set(scene) if name is None else name
    return (
        f"rubber: {name}, G = {r['shear_modulus']:g} MPa, G* = {r['viscous_shear_modulus']:.4g} MPa, "
        f"ε0 = {r['epsilon0']:.4g}, B/ω = {r['b_over_omega']:.4g} MPa⁻²"
    )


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

"""Sweeps: one scene solved at every point of a Cartesian product of field values (``skroll sweep``).

Every point gets its own directory ``out/<point>/`` (named by its varied values and a short hash of
its resolved scene and mode, e.g. ``operation.load=6000__drum.radius=inf__3f2a9c01de``, see
:func:`skroll.studies.points.point_dir_name`: two sweeps of different base scenes into one ``out`` never
share a point directory) with ``results.json``, ``scene.toml`` (the resolved scene:
``skroll roll out/<point>/scene.toml`` reproduces the point) and, with keep_fields, ``fields.vtu``
(its SHA-256 recorded in results.json under ``files``).  ``out/sweep.csv`` has one row per finished
point (see :data:`skroll.studies.points.CSV_COLUMNS`); it is rewritten atomically after every point, so a
killed sweep leaves a whole table of what is done.

- One sweep at a time per output directory: ``out/.skroll-sweep.lock`` (pid, host name, start
  time; created with O_CREAT|O_EXCL) is held while the sweep runs and removed when it ends, also on
  an exception.  A second sweep into the directory stops at once with a SweepError naming the
  holder; the lock of a dead process on this host is taken over.
- Parallel: points run in local processes (``concurrent.futures.ProcessPoolExecutor``, ``jobs``,
  default ``os.cpu_count()``), or on a Dask distributed cluster (``scheduler``; optional extra
  ``skroll[dask]``).  A local worker dies with its parent (a watchdog thread on the parent pid):
  a killed sweep leaves no worker behind.
- Resumable: a point whose directory holds a whole, parseable ``results.json`` of the identical
  resolved scene and mode (compared through :func:`skroll.studies.points.scene_hash`), converged, and (with
  keep_fields) a ``fields.vtu`` of the recorded checksum is read back, not solved again; the row's
  ``solved`` column is 0 for it.  Anything else (missing, truncated or foreign files, a result kept
  unconverged) is solved again.
- Failure-tolerant: a point that raises (a ``ScopeError``, a rolling solve that does not
  converge, anything) is recorded with status ``failed``, its error in the CSV and in
  ``out/<point>/error.txt``; the other points go on.  A failed point is tried again by the
  next run.
- Bounded: more than ``max_points`` points (default :data:`skroll.studies.points.MAX_POINTS`) are refused
  before anything runs.
- Progress: one line per finished point on a stream (stderr by default): done, failed, remaining,
  elapsed, ETA.

:func:`run_sweep` returns the rows (dicts, with the point's summary under ``"summary"``).
"""

import concurrent.futures as cf
import contextlib
import hashlib
import json
import math
import os
import sys
import time
import traceback
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..checks.size import available_memory_bytes, check_size
from ..numerics.active_set import extrapolated
from ..numerics.discretize import GEOMETRY
from ..output import jsonable, write_results, write_text_atomic
from ..scene import as_scene, scene_to_toml
from .points import MAX_POINTS, SweepError, expand, point_dir_name, point_name, scene_hash, write_csv
from .processes import output_lock, process_pool

MODES = ("roll", "static")
#: most points per warm-started chain: a sweep's chains run in parallel, each point of a chain starts
#: from the one before (docs/numerics.md#warm-starts)
CHAIN_LENGTH = 4
#: the farthest a chain's secant predictor extrapolates, in steps of the last one (docs/numerics.md#warm-starts)
MAX_EXTRAPOLATION = 2.0


def _row_values(summary, mode):
    rolling = summary.get("rolling", {})
    solver = summary.get("solver", {})
    return {
        **_error_values(summary.get("error_estimate")),
        "load_N": summary.get("load_N"),
        "approach_mm": summary.get("approach_mm"),
        "F_R": rolling.get("rolling_resistance_N"),
        "F_R_drum": rolling.get("rolling_resistance_drum_N"),
        "coefficient": rolling.get("coefficient"),
        "energy_balance_error": rolling.get("energy_balance_error"),
        "iterations": solver.get("iterations"),
        "wall_time_s": solver.get("wall_time_s"),
    }


def _error_values(e):
    """The error columns of sweep.csv from a point's error_estimate (all None without one)."""
    if not e:
        return {}
    q = e.get("quantities", {}).get("rolling_resistance_N", {})
    return {
        "accuracy_target": e.get("target"),
        "F_R_error_estimate": e.get("estimate_N"),
        "F_R_relative_error_estimate": e.get("relative_estimate"),
        "F_R_extrapolated": q.get("extrapolated"),
        "error_method": q.get("method"),
        "accuracy_met": int(bool(e.get("met"))),
        "accuracy_mesh": "x".join(str(c) for c in e["rungs"][-1]) if e.get("rungs") else None,
    }


def _accurate(scene, mode):
    """Whether the point is solved on the ladder of skroll.studies.accuracy (roll with accuracy.target > 0)."""
    return mode == "roll" and scene["accuracy"]["target"] > 0


def _requested_scene(summary):
    """The scene a results.json answers: the requested one of a ladder (error_estimate), else its own."""
    return (summary.get("error_estimate") or {}).get("requested_scene") or summary["scene"]


def _status(summary):
    if summary.get("converged", False):
        return "ok", ""
    return "failed", f"not converged: {summary.get('reason', 'unknown reason')}"


def solve_point(scene, mode, point_dir=None, keep_fields=False):
    """Solve one scene; write its files into point_dir (if given); return a row dict.

    Never raises for a failing solve: the exception is caught and reported in the row
    (``status = "failed"``, ``error``) and in ``point_dir/error.txt``.
    """
    return _solve_point(scene, mode, point_dir, keep_fields)[0]


def solve_chain(args):
    """Solve a chain of neighbouring points in order, each started from the one before (its rows).

    args: a list of :func:`solve_point` argument tuples.  A point whose predecessor failed, or of
    another geometry, starts from rest; one on the line through its two predecessors starts from
    their secant prediction.  Every warm solve converges to the cold answer (to the rolling
    tolerance) or is redone cold by the solver itself.
    """
    rows, solved = [], []  # (scene, result) of the chain's last points, while they succeed
    for a in args:
        row, result = _solve_point(*a, start=_predicted_start(solved, a[0], a[1]))
        rows.append(row)
        solved = [] if result is None else [*solved[-1:], (a[0], result)]
    return rows


def _predicted_start(solved, scene, mode="roll"):
    """The start of the next point of a chain: the last result, moved on along the line through the last two
    when the three scenes lie on one line in their numeric fields (``active_set.extrapolated``), in free
    rolling with adhesion.

    Else the last result itself.  A static solve takes only the contact set of its start.  With friction
    the stick/slip partition is kinked in the varied value: on the μ = 1 F2(κ) curve predicted starts
    took 45 and 42 iterations at κ = −0.04, −0.03 against 32 and 17.  A driven, braked or steered patch
    in adhesion has a bistable exit point: on the F2(κ) curve predicted starts settled on its other
    state, F2 1 % apart at κ = 0.04.
    """
    if not solved:
        return None
    last = solved[-1][1]
    op = scene["operation"]
    free = math.isinf(scene["contact"]["friction_coefficient"]) and op["drive"] == "free" and op["slip_angle"] == 0
    ratio = _step_ratio(*(sc for sc, _ in solved), scene) if len(solved) == 2 and free and mode == "roll" else None
    before = solved[0][1]
    if ratio is None or not (before["converged"] and last["converged"]) or before.start is None or last.start is None:
        return last
    return replace(last, start=extrapolated(before.start, last.start, ratio))


def _step_ratio(a, b, c):
    """r with c − b = r (b − a) in every field of the three scenes (0 < r ≤ MAX_EXTRAPOLATION), else None."""
    ratios = []
    for section, fields in c.items():
        for key, vc in fields.items():
            va, vb = a[section][key], b[section][key]
            if va == vb == vc:
                continue
            if not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in (va, vb, vc)
            ):
                return None
            if vb == va:
                return None
            ratios.append((vc - vb) / (vb - va))
    if not ratios or not 0 < ratios[0] <= MAX_EXTRAPOLATION or max(ratios) - min(ratios) > 1e-9 * abs(ratios[0]):
        return None
    return ratios[0]


def chains(points, scenes, todo, mode, length=None):
    """The indices todo ordered into chains of nearest neighbours, each at most ``length`` long.

    Points are grouped by geometry (a warm start needs the same mesh); inside a group a greedy
    nearest-neighbour path through the varied values (each scaled by its range) starting from the
    first point in point order, cut into pieces of ``length`` (default: the group spread over this
    machine's cores, at most :data:`CHAIN_LENGTH`, at least 2).  The chains depend on the points and
    the machine only, never on the number of jobs, so a sweep's results are the same whatever ``jobs``.
    """
    groups = {}
    for i in todo:
        key = json.dumps([scenes[i][s] for s in GEOMETRY] + [scenes[i]["contact"]["quadrature"], mode], default=str)
        groups.setdefault(key, []).append(i)
    out = []
    for members in groups.values():
        path = _nearest_neighbour_path([_coordinates(points[i]) for i in members])
        ordered = [members[k] for k in path]
        n = length or min(CHAIN_LENGTH, max(2, math.ceil(len(ordered) / (os.cpu_count() or 1))))
        out += [ordered[k : k + n] for k in range(0, len(ordered), n)]
    return out


def _coordinates(point):
    return [v if isinstance(v, (int, float)) and not isinstance(v, bool) else hash(str(v)) for v in point.values()]


def _nearest_neighbour_path(coords):
    """Order of a greedy nearest-neighbour path through coords (rows), from the first; values scaled by range."""
    x = np.array(coords, dtype=float).reshape(len(coords), -1)
    for j in range(x.shape[1]):
        col, finite = x[:, j], np.isfinite(x[:, j])
        lo, hi = (col[finite].min(), col[finite].max()) if finite.any() else (0.0, 0.0)
        col[~finite] = 2 * hi - lo + 1.0  # inf (a flat road, say) after the largest finite value
        span = col.max() - col.min()
        x[:, j] = (col - col.min()) / span if span > 0 else 0.0
    order, left = [0], list(range(1, len(x)))
    while left:
        d = np.abs(x[left] - x[order[-1]]).sum(axis=1)
        order.append(left.pop(int(np.argmin(d))))
    return order


def _solve_point(scene, mode, point_dir=None, keep_fields=False, start=None):
    """(row, the result to warm-start from, or None) of :func:`solve_point`, the solve started from ``start``."""
    t0 = time.perf_counter()
    row = {"status": "ok", "error": "", "solved": 1, "summary": None}
    out = Path(point_dir) if point_dir is not None else None
    try:
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            write_text_atomic(out / "scene.toml", scene_to_toml(scene))
            for stale in ("error.txt", "results.json"):
                (out / stale).unlink(missing_ok=True)
        if _accurate(scene, mode):  # the ladder of meshes (not warm-started from the chain)
            from .accuracy import solve_accurate

            result = solve_accurate(scene)
        elif mode == "roll":
            from ..rolling import solve_rolling

            result = solve_rolling(scene, start=start)
        elif mode == "static":
            from ..static import solve_static

            result = solve_static(scene, start=start)
        else:
            raise SweepError(f"mode {mode!r}: must be one of {', '.join(MODES)}")
        summary = jsonable(result.summary)
        if out is not None:
            write_results(result, out)
            if keep_fields:
                summary["files"] = {"fields.vtu": _file_record(out / "fields.vtu")}
            else:
                (out / "fields.vtu").unlink(missing_ok=True)
            # written last and atomically: a results.json that parses marks a whole point
            write_text_atomic(out / "results.json", json.dumps(summary, indent=2) + "\n")
        row["summary"] = summary
        row.update(_row_values(summary, mode))
        row["status"], row["error"] = _status(summary)
    except Exception as exc:  # noqa: BLE001 - a failed point is recorded, the sweep goes on
        row["status"] = "failed"
        row["error"] = f"{type(exc).__name__}: {exc}"
        row["wall_time_s"] = time.perf_counter() - t0
        if out is not None:
            try:
                write_text_atomic(out / "error.txt", row["error"] + "\n\n" + traceback.format_exc())
            except OSError:
                pass
        return row, None
    # a ladder's finest rung is another mesh than the scene's: the next point of the chain starts cold;
    # the result, not only its .start: a slip-ratio solve goes on from its neighbour's κ and R_e
    return row, None if _accurate(scene, mode) else result


def _sha256(path):
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for block in iter(lambda: file.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _file_record(path):
    return {"sha256": _sha256(path), "bytes": Path(path).stat().st_size}


def _lost(exc):
    """The row of a point whose worker raised instead of returning a row."""
    return {"status": "failed", "error": f"{type(exc).__name__}: {exc}", "solved": 1, "summary": None}


def _ensure_local_files(point_dir, row, scene):
    """A remote Dask worker may not share our file system: write results.json (and scene.toml or
    error.txt) here from the returned row if they are missing, so that resume works.  fields.vtu is
    only where the worker wrote it."""
    point_dir = Path(point_dir)
    point_dir.mkdir(parents=True, exist_ok=True)
    if not (point_dir / "scene.toml").exists():
        write_text_atomic(point_dir / "scene.toml", scene_to_toml(scene))
    if row.get("summary") is not None and not (point_dir / "results.json").exists():
        write_text_atomic(point_dir / "results.json", json.dumps(jsonable(row["summary"]), indent=2) + "\n")
    if row.get("summary") is None and not (point_dir / "error.txt").exists():
        write_text_atomic(point_dir / "error.txt", row.get("error", "") + "\n")


def _reuse(point_dir, digest, mode, keep_fields=False):
    """The row of a point already solved, whole and converged, for the identical scene, or None.

    None (solve it again) if results.json is missing, unparsable or truncated, of another scene or
    mode, marked ``"converged": false``, or, with keep_fields, if fields.vtu is missing or its
    SHA-256 is not the one results.json records.
    """
    point_dir = Path(point_dir)
    path = point_dir / "results.json"
    if not path.is_file():
        return None
    try:
        summary = json.loads(path.read_text())
        if scene_hash(_requested_scene(summary), mode) != digest:
            return None
        expected = "rolling" if mode == "roll" else "static"
        if summary.get("mode") != expected or summary.get("converged") is not True:
            return None
        if keep_fields:
            record = summary["files"]["fields.vtu"]
            if _sha256(point_dir / "fields.vtu") != record["sha256"]:
                return None
    except (OSError, ValueError, KeyError, TypeError):
        return None
    row = {"solved": 0, "summary": summary}
    row.update(_row_values(summary, mode))
    row["status"], row["error"] = _status(summary)
    return row


# ----------------------------------------------------------------------------- the sweep


class _Progress:
    def __init__(self, total, stream):
        self.total, self.stream = total, stream
        self.done = self.failed = self.solved = 0
        self.start = time.perf_counter()

    def update(self, row, name):
        self.done += row["status"] == "ok"
        self.failed += row["status"] != "ok"
        self.solved += row["solved"]
        finished = self.done + self.failed
        remaining = self.total - finished
        elapsed = time.perf_counter() - self.start
        if remaining == 0:
            eta = "0s"
        elif self.solved:
            eta = f"{elapsed / self.solved * remaining:.0f}s"
        else:
            eta = "?"
        what = "reused" if not row["solved"] else row["status"]
        if self.stream is not None:
            print(
                f"[sweep] {finished}/{self.total} {name}: {what} | done {self.done}, failed {self.failed}, "
                f"remaining {remaining} | elapsed {elapsed:.0f}s, ETA {eta}",
                file=self.stream,
                flush=True,
            )


def _dask_client(scheduler):
    try:
        from dask.distributed import Client
    except ImportError as exc:
        raise SweepError("--scheduler needs dask.distributed: pip install 'skroll[dask]'") from exc
    if isinstance(scheduler, Client):
        return scheduler, False
    return Client(scheduler), True  # an address, or a cluster object (LocalCluster, ...)


class _Rows:
    """The rows of the sweep's points, in point order, filled in as the points finish (with a progress line)."""

    def __init__(self, points, names, scenes, labels, tracker, csv_path=None):
        self.points, self.names, self.scenes, self.labels = points, names, scenes, labels
        self.tracker = tracker
        self.rows = [None] * len(points)
        self.csv_path = csv_path
        self.live = False  # rewrite sweep.csv after every finished point (after the reused ones)

    def write_csv(self):
        """sweep.csv of the points finished so far (atomically: always a whole table)."""
        if self.csv_path is not None:
            write_csv(self.rows, self.names, self.csv_path)

    def finish(self, i, row):
        """Record point i's row (reused, solved or lost): its varied values, name and resolved scene around it."""
        row = {
            **{n: self.points[i].get(n) for n in self.names},
            "point": self.labels[i],
            **row,
            "scene": self.scenes[i],
        }
        self.rows[i] = row
        if self.live:
            self.write_csv()
        self.tracker.update(row, self.labels[i])


def run_sweep(
    base_scene,
    variations,
    mode="roll",
    jobs=None,
    out=None,
    scheduler=None,
    keep_fields=False,
    progress=True,
    executor=None,
    max_points=MAX_POINTS,
    force=False,
    accuracy=None,
):
    """Solve base_scene at every point of the Cartesian product of variations.

    base_scene : a scene dict, a TOML path or None (the paper's scene), see :func:`skroll.scene.as_scene`.
    variations : ``{"operation.load": [6000, 8000], "drum.radius": [1000, inf]}`` or a list of
        (field, values) pairs (Cartesian product, first field slowest), or a list of explicit
        point dicts ``[{"operation.load": 6000}, ...]``.
    mode : ``"roll"`` (free rolling) or ``"static"`` (immovable tire).
    jobs : local worker processes (default ``os.cpu_count()``; 1 runs in this process).
    out : directory for the point directories and sweep.csv; None keeps everything in memory
        (no resume).
    scheduler : a Dask scheduler address, ``dask.distributed.Client`` or cluster object: run the
        points there instead of local processes.
    keep_fields : also write each point's fields.vtu.
    progress : print a progress line per finished point to stderr (False: silent; or a stream).
    executor : an open ``concurrent.futures.Executor`` to run the points on (reused across
        sweeps, e.g. by the calibration; see ``processes.process_pool``) instead of a new pool.
    max_points : refuse (SweepError, before anything runs) a sweep of more points; None: no cap.
    force : do not refuse points whose mesh the size guard (``skroll.checks.size``) finds too large for
        this machine's memory shared by the jobs (SizeError, before anything runs).
    accuracy : relative error of F_R wanted at every point (sets accuracy.target of the base
        scene; mode "roll" only): each point is solved on the ladder of :mod:`skroll.studies.accuracy`
        (not warm-started from its chain predecessor) and its row gets the error columns
        (``F_R_error_estimate``, ``F_R_extrapolated``, ``error_method``, ...).  None: the scene's
        own accuracy.target (0 by default: one solve per point, the error columns empty).

    Raises SweepError if another sweep holds out's lock (see the module docstring).

    Returns one row dict per point, in point order: the varied values (keys = field names),
    ``point`` (directory name, with the scene hash), ``status`` ("ok"/"failed"), ``error``, ``solved`` (1 if solved
    in this call, 0 if read back from a previous run), the numbers of :data:`skroll.studies.points.CSV_COLUMNS`,
    ``scene`` (resolved) and ``summary`` (the results.json content, None for a failed point).
    """
    if mode not in MODES:
        raise SweepError(f"mode {mode!r}: must be one of {', '.join(MODES)}")
    base_scene = as_scene(base_scene)
    if accuracy is not None:
        if mode != "roll":
            raise SweepError("accuracy: only for mode roll (the ladder solves free rolling)")
        base_scene = as_scene(base_scene, {"accuracy.target": float(accuracy)})
    points, names, scenes, labels = _plan(base_scene, variations, mode, max_points)
    if not force and scheduler is None:
        _check_sizes(scenes, mode, jobs)
    out = Path(out) if out is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    stream = sys.stderr if progress is True else (progress or None)
    csv_path = out / "sweep.csv" if out is not None else None
    collected = _Rows(points, names, scenes, labels, _Progress(len(points), stream), csv_path)
    with output_lock(out) if out is not None else contextlib.nullcontext():
        todo = _reuse_solved(collected, mode, out, keep_fields)
        collected.write_csv()
        collected.live = True
        todo = chains(points, scenes, todo, mode)
        args = [[(scenes[i], mode, str(out / labels[i]) if out else None, keep_fields) for i in c] for c in todo]
        if not todo:
            pass
        elif scheduler is not None:
            _run_on_dask(scheduler, todo, args, collected, out)
        else:
            _run_locally(todo, args, collected.finish, jobs, executor)
    return collected.rows


def _check_sizes(scenes, mode, jobs):
    """SizeError before anything runs if a point's mesh does not fit its share of this machine's memory."""
    available = available_memory_bytes()
    if available is None:
        return
    share = available / max(1, min(jobs or os.cpu_count() or 1, len(scenes)))
    for scene in {scene_hash(s, "mesh"): s for s in scenes}.values():  # one check per distinct scene
        check_size(scene, mode="static" if mode == "static" else "roll", available=share)


def _plan(base_scene, variations, mode, max_points=MAX_POINTS):
    """(points, varied field names, resolved scenes, point directory names); a SceneError or
    SweepError before anything runs."""
    points, names = expand(variations, max_points)
    scenes = [as_scene(base_scene, p) for p in points]  # SceneError before anything runs
    if len({point_name(p) for p in points}) != len(points):
        raise SweepError("two points of the sweep have the same values")
    labels = [point_dir_name(p, s, mode) for p, s in zip(points, scenes)]
    return points, names, scenes, labels


def _reuse_solved(rows, mode, out, keep_fields=False):
    """Finish every point already solved (whole) in out for its identical scene; returns the indices of the others."""
    todo = []
    for i, scene in enumerate(rows.scenes):
        reused = _reuse(out / rows.labels[i], scene_hash(scene, mode), mode, keep_fields) if out is not None else None
        if reused is not None:
            rows.finish(i, reused)
        else:
            todo.append(i)
    return todo


def _run_on_dask(scheduler, todo, args, rows, out):
    """Solve the chains todo on a Dask cluster; write their files here too if the workers are remote."""
    client, owned = _dask_client(scheduler)
    try:
        from dask.distributed import as_completed

        futures = {
            client.submit(solve_chain, a, pure=False, key=f"skroll-{rows.labels[c[0]]}-{time.time_ns()}"): c
            for c, a in zip(todo, args)
        }
        for future in as_completed(futures):
            chain = futures[future]
            for i, row in zip(chain, _chain_rows(future, len(chain))):
                if out is not None:
                    _ensure_local_files(out / rows.labels[i], row, rows.scenes[i])
                rows.finish(i, row)
    finally:
        if owned:
            client.close()


def _chain_rows(future, n):
    try:
        return future.result()
    except Exception as exc:  # noqa: BLE001 - a lost or crashed worker: record its points and go on
        return [_lost(exc)] * n


def _run_locally(todo, args, finish, jobs, executor):
    """Solve the chains todo on the executor, in this process (one job) or on a new pool of jobs processes."""
    jobs = jobs or os.cpu_count() or 1
    jobs = max(1, min(jobs, len(todo)))
    if executor is not None:
        _run_on(executor, todo, args, finish)
    elif jobs == 1:
        for chain, a in zip(todo, args):
            for i, row in zip(chain, solve_chain(a)):
                finish(i, row)
    else:
        with process_pool(jobs) as pool:
            _run_on(pool, todo, args, finish)


def _run_on(pool, todo, args, finish):
    futures = {pool.submit(solve_chain, a): c for c, a in zip(todo, args)}
    for future in cf.as_completed(futures):
        chain = futures[future]
        for i, row in zip(chain, _chain_rows(future, len(chain))):
            finish(i, row)

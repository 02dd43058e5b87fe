"""Sweeps: one scene solved at every point of a Cartesian product of field values (``skroll sweep``).

Every point gets its own directory ``out/<point>/`` (named by its varied values, e.g.
``operation.load=6000__drum.radius=inf``, see :func:`skroll.points.point_name`) with ``results.json``,
``scene.toml`` (the resolved scene: ``skroll roll out/<point>/scene.toml`` reproduces the point) and,
with keep_fields, ``fields.vtu``.  ``out/sweep.csv`` has one row per point (see
:data:`skroll.points.CSV_COLUMNS`).

- Parallel: points run in local processes (``concurrent.futures.ProcessPoolExecutor``, ``jobs``,
  default ``os.cpu_count()``), or on a Dask distributed cluster (``scheduler``; optional extra
  ``skroll[dask]``).
- Resumable: a point whose directory already holds a ``results.json`` of the identical resolved
  scene and mode (compared through :func:`skroll.points.scene_hash`) is read back, not solved again;
  the row's ``solved`` column is 0 for it.
- Failure-tolerant: a point that raises (a ``ScopeError``, a rolling solve that does not
  converge, anything) is recorded with status ``failed``, its error in the CSV and in
  ``out/<point>/error.txt``; the other points go on.  A failed point is tried again by the
  next run.
- Progress: one line per finished point on a stream (stderr by default): done, failed, remaining,
  elapsed, ETA.

:func:`run_sweep` returns the rows (dicts, with the point's summary under ``"summary"``).
"""

import concurrent.futures as cf
import json
import multiprocessing
import os
import sys
import time
import traceback
from pathlib import Path

from .output import jsonable, write_json, write_results
from .points import SweepError, expand, point_name, scene_hash, write_csv
from .scene import as_scene, scene_to_toml

MODES = ("roll", "static")
_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


# ----------------------------------------------------------------------------- one point


def _limit_threads(threads):
    """Worker initializer: one point per process, so cap each process's BLAS/OpenMP threads."""
    for var in _THREAD_VARIABLES:
        os.environ.setdefault(var, str(threads))


def _row_values(summary, mode):
    rolling = summary.get("rolling", {})
    solver = summary.get("solver", {})
    return {
        "load_N": summary.get("load_N"),
        "approach_mm": summary.get("approach_mm"),
        "F_R": rolling.get("rolling_resistance_N"),
        "F_R_drum": rolling.get("rolling_resistance_drum_N"),
        "coefficient": rolling.get("coefficient"),
        "energy_balance_error": rolling.get("energy_balance_error"),
        "iterations": solver.get("iterations"),
        "wall_time_s": solver.get("wall_time_s"),
    }


def _status(summary):
    if summary.get("converged", False):
        return "ok", ""
    return "failed", f"not converged: {summary.get('reason', 'unknown reason')}"


def solve_point(scene, mode, point_dir=None, keep_fields=False):
    """Solve one scene; write its files into point_dir (if given); return a row dict.

    Never raises for a failing solve: the exception is caught and reported in the row
    (``status = "failed"``, ``error``) and in ``point_dir/error.txt``.
    """
    t0 = time.perf_counter()
    row = {"status": "ok", "error": "", "solved": 1, "summary": None}
    out = Path(point_dir) if point_dir is not None else None
    try:
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            (out / "scene.toml").write_text(scene_to_toml(scene))
            for stale in ("error.txt", "results.json"):
                (out / stale).unlink(missing_ok=True)
        if mode == "roll":
            from .rolling import solve_rolling

            result = solve_rolling(scene)
        elif mode == "static":
            from .static import solve_static

            result = solve_static(scene)
        else:
            raise SweepError(f"mode {mode!r}: must be one of {', '.join(MODES)}")
        summary = jsonable(result.summary)
        if out is not None:
            write_results(result, out)
            if not keep_fields:
                (out / "fields.vtu").unlink(missing_ok=True)
        row["summary"] = summary
        row.update(_row_values(summary, mode))
        row["status"], row["error"] = _status(summary)
    except Exception as exc:  # noqa: BLE001 - a failed point is recorded, the sweep goes on
        row["status"] = "failed"
        row["error"] = f"{type(exc).__name__}: {exc}"
        row["wall_time_s"] = time.perf_counter() - t0
        if out is not None:
            try:
                (out / "error.txt").write_text(row["error"] + "\n\n" + traceback.format_exc())
            except OSError:
                pass
    return row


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
        (point_dir / "scene.toml").write_text(scene_to_toml(scene))
    if row.get("summary") is not None and not (point_dir / "results.json").exists():
        write_json(point_dir / "results.json", row["summary"])
    if row.get("summary") is None and not (point_dir / "error.txt").exists():
        (point_dir / "error.txt").write_text(row.get("error", "") + "\n")


def _reuse(point_dir, digest, mode):
    """The row of a point already solved for the identical scene, or None."""
    path = Path(point_dir) / "results.json"
    if not path.is_file():
        return None
    try:
        summary = json.loads(path.read_text())
        if scene_hash(summary["scene"], mode) != digest:
            return None
        expected = "rolling" if mode == "roll" else "static"
        if summary.get("mode") != expected:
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

    def __init__(self, points, names, scenes, labels, tracker):
        self.points, self.names, self.scenes, self.labels = points, names, scenes, labels
        self.tracker = tracker
        self.rows = [None] * len(points)

    def finish(self, i, row):
        """Record point i's row (reused, solved or lost): its varied values, name and resolved scene around it."""
        row = {
            **{n: self.points[i].get(n) for n in self.names},
            "point": self.labels[i],
            **row,
            "scene": self.scenes[i],
        }
        self.rows[i] = row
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
        sweeps, e.g. by the calibration; see :func:`process_pool`) instead of a new pool.

    Returns one row dict per point, in point order: the varied values (keys = field names),
    ``point`` (directory name), ``status`` ("ok"/"failed"), ``error``, ``solved`` (1 if solved
    in this call, 0 if read back from a previous run), the numbers of :data:`skroll.points.CSV_COLUMNS`,
    ``scene`` (resolved) and ``summary`` (the results.json content, None for a failed point).
    """
    if mode not in MODES:
        raise SweepError(f"mode {mode!r}: must be one of {', '.join(MODES)}")
    points, names, scenes, labels = _plan(as_scene(base_scene), variations)
    out = Path(out) if out is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    stream = sys.stderr if progress is True else (progress or None)
    collected = _Rows(points, names, scenes, labels, _Progress(len(points), stream))
    todo = _reuse_solved(collected, mode, out)
    args = [(scenes[i], mode, str(out / labels[i]) if out is not None else None, keep_fields) for i in todo]
    if not todo:
        pass
    elif scheduler is not None:
        _run_on_dask(scheduler, todo, args, collected, out)
    else:
        _run_locally(todo, args, collected.finish, jobs, executor)
    if out is not None:
        write_csv(collected.rows, names, out / "sweep.csv")
    return collected.rows


def _plan(base_scene, variations):
    """(points, varied field names, resolved scenes, point names); a SceneError or SweepError before anything runs."""
    points, names = expand(variations)
    scenes = [as_scene(base_scene, p) for p in points]  # SceneError before anything runs
    labels = [point_name(p) for p in points]
    if len(set(labels)) != len(labels):
        raise SweepError("two points of the sweep have the same values")
    return points, names, scenes, labels


def _reuse_solved(rows, mode, out):
    """Finish every point already solved in out for its identical scene; returns the indices of the others."""
    todo = []
    for i, scene in enumerate(rows.scenes):
        reused = _reuse(out / rows.labels[i], scene_hash(scene, mode), mode) if out is not None else None
        if reused is not None:
            rows.finish(i, reused)
        else:
            todo.append(i)
    return todo


def _run_on_dask(scheduler, todo, args, rows, out):
    """Solve the points todo on a Dask cluster; write their files here too if the workers are remote."""
    client, owned = _dask_client(scheduler)
    try:
        from dask.distributed import as_completed

        futures = {
            client.submit(solve_point, *a, pure=False, key=f"skroll-{rows.labels[i]}-{time.time_ns()}"): i
            for i, a in zip(todo, args)
        }
        for future in as_completed(futures):
            i = futures[future]
            try:
                row = future.result()
            except Exception as exc:  # noqa: BLE001 - a lost worker, say: record and go on
                row = _lost(exc)
            if out is not None:
                _ensure_local_files(out / rows.labels[i], row, rows.scenes[i])
            rows.finish(i, row)
    finally:
        if owned:
            client.close()


def _run_locally(todo, args, finish, jobs, executor):
    """Solve the points todo on the executor, in this process (one job) or on a new pool of jobs processes."""
    jobs = jobs or os.cpu_count() or 1
    jobs = max(1, min(jobs, len(todo)))
    if executor is not None:
        _run_on(executor, todo, args, finish)
    elif jobs == 1:
        for i, a in zip(todo, args):
            finish(i, solve_point(*a))
    else:
        with process_pool(jobs) as pool:
            _run_on(pool, todo, args, finish)


def process_pool(jobs=None):
    """A pool of ``jobs`` local worker processes (spawned; BLAS threads capped at cores / jobs)."""
    jobs = jobs or os.cpu_count() or 1
    threads = max(1, (os.cpu_count() or 1) // jobs)
    return cf.ProcessPoolExecutor(
        max_workers=jobs,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_limit_threads,
        initargs=(threads,),
    )


def _run_on(pool, todo, args, finish):
    futures = {pool.submit(solve_point, *a): i for i, a in zip(todo, args)}
    for future in cf.as_completed(futures):
        i = futures[future]
        try:
            row = future.result()
        except Exception as exc:  # noqa: BLE001 - a crashed worker process
            row = _lost(exc)
        finish(i, row)

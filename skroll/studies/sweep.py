"""Sweeps: one scene solved at every point of a Cartesian product of field values (``skroll sweep``).

Every point gets its own directory ``out/<point>/`` (named by its varied values and a short hash of
its resolved scene and mode, e.g. ``operation.load=6000__drum.radius=inf__3f2a9c01de``, see
:func:`skroll.studies.points.point_dir_name`: two sweeps of different base scenes into one ``out`` never
share a point directory) with ``results.json``, ``scene.toml`` (the resolved scene:
``skroll roll out/<point>/scene.toml`` reproduces the point) and, with keep_fields, ``fields.vtu``
(its SHA-256 recorded in results.json under ``files``).  ``out/sweep.csv`` has one row per finished
point (see :data:`skroll.studies.points.CSV_COLUMNS`); it is rewritten atomically after every point, so a
killed sweep leaves a whole table of what is done.

- One run at a time per output directory: ``out/.skroll.lock`` (pid, host name, start time,
  command; created with O_CREAT|O_EXCL, :func:`skroll.studies.processes.output_lock`) is held while
  the sweep runs and removed when it ends, also on an exception.  A second sweep (or any skroll
  command) into the directory stops at once with an OutputBusy (a SweepError) naming the holder;
  the lock of a dead process on this host is taken over, and the temporary files dead runs left in
  out and its point directories are removed.
- Parallel: points run in local processes (``concurrent.futures.ProcessPoolExecutor``, ``jobs``,
  default ``os.cpu_count()``), or on a Dask distributed cluster (``scheduler``; optional extra
  ``skroll[dask]``).  A local worker dies with its parent (a watchdog thread on the parent pid):
  a killed sweep leaves no worker behind.
- Resumable: a point whose directory holds a whole, parseable ``results.json`` whose checksum
  matches its content (:func:`skroll.output.checksum_ok`), of the identical resolved scene and
  mode (compared through :func:`skroll.studies.points.scene_hash`), converged, and (with
  keep_fields) a ``fields.vtu`` of the recorded checksum is read back, not solved again; the row's
  ``solved`` column is 0 for it.  Anything else (missing, truncated, altered or foreign files, a
  result kept unconverged) is solved again.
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

import contextlib
import os
import sys

from ..checks.size import available_memory_bytes, check_size
from ..output import prepare_out_dir
from ..scene import as_scene
from .chains import CHAIN_LENGTH, MAX_EXTRAPOLATION, chains
from .points import MAX_POINTS, SweepError, expand, point_dir_name, point_name, scene_hash
from .processes import output_lock
from .progress import _Progress, _Rows
from .runners import _run_locally, _run_on_dask, check_arguments
from .solving import MODES, solve_chain, solve_point
from .store import _reuse

#: the public names of the sweep modules, importable from here
__all__ = ["CHAIN_LENGTH", "MAX_EXTRAPOLATION", "MODES", "chains", "run_sweep", "solve_chain", "solve_point"]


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

    Raises OutputBusy (a SweepError) if another run holds out's lock, OutputError if out is unusable.

    Returns one row dict per point, in point order: the varied values (keys = field names),
    ``point`` (directory name, with the scene hash), ``status`` ("ok"/"failed"), ``error``, ``solved`` (1 if solved
    in this call, 0 if read back from a previous run), the numbers of :data:`skroll.studies.points.CSV_COLUMNS`,
    ``scene`` (resolved) and ``summary`` (the results.json content, None for a failed point).
    """
    base_scene = _checked_base_scene(base_scene, variations, mode, jobs, out, max_points, accuracy)
    points, names, scenes, labels = _plan(base_scene, variations, mode, max_points)
    if not force and scheduler is None:
        _check_sizes(scenes, mode, jobs)
    out = _out_dir(out)
    stream = sys.stderr if progress is True else (progress or None)
    csv_path = out / "sweep.csv" if out is not None else None
    collected = _Rows(points, names, scenes, labels, _Progress(len(points), stream), csv_path)
    with output_lock(out) if out is not None else contextlib.nullcontext():
        todo = _reuse_solved(collected, mode, out, keep_fields)
        collected.write_csv()
        collected.live = True
        _solve_chains(collected, chains(points, scenes, todo, mode), mode, out, keep_fields, scheduler, jobs, executor)
    return collected.rows


def _checked_base_scene(base_scene, variations, mode, jobs, out, max_points, accuracy):
    """run_sweep's base scene (:func:`_base_scene`) after its arguments' checks: a TypeError for an argument
    of another type, naming it (runners.check_arguments)."""
    check_arguments(
        "run_sweep", variations=(variations, "values"), jobs=(jobs, "int"), max_points=(max_points, "int"),
        accuracy=(accuracy, "number"), out=(out, "path"), mode=(mode, "text"),
    )  # fmt: skip
    return _base_scene(base_scene, mode, accuracy)


def _base_scene(base_scene, mode, accuracy=None):
    """The resolved base scene of a sweep in mode (with accuracy.target set from accuracy); a SweepError
    for an unknown mode or an accuracy outside mode roll."""
    if mode not in MODES:
        raise SweepError(f"mode {mode!r}: must be one of {', '.join(MODES)}")
    base_scene = as_scene(base_scene)
    if accuracy is not None:
        if mode != "roll":
            raise SweepError("accuracy: only for mode roll (the ladder solves free rolling)")
        base_scene = as_scene(base_scene, {"accuracy.target": float(accuracy)})
    return base_scene


def _out_dir(out):
    """The output directory as a Path, made and checked writable (None: in memory); an OutputError
    naming it if it cannot be (a file, a name too long, read-only, ...)."""
    return prepare_out_dir(out, outputs=()) if out is not None else None


def _solve_chains(rows, todo, mode, out, keep_fields, scheduler, jobs, executor):
    """Solve the chains todo (lists of point indices) on Dask or locally, each point finished into rows."""
    scenes, labels = rows.scenes, rows.labels
    args = [[(scenes[i], mode, str(out / labels[i]) if out else None, keep_fields) for i in c] for c in todo]
    if not todo:
        pass
    elif scheduler is not None:
        _run_on_dask(scheduler, todo, args, rows, out)
    else:
        _run_locally(todo, args, rows.finish, jobs, executor)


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
    seen = {}
    for p in points:
        if seen.setdefault(point_name(p), p) is not p:
            raise SweepError(
                f"two points of the sweep have the same values ({point_name(p)}): give each value of a --vary or "
                "--range once (a value twice in one list, or 1000 and 1e3)"
            )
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

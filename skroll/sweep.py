"""Sweeps: one scene solved at every point of a Cartesian product of field values.

Command line::

    skroll sweep [SCENE.toml] --vary operation.load=6000,8000,11500 --vary drum.radius=1000,inf
                 [--range operation.speed_kmh=30:70:5] [--set section.key=value ...]
                 [--mode roll|static] [--jobs N] [--out DIR] [--scheduler ADDRESS] [--no-fields]

Every point gets its own directory ``DIR/<point>/`` (named by its varied values, e.g.
``operation.load=6000__drum.radius=inf``) with ``results.json``, ``scene.toml`` (the resolved
scene: ``skroll roll DIR/<point>/scene.toml`` reproduces the point) and, unless
``--no-fields``, ``fields.vtu``.  ``DIR/sweep.csv`` has one row per point (see :data:`CSV_COLUMNS`).

- Parallel: points run in local processes (``concurrent.futures.ProcessPoolExecutor``, ``--jobs``,
  default ``os.cpu_count()``), or on a Dask distributed cluster with ``--scheduler ADDRESS``
  (optional extra ``skroll[dask]``).
- Resumable: a point whose directory already holds a ``results.json`` of the identical resolved
  scene and mode (compared through :func:`scene_hash`) is read back, not solved again; the
  row's ``solved`` column is 0 for it.
- Failure-tolerant: a point that raises (a ``ScopeError``, a rolling solve that does not
  converge, anything) is recorded with status ``failed``, its error in the CSV and in
  ``DIR/<point>/error.txt``; the other points go on.  A failed point is tried again by the
  next run.
- Progress: one line per finished point on stderr: done, failed, remaining, elapsed, ETA.

From Python, :func:`run_sweep` does the same and returns the rows (dicts, with the point's
summary under ``"summary"``).
"""

import argparse
import concurrent.futures as cf
import copy
import csv
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import sys
import time
import tomllib
import traceback
from pathlib import Path

from .scene import SCHEMA, SceneError, load_scene, scene_to_toml, validate

MODES = ("roll", "static")
#: columns of sweep.csv after the varied fields
CSV_COLUMNS = ["point", "status", "error", "solved", "load_N", "approach_mm", "F_R", "F_R_drum", "coefficient",
               "energy_balance_error", "iterations", "wall_time_s"]
_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


class SweepError(ValueError):
    """A malformed sweep specification (unknown field, empty list, bad range)."""


# ----------------------------------------------------------------------------- specification

def parse_value(text):
    """A value as the command line gives it: a TOML value (6000, 1e3, inf, true), else the bare text."""
    raw = text.strip()
    try:
        return tomllib.loads("v = " + raw)["v"]
    except tomllib.TOMLDecodeError:
        return raw


def _split_field(spec, option):
    name, sep, values = spec.partition("=")
    name = name.strip()
    if not sep or not values.strip():
        raise SweepError(f"{option} {spec!r}: expected section.key=values")
    _check_field(name, option)
    return name, values


def _check_field(name, option="--vary"):
    parts = name.split(".")
    if len(parts) != 2 or parts[0] not in SCHEMA or parts[1] not in SCHEMA[parts[0]]:
        raise SweepError(f"{option} {name}: unknown scene field (fields are section.key, see skroll/scene.py SCHEMA)")


def parse_vary(spec):
    """``"operation.load=6000,8000"`` -> ``("operation.load", [6000, 8000])``."""
    name, values = _split_field(spec, "--vary")
    out = [parse_value(v) for v in values.split(",") if v.strip()]
    if not out:
        raise SweepError(f"--vary {spec!r}: no values")
    return name, out


def parse_range(spec):
    """``"operation.speed_kmh=30:70:5"`` -> ``("operation.speed_kmh", [30, 35, ..., 70])`` (end included)."""
    name, values = _split_field(spec, "--range")
    parts = [parse_value(p) for p in values.split(":")]
    if len(parts) != 3 or not all(isinstance(p, (int, float)) and not isinstance(p, bool) for p in parts):
        raise SweepError(f"--range {spec!r}: expected section.key=start:stop:step with numbers")
    start, stop, step = parts
    if not (math.isfinite(start) and math.isfinite(stop) and math.isfinite(step)) or step == 0 \
            or (stop - start) * step < 0:
        raise SweepError(f"--range {spec!r}: the step must be finite, non-zero and lead from start to stop")
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    if all(isinstance(p, int) for p in parts):
        return name, [start + i * step for i in range(count)]
    return name, [round(start + i * step, 12) for i in range(count)]


def _normalise_variations(variations):
    """Points as a list of {field: value} dicts, in order, and the list of varied field names."""
    if variations is None:
        return [{}], []
    if isinstance(variations, dict):
        variations = list(variations.items())
    variations = list(variations)
    if variations and all(isinstance(v, dict) for v in variations):  # explicit points
        names = []
        for point in variations:
            for name in point:
                _check_field(name)
                if name not in names:
                    names.append(name)
        return [dict(p) for p in variations], names
    names, lists = [], []
    for name, values in variations:
        _check_field(name)
        if name in names:
            raise SweepError(f"{name} is varied twice")
        values = list(values)
        if not values:
            raise SweepError(f"{name}: no values to vary")
        names.append(name)
        lists.append(values)
    return [dict(zip(names, combo)) for combo in itertools.product(*lists)], names


def _format_value(value):
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        text = repr(value)
        return text[:-2] if text.endswith(".0") else text
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def point_name(point):
    """Directory name of a point: its varied values, e.g. ``operation.load=6000__drum.radius=inf``."""
    if not point:
        return "point"
    name = "__".join(f"{k}={_format_value(v)}" for k, v in point.items())
    return "".join(c if c.isalnum() or c in "._=-+" else "-" for c in name)


def resolve_point(base_scene, point):
    """The validated scene of one point: base scene with the point's values set."""
    scene = copy.deepcopy(base_scene)
    for name, value in point.items():
        section, key = name.split(".")
        scene[section][key] = value
    return validate(scene)


def _canonical(value):
    if isinstance(value, dict):
        return {k: _canonical(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)  # as results.json writes it
    return value


def scene_hash(scene, mode):
    """SHA-256 of the resolved scene and the mode (also of a scene read back from results.json)."""
    text = json.dumps({"mode": mode, "scene": _canonical(scene)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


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
        from .results import jsonable, write_results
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


def _ensure_local_files(point_dir, row, scene):
    """A remote Dask worker may not share our file system: write results.json (and scene.toml or
    error.txt) here from the returned row if they are missing, so that resume works.  fields.vtu is
    only where the worker wrote it."""
    point_dir = Path(point_dir)
    point_dir.mkdir(parents=True, exist_ok=True)
    if not (point_dir / "scene.toml").exists():
        (point_dir / "scene.toml").write_text(scene_to_toml(scene))
    if row.get("summary") is not None and not (point_dir / "results.json").exists():
        (point_dir / "results.json").write_text(json.dumps(row["summary"], indent=2) + "\n")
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
            print(f"[sweep] {finished}/{self.total} {name}: {what} | done {self.done}, failed {self.failed}, "
                  f"remaining {remaining} | elapsed {elapsed:.0f}s, ETA {eta}", file=self.stream, flush=True)


def _dask_client(scheduler):
    try:
        from dask.distributed import Client
    except ImportError as exc:
        raise SweepError("--scheduler needs dask.distributed: pip install 'skroll[dask]'") from exc
    if isinstance(scheduler, Client):
        return scheduler, False
    return Client(scheduler), True  # an address, or a cluster object (LocalCluster, ...)


def run_sweep(base_scene, variations, mode="roll", jobs=None, out=None, scheduler=None, keep_fields=False,
              progress=True, executor=None):
    """Solve base_scene at every point of the Cartesian product of variations.

    base_scene : a resolved scene (``load_scene(...)``); a path or None loads that file / the defaults.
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
    in this call, 0 if read back from a previous run), the numbers of :data:`CSV_COLUMNS`,
    ``scene`` (resolved) and ``summary`` (the results.json content, None for a failed point).
    """
    if mode not in MODES:
        raise SweepError(f"mode {mode!r}: must be one of {', '.join(MODES)}")
    if base_scene is None or isinstance(base_scene, (str, os.PathLike)):
        base_scene = load_scene(base_scene)
    points, names = _normalise_variations(variations)
    scenes = [resolve_point(base_scene, p) for p in points]  # SceneError before anything runs
    labels = [point_name(p) for p in points]
    if len(set(labels)) != len(labels):
        raise SweepError("two points of the sweep have the same values")
    out = Path(out) if out is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    stream = sys.stderr if progress is True else (progress or None)
    tracker = _Progress(len(points), stream)
    rows = [None] * len(points)

    def finish(i, row):
        row = {**{n: points[i].get(n) for n in names}, "point": labels[i], **row, "scene": scenes[i]}
        rows[i] = row
        tracker.update(row, labels[i])

    todo = []
    for i, scene in enumerate(scenes):
        reused = _reuse(out / labels[i], scene_hash(scene, mode), mode) if out is not None else None
        if reused is not None:
            finish(i, reused)
        else:
            todo.append(i)
    args = [(scenes[i], mode, str(out / labels[i]) if out is not None else None, keep_fields) for i in todo]
    if not todo:
        pass
    elif scheduler is not None:
        client, owned = _dask_client(scheduler)
        try:
            from dask.distributed import as_completed
            futures = {client.submit(solve_point, *a, pure=False, key=f"skroll-{labels[i]}-{time.time_ns()}"): i
                       for i, a in zip(todo, args)}
            for future in as_completed(futures):
                i = futures[future]
                try:
                    row = future.result()
                except Exception as exc:  # noqa: BLE001 - a lost worker, say: record and go on
                    row = {"status": "failed", "error": f"{type(exc).__name__}: {exc}", "solved": 1, "summary": None}
                if out is not None:
                    _ensure_local_files(out / labels[i], row, scenes[i])
                finish(i, row)
        finally:
            if owned:
                client.close()
    else:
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
    if out is not None:
        write_csv(rows, names, out / "sweep.csv")
    return rows


def process_pool(jobs=None):
    """A pool of ``jobs`` local worker processes (spawned; BLAS threads capped at cores / jobs)."""
    jobs = jobs or os.cpu_count() or 1
    threads = max(1, (os.cpu_count() or 1) // jobs)
    return cf.ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"),
                                  initializer=_limit_threads, initargs=(threads,))


def _run_on(pool, todo, args, finish):
    futures = {pool.submit(solve_point, *a): i for i, a in zip(todo, args)}
    for future in cf.as_completed(futures):
        i = futures[future]
        try:
            row = future.result()
        except Exception as exc:  # noqa: BLE001 - a crashed worker process
            row = {"status": "failed", "error": f"{type(exc).__name__}: {exc}", "solved": 1, "summary": None}
        finish(i, row)


def write_csv(rows, names, path):
    """sweep.csv: the varied fields, then :data:`CSV_COLUMNS`; inf written as inf, missing as empty."""
    with open(path, "w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(list(names) + CSV_COLUMNS)
        for row in rows:
            writer.writerow([_csv_cell(row.get(c)) for c in list(names) + CSV_COLUMNS])
    return path


def _csv_cell(value):
    if value is None:
        return ""
    if isinstance(value, float):
        return _format_value(value) if not math.isfinite(value) else repr(value)
    return str(value).replace("\n", " ")


def read_csv(path):
    """Rows of a sweep.csv as dicts, numbers converted back (empty cells become None)."""
    rows = []
    with open(path, newline="") as file:
        for row in csv.DictReader(file):
            rows.append({k: (_read_cell(v) if k not in ("point", "status", "error") else v) for k, v in row.items()})
    return rows


def _read_cell(text):
    if text == "":
        return None
    value = parse_value(text)
    return value


# ----------------------------------------------------------------------------- command line

def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(
        prog="skroll sweep",
        description="Solve a scene at every point of a Cartesian product of field values "
                    "(one directory with results.json per point, plus DIR/sweep.csv).")
    parser.add_argument("scene", nargs="?", help="base scene TOML file (default: the paper's scene)")
    # --vary and --range share one list so that the product follows the command-line order
    parser.add_argument("--vary", dest="variations", action="append", default=[], type=lambda s: ("vary", s),
                        metavar="SECTION.KEY=V1,V2,...",
                        help="a field and its list of values (repeatable), e.g. --vary drum.radius=1000,inf")
    parser.add_argument("--range", dest="variations", action="append", type=lambda s: ("range", s),
                        metavar="SECTION.KEY=START:STOP:STEP",
                        help="a field and a range of values, stop included (repeatable); the first varied "
                             "field changes slowest")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="override one field of the base scene (repeatable)")
    parser.add_argument("--mode", choices=MODES, default="roll", help="roll (free rolling, default) or static")
    parser.add_argument("--jobs", type=int, default=None, help="local worker processes (default: all cores)")
    parser.add_argument("--out", default="sweep", help="output directory (default: sweep)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run on this Dask distributed scheduler (needs skroll[dask])")
    parser.add_argument("--no-fields", action="store_true", help="do not write fields.vtu per point")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    args = parser.parse_args(argv)
    if args.jobs is not None and args.jobs < 1:
        parser.error("--jobs must be >= 1")
    try:
        variations = [parse_vary(text) if kind == "vary" else parse_range(text) for kind, text in args.variations]
        base = load_scene(args.scene, args.overrides)
        t0 = time.perf_counter()
        rows = run_sweep(base, variations, mode=args.mode, jobs=args.jobs, out=args.out,
                         scheduler=args.scheduler, keep_fields=not args.no_fields, progress=not args.quiet)
    except (SceneError, SweepError) as err:
        print(f"skroll sweep: error: {err}", file=sys.stderr)
        return 2
    except (FileNotFoundError, OSError) as err:
        print(f"skroll sweep: error: {err}", file=sys.stderr)
        return 1
    failed = [r for r in rows if r["status"] != "ok"]
    solved = sum(r["solved"] for r in rows)
    print(f"sweep: {len(rows)} points, {len(rows) - len(failed)} ok, {len(failed)} failed, {solved} solved now, "
          f"{len(rows) - solved} reused, {time.perf_counter() - t0:.1f} s; table {Path(args.out) / 'sweep.csv'}")
    for r in failed:
        print(f"  failed {r['point']}: {r['error']}")
    return 1 if failed else 0

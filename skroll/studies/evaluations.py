"""The evaluations of a calibration: F_R(loads; p) by rolling solves, cached by the exact parameter
values (in memory and in ``work_dir/evaluations``), each warm-started from the state solved at that
load for the nearest parameters so far (docs/numerics.md#cost-of-a-calibration), the solves of a
batch at once on worker processes that keep their discretization and factorization.
"""

import contextlib
import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from ..numerics.active_set import Start
from ..numerics.discretize import GEOMETRY
from ..output import write_text_atomic
from ..scene import as_scene
from .points import point_dir_name, scene_hash
from .processes import output_lock, process_pool
from .targets import CalibrationError, residuals

#: in ln p: a solve starts warm from a solved point this close (else from rest), and two solved points
#: this close predict the warm state between them linearly
LINEAR_SPAN = 0.1


class _Model:
    """Evaluations of F_R(loads; p), cached by the exact parameter values.

    Every (p, load) is one rolling solve, warm-started from the state solved at that load for the
    nearest p so far if it is near (docs/numerics.md#cost-of-a-calibration); the solves of a batch (a point and its
    Jacobian columns) run at once on the executor.  submit: task -> future (None: solve here).
    """

    def __init__(self, base, loads, target, submit, work_dir, progress):
        self.base, self.loads, self.target = base, list(loads), target
        self.submit, self.progress = submit, progress
        self.work_dir = Path(work_dir) / "evaluations" if work_dir is not None else None
        self.cache, self.history, self.solves = {}, [], 0
        self.states = {load: [] for load in self.loads}  # per load: (parameter values, warm state) solved
        self.kept = {}  # this process's discretizations when it solves the tasks itself

    def scene(self, values):
        return as_scene(self.base, {name: float(value) for name, value in values.items()})

    def F_R(self, values):
        """F_R at every load for the parameter values {name: value} (every fitted or probed field given)."""
        return self.batch([values])[0]

    def batch(self, points):
        """F_R at every load for each parameter point of points (a list of {name: value}), solved at once."""
        keys = [tuple(sorted((k, float(v)) for k, v in values.items())) for values in points]
        todo = list(dict.fromkeys(k for k in keys if k not in self.cache))
        tasks = [(key, load) for key in todo for load in self.loads]
        found = {t: self._read(*t) for t in tasks}
        runs = {t: self._task(*t) for t in tasks if found[t] is None}
        if self.submit is None:
            futures = {t: solve_task(task, self.kept) for t, task in runs.items()}
        else:
            futures = {t: self.submit(task) for t, task in runs.items()}
        for t in runs:
            found[t] = self._finish(t, futures[t])
        for key in todo:
            self._record(key, [found[(key, load)] for load in self.loads])
        return [self.cache[k] for k in keys]

    def _task(self, key, load):
        """(scene, warm state or None) of one solve: from the state at this load nearest in ln p, if it is
        within LINEAR_SPAN; else from rest (on the discretization kept)."""
        values = dict(key)
        scene = as_scene(self.base, {**values, "operation.load": load})
        near = sorted(self.states[load], key=lambda s: _distance(s[0], values))[:2]
        if not near or _distance(near[0][0], values) > LINEAR_SPAN:
            # from a far state the fixed point can settle elsewhere (docs/numerics.md#cost-of-a-calibration)
            return scene, None
        # from a neighbour the rk4 start only moves away from the implicit fixed point it is near
        return as_scene(scene, {"rolling.explicit_until": 0.0}), _interpolated(values, *near)

    def _point_dir(self, key, load):
        point = {**dict(key), "operation.load": load}
        return self.work_dir / point_dir_name(point, as_scene(self.base, point), "roll")

    def _read(self, key, load):
        """The F_R of an earlier run of this calibration's cache (None: not there, or of another scene)."""
        if self.work_dir is None:
            return None
        path = self._point_dir(key, load) / "results.json"
        try:
            saved = json.loads(path.read_text())
            scene = as_scene(self.base, {**dict(key), "operation.load": load})
            if saved["scene_hash"] == scene_hash(scene, "roll") and saved["converged"] is True:
                return {"F_R": float(saved["F_R_N"]), "solved": 0}
        except (OSError, ValueError, KeyError, TypeError):
            pass
        return None

    def _finish(self, t, future):
        """The solved task's row: its warm state kept, its result written to the cache."""
        row = future if isinstance(future, dict) else _row(future)
        key, load = t
        if row.get("error"):
            raise CalibrationError(f"evaluation at {dict(key)} failed: operation.load={load:g}: {row['error']}")
        self.solves += 1
        self.states[load].append((dict(key), row.pop("state")))
        if self.work_dir is not None:
            scene = as_scene(self.base, {**dict(key), "operation.load": load})
            out = self._point_dir(key, load)
            out.mkdir(parents=True, exist_ok=True)
            record = {"scene_hash": scene_hash(scene, "roll"), "converged": True, "F_R_N": row["F_R"], **row}
            write_text_atomic(out / "results.json", json.dumps(record, indent=1) + "\n")
        return row

    def _record(self, key, rows):
        F = np.array([r["F_R"] for r in rows], float)
        residual = residuals(F, self.loads, self.target)
        self.cache[key] = F
        self.history.append(
            {
                **dict(key),
                "F_R_N": F.tolist(),
                "residual": residual.tolist(),
                "rms": float(np.sqrt(np.mean(residual**2))),
                "iterations": [r.get("iterations") for r in rows],
                "warm_started": [r.get("warm") for r in rows],
            }
        )
        if self.progress:
            vals = ", ".join(f"{k} = {v:.6g}" for k, v in dict(key).items())
            print(
                f"[calibrate] {len(self.history)}: {vals}: F_R/F1 = "
                + ", ".join(f"{f / load:.5f}" for f, load in zip(F, self.loads))
                + f", rms log residual {self.history[-1]['rms']:.4f}",
                file=sys.stderr,
                flush=True,
            )


def _distance(a, b):
    """Distance of two parameter points {name: value > 0} in ln p (over the fields of b)."""
    return math.sqrt(sum(math.log(a[k] / b[k]) ** 2 for k in b))


def _interpolated(values, nearest, second=None):
    """The warm state for values: the unknowns of the nearest solved point moved along the line to the
    second nearest (linear in ln p, projected), its contact set and ring state as they are.

    Taken when the two points are within LINEAR_SPAN of each other and the values within twice
    that distance of the nearest, else the nearest's as it is: a linear predictor cuts the fixed
    point's start error from O(δ) to O(δ²), along a short line only.
    """
    (pa, sa), (pb, sb) = nearest, second or nearest
    keys = sorted(values)
    a, b, p = (np.log([q[k] for k in keys]) for q in (pa, pb, values))
    d = b - a
    span = float(np.linalg.norm(d))
    if not 0 < span <= LINEAR_SPAN or np.linalg.norm(p - a) > 2 * span or sa[1].shape != sb[1].shape:
        return sa
    t = float((p - a) @ d / (d @ d))
    return (sa[0], sa[1] + t * (sb[1] - sa[1]), sa[2])


def _row(future):
    """A worker's row, or the error of a worker that crashed."""
    try:
        return future.result()
    except Exception as exc:  # noqa: BLE001 - a crashed worker: the evaluation failed
        return {"error": f"{type(exc).__name__}: {exc}"}


#: in a worker process: per geometry, the discretization, stiffness and factorization of its last solve
_KEPT = {}


def solve_task(task, kept=None):
    """One solve of the calibration (in a worker process): F_R of the scene, warm from the state given.

    task: (scene, state) with state = (contact set, unknowns, ring end state) of an earlier solve at
    a neighbouring point, or None (from rest).  The discretization, stiffness and factorization are
    this process's own (kept, default the worker's), so only the state travels.  Returns a row
    with F_R (N), iterations, wall_time_s and the new state, or an error.
    """
    from ..rolling import solve_rolling

    scene, state = task
    kept = _KEPT if kept is None else kept
    geometry = json.dumps([scene[s] for s in GEOMETRY] + [scene["contact"]["quadrature"]], default=str)
    held = kept.get(geometry)
    start = None
    if held is not None and state is not None:
        start = Start("rolling", held["disc"], held["operators"], held.pop("system", {}), *state)
    try:
        result = solve_rolling(scene, disc=held["disc"] if held else None, start=start)
    except Exception as exc:  # noqa: BLE001 - reported to the fit, which stops with it
        return {"error": f"{type(exc).__name__}: {exc}"}
    if not result.converged:
        return {"error": f"not converged: {result.reason or 'unknown reason'}"}
    s = result.start
    kept.clear()  # one geometry at a time: the last
    kept[geometry] = {"disc": s.disc, "operators": s.operators, "system": s.system}
    return {
        "F_R": float(result.rolling.rolling_resistance_N),
        "iterations": int(result.solver.iterations),
        "wall_time_s": float(result.solver.wall_time_s),
        "warm": start is not None,
        "state": (s.active, s.x, s.ev_last),
    }


@contextlib.contextmanager
def _evaluations(base_scene, loads, goal, work_dir, progress, jobs=None, scheduler=None, executor=None):
    """The calibration's ``_Model`` on its executor (see :func:`_executor`), for the duration: with a
    work_dir, its cache ``work_dir/evaluations`` made and locked (SweepError if another process holds it)."""
    cache = Path(work_dir) / "evaluations" if work_dir is not None else None
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
    with (
        output_lock(cache, command="calibrate") if cache is not None else contextlib.nullcontext(),
        _executor(jobs, scheduler, len(loads), executor) as submit,
    ):
        yield _Model(base_scene, loads, goal, submit, work_dir, progress)


@contextlib.contextmanager
def _executor(jobs, scheduler, n_loads, executor=None):
    """task -> future on a Dask cluster, the executor given, or a local pool, or None (solve in this
    process: jobs = 1).

    The local pool has ``jobs`` processes, by default one per load (at least one per core): a
    batch's solves are one per load and Jacobian column, so they keep every core busy even when
    the loads do not divide among the cores.
    """
    if scheduler is not None:
        from .runners import _dask_client

        client, owned = _dask_client(scheduler)
        try:
            yield lambda task: client.submit(solve_task, task, pure=False)
        finally:
            if owned:
                client.close()
        return
    if executor is not None:
        yield lambda task: executor.submit(solve_task, task)
        return
    workers = jobs or max(os.cpu_count() or 1, n_loads)
    if workers == 1:
        yield None
        return
    with process_pool(workers) as pool:
        yield lambda task: pool.submit(solve_task, task)

"""Solving a sweep's points: one point into its directory (:func:`solve_point`), and a chain of
neighbouring points, each warm-started from the ones before (:func:`solve_chain`)."""

import time
import traceback
from pathlib import Path

from ..output import jsonable
from .chains import _predicted_start
from .points import SweepError
from .store import _row_values, _status, prepare, write_error, write_point

MODES = ("roll", "static")


def _accurate(scene, mode):
    """Whether the point is solved on the ladder of skroll.studies.accuracy (roll with accuracy.target > 0)."""
    return mode == "roll" and scene["accuracy"]["target"] > 0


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


def _solve_point(scene, mode, point_dir=None, keep_fields=False, start=None):
    """(row, the result to warm-start from, or None) of :func:`solve_point`, the solve started from ``start``."""
    t0 = time.perf_counter()
    row = {"status": "ok", "error": "", "solved": 1, "summary": None}
    out = Path(point_dir) if point_dir is not None else None
    try:
        if out is not None:
            prepare(out, scene)
        result = _solve(scene, mode, start)
        summary = jsonable(result.summary)
        if out is not None:
            write_point(result, summary, out, keep_fields)
        row["summary"] = summary
        row.update(_row_values(summary, mode))
        row["status"], row["error"] = _status(summary)
    except Exception as exc:  # noqa: BLE001 - a failed point is recorded, the sweep goes on
        row["status"] = "failed"
        row["error"] = f"{type(exc).__name__}: {exc}"
        row["wall_time_s"] = time.perf_counter() - t0
        if out is not None:
            write_error(out, row["error"] + "\n\n" + traceback.format_exc())
        return row, None
    # a ladder's finest rung is another mesh than the scene's: the next point of the chain starts cold;
    # the result, not only its .start: a slip-ratio solve goes on from its neighbour's κ and R_e
    return row, None if _accurate(scene, mode) else result


def _solve(scene, mode, start=None):
    """The result of one point: on the ladder of meshes (not warm-started from the chain), or one solve."""
    if _accurate(scene, mode):
        from .accuracy import solve_accurate

        return solve_accurate(scene)
    if mode == "roll":
        from ..rolling import solve_rolling

        return solve_rolling(scene, start=start)
    if mode == "static":
        from ..static import solve_static

        return solve_static(scene, start=start)
    raise SweepError(f"mode {mode!r}: must be one of {', '.join(MODES)}")

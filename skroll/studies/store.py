"""The point store: a sweep point's directory (``scene.toml``, ``results.json``, ``fields.vtu``,
``error.txt``), its row values, and a point read back when it is already solved.

A point's ``results.json`` is written last and atomically, with its own checksum
(:func:`skroll.output.results_text`): one that parses and whose checksum matches marks a whole
point as skroll wrote it.
"""

import hashlib
import json
from pathlib import Path

from ..output import checksum_ok, prepare_out_dir, remove_outputs, results_text, write_results, write_text_atomic
from ..scene import scene_to_toml
from .points import scene_hash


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


def _requested_scene(summary):
    """The scene a results.json answers: the requested one of a ladder (error_estimate), else its own."""
    return (summary.get("error_estimate") or {}).get("requested_scene") or summary["scene"]


def _status(summary):
    if summary.get("converged", False):
        return "ok", ""
    return "failed", f"not converged: {summary.get('reason', 'unknown reason')}"


def prepare(out, scene):
    """The point directory out made, with its scene.toml; an earlier error.txt and results.json removed.
    OutputError (a point not written, exit 4 of skroll sweep) if one of these fails."""
    prepare_out_dir(out, outputs=())
    write_text_atomic(out / "scene.toml", scene_to_toml(scene))
    remove_outputs(out, ("error.txt", "results.json"))


def write_point(result, summary, out, keep_fields=False):
    """The solved point's files in out: its fields (recorded in summary with keep_fields, else removed), then
    results.json."""
    write_results(result, out)
    if keep_fields:
        summary["files"] = {"fields.vtu": _file_record(out / "fields.vtu")}
    else:
        (out / "fields.vtu").unlink(missing_ok=True)
    # written last and atomically: a results.json that parses (and matches its checksum) marks a whole point
    write_text_atomic(out / "results.json", results_text(summary))


def write_error(out, text):
    """out/error.txt of a failed point, if it can be written."""
    try:
        write_text_atomic(out / "error.txt", text)
    except OSError:
        pass


def _sha256(path):
    digest = hashlib.sha256()
    with open(path, "rb") as file:
        for block in iter(lambda: file.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _file_record(path):
    return {"sha256": _sha256(path), "bytes": Path(path).stat().st_size}


def _ensure_local_files(point_dir, row, scene):
    """A remote Dask worker may not share our file system: write results.json (and scene.toml or
    error.txt) here from the returned row if they are missing, so that resume works.  fields.vtu is
    only where the worker wrote it."""
    point_dir = Path(point_dir)
    point_dir.mkdir(parents=True, exist_ok=True)
    if not (point_dir / "scene.toml").exists():
        write_text_atomic(point_dir / "scene.toml", scene_to_toml(scene))
    if row.get("summary") is not None and not (point_dir / "results.json").exists():
        write_text_atomic(point_dir / "results.json", results_text(row["summary"]))
    if row.get("summary") is None and not (point_dir / "error.txt").exists():
        write_text_atomic(point_dir / "error.txt", row.get("error", "") + "\n")


def _reuse(point_dir, digest, mode, keep_fields=False):
    """The row of a point already solved, whole and converged, for the identical scene, or None.

    None (solve it again) if results.json is missing, unparsable or truncated, without the checksum
    of its content (altered since it was written, or written before results.json had one), of
    another scene or mode, marked ``"converged": false``, or, with keep_fields, if fields.vtu is
    missing or its SHA-256 is not the one results.json records.
    """
    point_dir = Path(point_dir)
    path = point_dir / "results.json"
    if not path.is_file():
        return None
    try:
        summary = json.loads(path.read_text())
        if not checksum_ok(summary):
            return None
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

"""Sweep points: the varied fields, the points of their product, point names and hashes, and sweep.csv.

A point is ``{"section.key": value}``; its scene is ``as_scene(base, point)``.
"""

import csv
import hashlib
import io
import itertools
import json
import math

from ..output import jsonable, write_text_atomic
from ..scene import SCHEMA, parse_value

#: columns of sweep.csv after the varied fields
CSV_COLUMNS = [
    "point",
    "status",
    "error",
    "solved",
    "load_N",
    "approach_mm",
    "F_R",
    "F_R_drum",
    "coefficient",
    "energy_balance_error",
    "iterations",
    "wall_time_s",
    # accuracy on request (accuracy.target > 0, ``skroll sweep --accuracy``): from the point's
    # error_estimate; empty for a plain one-solve point
    "accuracy_target",
    "F_R_error_estimate",
    "F_R_relative_error_estimate",
    "F_R_extrapolated",
    "error_method",
    "accuracy_met",
    "accuracy_mesh",
]


#: default cap on the number of points of one sweep (``--max-points``)
MAX_POINTS = 5000
#: hex digits of the scene hash in a point directory's name
HASH_DIGITS = 10


class SweepError(ValueError):
    """A malformed sweep specification (unknown field, empty list, bad range, too many points)."""


def _split_field(spec, option):
    name, sep, values = spec.partition("=")
    name = name.strip()
    if not sep or not values.strip():
        raise SweepError(f"{option} {spec!r}: expected section.key=values")
    check_field(name, option)
    return name, values


def check_field(name, option="--vary"):
    """Raise SweepError unless name is a scene field ``section.key`` of SCHEMA (option names the source)."""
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


def parse_range(spec, max_points=MAX_POINTS):
    """``"operation.speed_kmh=30:70:5"`` -> ``("operation.speed_kmh", [30, 35, ..., 70])`` (end included).

    A range of more than max_points values is refused before its list is built."""
    name, values = _split_field(spec, "--range")
    parts = [parse_value(p) for p in values.split(":")]
    if len(parts) != 3 or not all(isinstance(p, (int, float)) and not isinstance(p, bool) for p in parts):
        raise SweepError(f"--range {spec!r}: expected section.key=start:stop:step with numbers")
    start, stop, step = parts
    if (
        not (math.isfinite(start) and math.isfinite(stop) and math.isfinite(step))
        or step == 0
        or (stop - start) * step < 0
    ):
        raise SweepError(f"--range {spec!r}: the step must be finite, non-zero and lead from start to stop")
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    _check_count(count, max_points)
    if all(isinstance(p, int) for p in parts):
        return name, [start + i * step for i in range(count)]
    return name, [round(start + i * step, 12) for i in range(count)]


def _check_count(count, max_points):
    if max_points is not None and count > max_points:
        raise SweepError(
            f"the sweep has {count} points, more than --max-points {max_points}: "
            "vary fewer values, or raise --max-points (max_points) to run it"
        )


def expand(variations, max_points=MAX_POINTS):
    """Points as a list of {field: value} dicts, in order, and the list of varied field names.

    variations : None (one point, the base scene), ``{field: values}`` or (field, values) pairs
        (Cartesian product, first field slowest), or a list of explicit point dicts.
    max_points : a SweepError (naming the count and ``--max-points``) for more points than this,
        raised before the product is built; None: no cap.
    """
    if variations is None:
        return [{}], []
    if isinstance(variations, dict):
        variations = list(variations.items())
    variations = list(variations)
    if variations and all(isinstance(v, dict) for v in variations):  # explicit points
        names = []
        for point in variations:
            for name in point:
                check_field(name)
                if name not in names:
                    names.append(name)
        _check_count(len(variations), max_points)
        return [dict(p) for p in variations], names
    names, lists = [], []
    for name, values in variations:
        check_field(name)
        if name in names:
            raise SweepError(f"{name} is varied twice")
        values = list(values)
        if not values:
            raise SweepError(f"{name}: no values to vary")
        names.append(name)
        lists.append(values)
    _check_count(math.prod(len(v) for v in lists), max_points)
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


def point_dir_name(point, scene, mode):
    """Directory name of a point in a sweep's output: :func:`point_name` and a short hash of the
    point's resolved scene and mode, e.g. ``operation.load=6000__drum.radius=inf__3f2a9c01de``: two
    sweeps of different base scenes into one directory never share (or read) a point directory."""
    return f"{point_name(point)}__{scene_hash(scene, mode)[:HASH_DIGITS]}"


def scene_hash(scene, mode):
    """SHA-256 of the resolved scene and the mode (also of a scene read back from results.json)."""
    text = json.dumps(jsonable({"mode": mode, "scene": scene}), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def write_csv(rows, names, path):
    """sweep.csv: the varied fields, then :data:`CSV_COLUMNS`; inf written as inf, missing as empty.

    Rows that are None (points not finished yet) are left out.  Written atomically
    (``output.write_text_atomic``): the file is always a whole table."""
    text = io.StringIO()
    writer = csv.writer(text)
    writer.writerow(list(names) + CSV_COLUMNS)
    for row in rows:
        if row is not None:
            writer.writerow([_csv_cell(row.get(c)) for c in list(names) + CSV_COLUMNS])
    return write_text_atomic(path, text.getvalue(), newline="")


def _csv_cell(value):
    if value is None:
        return ""
    if isinstance(value, float):
        return _format_value(value) if not math.isfinite(value) else repr(value)
    return str(value).replace("\n", " ")


def read_csv(path):
    """Rows of a sweep.csv as dicts, numbers converted back (empty cells become None)."""
    text_columns = ("point", "status", "error", "error_method", "accuracy_mesh")
    with open(path, newline="") as file:
        return [
            {k: v if k in text_columns else (parse_value(v) if v != "" else None) for k, v in row.items()}
            for row in csv.DictReader(file)
        ]

"""Files a solve writes: ``results.json`` and ``fields.vtu``; and the one JSON conversion every writer uses."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .post import Result


def jsonable(value):
    """JSON-safe copy: numpy scalars and arrays become Python numbers and lists, inf/nan the
    strings "inf"/"nan" (JSON has no such numbers)."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (np.floating, np.integer)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def write_json(path, value, indent=2):
    """Write :func:`jsonable` (value) to path as JSON text ending in a newline; returns the path."""
    path = Path(path)
    path.write_text(json.dumps(jsonable(value), indent=indent) + "\n")
    return path


def write_results(result: Result, out_dir: str | os.PathLike) -> Path:
    """Write ``results.json`` and ``fields.vtu`` into out_dir (created if needed); returns the directory."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "results.json", result.summary)
    result.sector.mesh.save(
        str(out / "fields.vtu"),
        point_data=result.point_data,
        cell_data={k: [v] for k, v in result.cell_data.items()},
    )
    return out

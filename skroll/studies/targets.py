"""Calibration targets: what F_R at the loads F1_i should be, and the ln residual r_i from it.

With c_i = F_R,i / F1_i:

- band (the default, the paper's measured band 0.017–0.019): the ln distance outside it,
  r_i = min(0, ln(c_i/LO)) + max(0, ln(c_i/HI)) (0 inside);
- coefficient c: r_i = ln(c_i / c);
- measured pairs (load_N, rolling_resistance_N) (then their loads are used):
  r_i = ln(F_R,i / F_R,i^measured).

A target is ``(kind, value)``: ("band", (lo, hi)), ("coefficient", c) or ("measured", F_R list, N).
"""

import csv
from pathlib import Path

import numpy as np

MEASURED_BAND = (0.017, 0.019)
COMPUTED_BAND = (0.015, 0.018)
DEFAULT_BAND = MEASURED_BAND


class CalibrationError(RuntimeError):
    """An evaluation failed (a point of the sweep did not solve) or the input is unusable."""


def read_measured(path):
    """(loads, F_R) from a CSV of (load_N, rolling_resistance_N) pairs; a header row is optional.

    Columns are found by name (load_N / F1 / load, rolling_resistance_N / F_R), else the first two.
    """
    with open(path, newline="") as file:
        table = [row for row in csv.reader(file) if row and any(c.strip() for c in row)]
    if not table:
        raise CalibrationError(f"{path}: no data")

    def numeric(row):
        try:
            [float(c) for c in row[:2]]
            return True
        except ValueError:
            return False

    i_load, i_fr = 0, 1
    if not numeric(table[0]):
        header = [c.strip().lower() for c in table.pop(0)]
        for names, pick in (
            ({"load_n", "f1", "f1_n", "load"}, "load"),
            ({"rolling_resistance_n", "f_r", "f_r_n", "fr", "rolling_resistance"}, "fr"),
        ):
            hits = [k for k, h in enumerate(header) if h in names]
            if hits and pick == "load":
                i_load = hits[0]
            elif hits:
                i_fr = hits[0]
    try:
        pairs = sorted((float(r[i_load]), float(r[i_fr])) for r in table)
    except (ValueError, IndexError) as exc:
        raise CalibrationError(f"{path}: expected numeric (load_N, rolling_resistance_N) rows: {exc}") from exc
    if any(not (a > 0 and b > 0) for a, b in pairs):
        raise CalibrationError(f"{path}: loads and rolling resistances must be > 0")
    return [a for a, _ in pairs], [b for _, b in pairs]


def make_target(loads, target=None, band=None, measured=None):
    """(loads, target, description) from the options of :func:`skroll.studies.calibrate.calibrate`.

    loads : loads F1 (N), replaced by the measured ones if measured is given.
    target : coefficient F_R/F1; band : (lo, hi) of F_R/F1; measured : (loads, F_R) lists or a CSV path.
    The description is the ``report["target"]`` dict.  Raises CalibrationError naming the bad option.
    """
    if measured is not None:
        if isinstance(measured, (str, Path)):
            source = str(measured)
            loads, fr = read_measured(measured)
        else:
            source = "given"
            loads, fr = [float(v) for v in measured[0]], [float(v) for v in measured[1]]
        goal = ("measured", list(fr))
        info = {"kind": "measured", "source": source, "F_R_N": list(fr)}
    elif target is not None and band is not None:
        raise CalibrationError("give a target coefficient or a target band, not both")
    elif target is None:
        lo, hi = (float(v) for v in (DEFAULT_BAND if band is None else band))
        if not 0 < lo < hi:
            raise CalibrationError(f"target band {lo}:{hi}: need 0 < lo < hi")
        goal = ("band", (lo, hi))
        info = {"kind": "band", "band": [lo, hi], "measured_band": list(MEASURED_BAND)}
    else:
        if not target > 0:
            raise CalibrationError(f"target coefficient {target}: must be > 0")
        goal = ("coefficient", float(target))
        info = {"kind": "coefficient", "coefficient": float(target), "measured_band": list(MEASURED_BAND)}
    loads = [float(v) for v in loads]
    if not loads:
        raise CalibrationError("no loads to fit")
    twice = sorted({v for v in loads if loads.count(v) > 1})
    if twice and measured is None:  # (measured data may repeat a load: each row is a measurement)
        raise CalibrationError(
            f"loads {', '.join(f'{v:g}' for v in loads)}: {twice[0]:g} N is given twice: give each load once "
            "(a repeated load costs a solve and only weights the fit)"
        )
    return loads, goal, info


def residuals(F_R, loads, target):
    """ln residuals of F_R (N) at the loads (N) for a target (see the module docstring)."""
    F_R, loads = np.asarray(F_R, float), np.asarray(loads, float)
    kind, value = target
    if kind == "coefficient":
        return np.log(F_R / (value * loads))
    if kind == "measured":
        return np.log(F_R / np.asarray(value, float))
    lo, hi = value
    c = F_R / loads
    return np.minimum(0.0, np.log(c / lo)) + np.maximum(0.0, np.log(c / hi))


def target_F_R(target, loads):
    """The F_R (N) each load aims at: c·F1, the measured F_R, or the band's geometric centre times F1."""
    kind, value = target
    if kind == "measured":
        return np.asarray(value, float)
    c = value if kind == "coefficient" else np.sqrt(value[0] * value[1])
    return c * np.asarray(loads, float)

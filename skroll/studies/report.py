"""The report of a calibration: success against the tolerance, why the optimiser stopped and by how
much the fit missed, the rows per load, notes; and its files (the fitted scene, calibration.json,
calibration.csv).
"""

import csv
import math
import time
from pathlib import Path

import numpy as np

from ..output import open_atomic, write_json, write_text_atomic
from ..scene import scene_to_toml
from .parameters import B_OMEGA, EPS0
from .targets import COMPUTED_BAND, MEASURED_BAND, residuals, target_F_R

#: default tolerance on max_i |ln residual| for success, per target kind (band: inside it to 1 %)
TOLERANCE = {"coefficient": 0.05, "measured": 0.05, "band": math.log(1.01)}
#: why scipy.optimize.least_squares stopped, by its status, in the report's words
STOP_REASONS = {
    -1: "the optimiser refused its input (improper bounds or start)",
    0: "the evaluation budget ran out (max_evaluations = {max_evaluations}, --max-evaluations) "
    "before the fit converged",
    1: "the gradient of the squared residual vanished: no small change of the fitted parameters reduces the miss "
    "(a minimum of the residual, or a flat region)",
    2: "the squared residual stopped decreasing (relative change below 1e-10)",
    3: "the fitted parameters stopped moving (step below xtol = {xtol} in ln p)",
    4: "the squared residual stopped decreasing and the fitted parameters stopped moving",
}


def _load_rows(loads, F, residual, goal, sens, probed):
    """One report row per load: F_R, coefficient, target, ln residual, bands met, sensitivities."""
    targets = target_F_R(goal, loads)
    rows = []
    for k, load in enumerate(loads):
        c = F[k] / load
        rows.append(
            {
                "load_N": load,
                "F_R_N": float(F[k]),
                "coefficient": float(c),
                "target_F_R_N": float(targets[k]),
                "log_residual": float(residual[k]),
                "in_measured_band": MEASURED_BAND[0] <= c <= MEASURED_BAND[1],
                "in_computed_band": COMPUTED_BAND[0] <= c <= COMPUTED_BAND[1],
                **{f"dlnFR_dln_{n.split('.')[1]}": float(sens[k, j]) for j, n in enumerate(probed)},
            }
        )
    return rows


def stop_reason(status, xtol, max_evaluations):
    """The optimiser's stop (least_squares' status) in the report's words."""
    text = STOP_REASONS.get(int(status), f"the optimiser stopped with status {int(status)}")
    return text.format(xtol=xtol, max_evaluations=max_evaluations)


def _failure(report, settings):
    """Why the fit missed its target (None if it met it)."""
    if report["success"]:
        return None
    worst = max(report["rows"], key=lambda r: abs(r["log_residual"]))
    t = report["target"]
    if t["kind"] == "band":
        aim = f"the band {t['band'][0]:g}-{t['band'][1]:g}"
    elif t["kind"] == "coefficient":
        aim = f"F_R/F1 = {t['coefficient']:g}"
    else:
        aim = "the measured F_R"
    return (
        f"the fit missed {aim}: the largest ln residual is {report['residual_max']:.4f} "
        f"(x{math.exp(abs(worst['log_residual'])):.3g} off at F1 = {worst['load_N']:g} N, "
        f"F_R/F1 = {worst['coefficient']:.5f}), above the tolerance {settings['tolerance']:.4g}; "
        f"the fit stopped: {report['optimizer']['reason']}"
    )


def _report(model, sol, scanned, fitted, F, sens, names, probed, start, bounds, ln_bounds, target_info, t0, settings):
    """The report dict of :func:`calibrate` (see the module docstring).

    sol, scanned : from :func:`_least_squares`; fitted, F, sens : the fitted values, F_R at the loads
    and the sensitivity columns of the probed fields there; settings : tolerance, xtol,
    max_evaluations; the rest as in :func:`calibrate`.
    """
    loads, goal = model.loads, model.target
    residual = residuals(F, loads, goal)
    J = sens[:, : len(names)]
    cond = float(np.linalg.cond(J)) if J.shape[1] > 1 else 1.0
    at_bound = [n for n, xi, a, b in zip(names, sol.x, *ln_bounds) if xi - a < 1e-6 or b - xi < 1e-6]
    scene = model.scene({n: fitted[n] for n in names})
    report = {
        "fitted": {n: fitted[n] for n in names},
        "initial": {n: start[n] for n in names},
        "bounds": {n: list(bounds[n]) for n in names},
        "target": target_info,
        "loads_N": list(loads),
        "rows": _load_rows(loads, F, residual, goal, sens, probed),
        "residual_rms": float(np.sqrt(np.mean(residual**2))),
        "residual_max": float(np.abs(residual).max()),
        "sensitivity": {n: float(np.mean(sens[:, j])) for j, n in enumerate(probed)},
        "jacobian_condition": cond,
        "at_bound": at_bound,
        "tolerance": settings["tolerance"],
        "optimizer": {
            "status": int(sol.status),
            "reason": stop_reason(sol.status, settings["xtol"], settings["max_evaluations"]),
            "scipy_message": sol.message,
            "nfev": int(sol.nfev),
            "njev": int(sol.njev or 0),
        },
        "evaluations": len(model.history),
        "solves": model.solves,
        "history": model.history,
        "scan": [{names[0]: float(np.exp(x[0])), "sum_sq": s} for s, x in scanned],
        "mesh": {k: scene["mesh"][k] for k in ("n_fine", "n_radial", "n_axial")},
        "wall_time_s": time.perf_counter() - t0,
        "scene": scene,
    }
    report["success"] = bool(report["residual_max"] <= settings["tolerance"])
    report["failure"] = _failure(report, settings)
    report["notes"] = _notes(report)
    return report


def _notes(report):
    notes = []
    kind = report["target"]["kind"]
    if report["residual_max"] > 0.01:
        if kind == "measured":
            notes.append("the measured values are not met at every load (residual above 1 %)")
        else:
            notes.append(
                ("the band is" if kind == "band" else "the target is") + " not met at every load: the "
                "computed F_R/F1 keeps a load dependence the fitted parameters cannot remove, or F_R has "
                "a maximum over ε0 below the target"
            )
    if report["at_bound"]:
        notes.append(f"the fit ended at the bound of {', '.join(report['at_bound'])}: widen --bounds")
    s = report["sensitivity"]
    if abs(s[EPS0] + s[B_OMEGA]) < 0.1 * max(abs(s[EPS0]), 1e-12):
        notes.append("d ln F_R/d ln ε0 ≈ −d ln F_R/d ln(B/ω): only the ratio (B/ω)/ε0 is identifiable (λ_ch − 1 ≪ ε0)")
    return notes


def write_outputs(report, out_dir, scene_path=None, write_scene=True):
    """DIR/calibrated.toml (or scene_path), DIR/calibration.json, DIR/calibration.csv; returns the scene
    path, or None if the scene was not written.

    write_scene : False skips the fitted scene (``skroll calibrate`` passes False for a fit that
        missed its target, unless --write-anyway) and removes a DIR/calibrated.toml left by an
        earlier run, so that it cannot pass for this fit's.  A scene written for a missed target
        says so in its first line.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    default = scene_path is None
    scene_path = Path(scene_path) if scene_path is not None else out / "calibrated.toml"
    if write_scene:
        scene_path.parent.mkdir(parents=True, exist_ok=True)
        fitted = ", ".join(f"{k} = {v:.6g}" for k, v in report["fitted"].items())
        missed = "" if report.get("success", True) else "; DID NOT MEET ITS TARGET (see calibration.json)"
        write_text_atomic(
            scene_path,
            f"# skroll calibrate: {fitted}; rms log residual {report['residual_rms']:.3g}{missed}\n"
            + scene_to_toml(report["scene"]),
        )
    else:
        if default:
            scene_path.unlink(missing_ok=True)
        scene_path = None
    body = {k: v for k, v in report.items() if k != "scene"}
    body["scene_file"] = str(scene_path) if scene_path is not None else None
    write_json(out / "calibration.json", body)
    names = sorted({k for h in report["history"] for k in h if k.startswith("rubber.")})
    with open_atomic(out / "calibration.csv", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(names + [f"F_R_N@{load:g}" for load in report["loads_N"]] + ["rms_log_residual"])
        for h in report["history"]:
            writer.writerow([h.get(n, "") for n in names] + h["F_R_N"] + [h["rms"]])
    return scene_path

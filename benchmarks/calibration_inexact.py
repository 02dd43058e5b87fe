"""The default calibration with its Jacobian and sensitivity columns solved to a looser tolerance.

    python benchmarks/calibration_inexact.py 1e-5     # rolling.tolerance of the columns

Every point the optimiser asks for is solved to the scene's rolling.tolerance (10⁻⁶); every column
of :func:`skroll.studies.calibrate._sensitivities` (the forward differences of step 0.02 in ln p) to the
tolerance given.  Prints one JSON line: the fitted values, the wall time, the outer iterations and
the ε0 of every evaluation.  The numbers of docs/numerics.md#cost-of-a-calibration: with 10⁻⁵ or
10⁻⁴ the first Gauss–Newton step, and with it the fit, moves by 2–3·10⁻³, which is why the
calibration keeps its columns at the scene's tolerance.
"""

import json
import sys
import time

import skroll.studies.calibrate as calibration
from skroll.scene import as_scene

_LOOSE = {"tolerance": None}  # the columns' tolerance while _sensitivities runs, else None
_task = calibration._Model._task
_sensitivities = calibration._sensitivities


def _loose_task(self, key, load):
    scene, state = _task(self, key, load)
    if _LOOSE["tolerance"] is not None:
        scene = as_scene(scene, {"rolling.tolerance": _LOOSE["tolerance"]})
    return scene, state


def _loose_sensitivities(tolerance):
    def sensitivities(model, values, which):
        model.batch([values])  # the point itself to the scene's tolerance
        _LOOSE["tolerance"] = tolerance
        try:
            return _sensitivities(model, values, which)
        finally:
            _LOOSE["tolerance"] = None

    return sensitivities


def main():
    tolerance = float(sys.argv[1])
    calibration._Model._task = _loose_task
    calibration._sensitivities = _loose_sensitivities(tolerance)
    t = time.perf_counter()
    report = calibration.calibrate(None, progress=False)
    print(
        json.dumps(
            {
                "columns_tolerance": tolerance,
                "fitted": report["fitted"],
                "wall_s": time.perf_counter() - t,
                "iterations": sum(sum(h["iterations"]) for h in report["history"]),
                "epsilon0": [h["rubber.epsilon0"] for h in report["history"]],
            }
        )
    )


if __name__ == "__main__":  # the pool's workers import this module: nothing runs on import
    main()

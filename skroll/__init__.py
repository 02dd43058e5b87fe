"""skroll: steady-state rolling contact of viscoelastic solid-rubber tires.

The public API::

    from skroll import load_scene, solve_rolling, write_results

    result = solve_rolling(load_scene(overrides=["operation.load=9000"]))
    write_results(result, "out")

The model is stated in docs/model.md, the numerical choices in docs/numerics.md.
"""

from .checks.scope import ScopeError
from .numerics.active_set import ContactNotConverged, NotConverged
from .numerics.linsolve import LinearSolveError
from .output import write_results
from .result import Result, RollingResult, StaticResult
from .rolling import RollingNotConverged, solve_rolling
from .scene import SceneError, load_scene
from .static import solve_static

__all__ = [
    "load_scene",
    "solve_static",
    "solve_rolling",
    "write_results",
    "Result",
    "RollingResult",
    "StaticResult",
    "SceneError",
    "ScopeError",
    "NotConverged",
    "ContactNotConverged",
    "RollingNotConverged",
    "LinearSolveError",
]

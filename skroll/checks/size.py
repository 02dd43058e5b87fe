"""Size guard: DOFs and peak memory of a solve from the scene's mesh fields, before anything is built.

:func:`estimate` counts the nodes and elements of ``mesh.build_mesh`` exactly from the mesh fields
(``n_fine``, ``fine_half_angle``, ``growth``, ``phi_minus``/``phi_plus`` or ``full_revolution``,
``n_radial``, ``n_axial``, ``half_model``, ``plane_strain``) and turns the DOFs into a peak
resident memory with a fit measured per solver path (``mode/method``, e.g. ``roll/pardiso``):

    peak = a + b · DOFs^k  (+ c per extra volume quadrature point with mesh.quadrature = 3)

:data:`MEMORY_FIT` holds the coefficients, from ``python benchmarks/memory_per_dof.py``
(docs/numerics.md#size-guard; the measured-vs-estimated table is in
benchmarks/results/memory_per_dof.md).  :func:`check_size` refuses a scene whose estimate does not
fit in the memory available with a margin (:data:`SAFETY`), by raising :class:`SizeError`, a
:class:`~skroll.scene.SceneError`.
"""

import importlib.util
import os
from dataclasses import dataclass

import numpy as np

from ..model import resolve
from ..numerics.discretize import for_geometry
from ..numerics.linsolve import AUTO_PARDISO_MIN_DOFS
from ..numerics.mesh import axial_nodes, graded_angles, is_sharp, section_profile
from ..scene import SCHEMA, SceneError

#: peak = a + b · DOFs^k bytes per "mode/method" (+ c_point bytes per extra volume point at q = 3);
#: measured: docs/numerics.md#size-guard (benchmarks/memory_per_dof.py)
MEMORY_FIT = {
    # fitted on the scaled ladder 2,940-272,175 DOFs (direct) and to 43,290 / 15,309 DOFs (AMG, CHOLMOD)
    "static/pardiso": {"a": 95.2e6, "b": 1297.3, "k": 1.2000, "c_point": 329.0},
    "roll/pardiso": {"a": 95.9e6, "b": 1579.7, "k": 1.1930, "c_point": 1082.8},
    "static/cholmod": {"a": 75.4e6, "b": 705.9, "k": 1.2788},
    "roll/cholmod": {"a": 87.1e6, "b": 828.1, "k": 1.2715},
    "static/amg": {"a": 66.7e6, "b": 6246.8, "k": 1.0503},
    "roll/amg": {"a": 80.7e6, "b": 5644.8, "k": 1.0599},
    # SuperLU: the ladder to 15,309 DOFs plus the 11.7 GB factorization at 114,075 DOFs of
    # docs/numerics.md#linear-solver (its fill grows as DOFs^2 here; the ladder alone gives 1.05-1.10)
    "static/superlu": {"a": 97.8e6, "b": 0.8680, "k": 2.0},
    "roll/superlu": {"a": 117.6e6, "b": 0.8882, "k": 2.0},
}
#: the estimate must stay below this fraction of the available memory (it is good to ±30 % over
#: the measured ladder, so a 30 % underestimate still fits)
SAFETY = 0.75
#: below this many fine elements the angles are built by ``mesh.graded_angles`` itself (cheap);
#: above it they are counted analytically, with the same formulas, without building the array
ANGLES_BUILD_MAX = 100_000

_METHOD_NAMES = {"pardiso": "PARDISO", "cholmod": "CHOLMOD", "amg": "AMG-CG", "superlu": "SuperLU"}


class SizeError(SceneError):
    """A scene whose solve would not fit in memory; the message names the mesh fields and the estimate."""


@dataclass(frozen=True)
class SizeEstimate:
    """DOFs (3 per node, constrained ones included, as ``Discretization.n_dofs``), elements, nodes,
    the estimated peak resident memory of the whole process (bytes) and the solver path it assumes."""

    dofs: int
    elements: int
    nodes: int
    peak_memory_bytes: float
    path: str


def _steps(length, h, growth):
    """len(mesh._growing_steps(length, h, growth)), without building it (same expressions)."""
    if growth == 1.0 or length <= h * growth:
        return max(1, int(round(length / h)))
    return int(np.ceil(np.log1p(length * (growth - 1.0) / (h * growth)) / np.log(growth)))


def n_angles(mesh):
    """Number of node angles of ``build_mesh`` for a ``skroll.model.MeshSpec``."""
    phi_minus, phi_plus = (-np.pi, np.pi) if mesh.full_revolution else (mesh.phi_minus, mesh.phi_plus)
    a, n, g = mesh.fine_half_angle, mesh.n_fine, mesh.growth
    if n <= ANGLES_BUILD_MAX:
        return len(graded_angles(phi_minus, phi_plus, a, n, g))
    h = 2.0 * a / n
    return n + 1 + _steps(-phi_minus - a, h, g) + _steps(phi_plus - a, h, g)


def _method(solver, dofs):
    """The linear method ``linsolve.linear_solver`` will take ("auto" resolved as it does)."""
    method = solver.linear
    if method != "auto":
        return method
    order = ("pardiso", "cholmod") if dofs >= AUTO_PARDISO_MIN_DOFS else ("cholmod", "pardiso")
    module = {"pardiso": "pypardiso", "cholmod": "cholespy"}
    return next((m for m in order if importlib.util.find_spec(module[m]) is not None), "amg")


def _fit(mode, method):
    """The coefficients of a path; a path not measured takes the nearest measured one."""
    for key in (f"{mode}/{method}", f"roll/{method}", f"{mode}/pardiso", "roll/pardiso"):
        if key in MEMORY_FIT:
            return MEMORY_FIT[key]
    raise KeyError(mode)


def _axial_node_count(tire, m):
    """Node columns across the section: n_axial + 1 (half) or 2 n_axial + 1, more with a shoulder fillet."""
    if is_sharp(tire):
        return m.n_axial + 1 if m.half_model else 2 * m.n_axial + 1
    half = len(axial_nodes(section_profile(tire), 0.5 * tire.tread_width, m.n_axial))
    return half if m.half_model else 2 * half - 1


def estimate(model, mode="roll"):
    """The ``SizeEstimate`` of a ``mode`` ("roll" or "static") solve of a scene or ``skroll.model.Model``;
    pure and fast."""
    if mode not in ("roll", "static"):
        raise ValueError(f"mode {mode!r}: must be 'roll' or 'static'")
    model = resolve(model)
    m = model.mesh
    n_phi = n_angles(m)
    n_r = m.n_radial + 1
    n_z = 2 if m.plane_strain else _axial_node_count(model.tire, m)
    nodes = n_phi * n_r * n_z
    elements = (n_phi - 1) * (n_r - 1) * (n_z - 1)
    dofs = 3 * nodes
    method = _method(model.solver, dofs)
    f = _fit(mode, method)
    peak = f["a"] + f["b"] * float(dofs) ** f["k"]
    extra_points = elements * (m.quadrature**3 - 8)
    if extra_points:
        peak += extra_points * (f.get("c_point") or _fit(mode, "pardiso").get("c_point", 0.0))
    return SizeEstimate(dofs, elements, nodes, peak, f"{mode}/{method}")


def _meminfo_available():
    with open("/proc/meminfo") as file:
        for line in file:
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    return None


def _cgroup_available():
    """memory.max − memory.current of this process's cgroup (v2), None without a limit."""
    try:
        with open("/sys/fs/cgroup/memory.max") as file:
            limit = file.read().strip()
        if limit == "max":
            return None
        with open("/sys/fs/cgroup/memory.current") as file:
            return int(limit) - int(file.read().strip())
    except (OSError, ValueError):
        return None


def available_memory_bytes():
    """Memory a new solve can use (bytes): /proc/meminfo MemAvailable (capped by a cgroup v2 limit),
    else free physical pages from os.sysconf; None if neither can be read."""
    try:
        available = _meminfo_available()
    except (OSError, ValueError):
        available = None
    if available is None:
        try:
            available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (AttributeError, OSError, ValueError):
            return None
    limit = _cgroup_available()
    return available if limit is None else min(available, max(limit, 0))


def _gb(n):
    return f"{n / 1e9:.2g} GB" if n < 1e10 else f"{n / 1e9:.0f} GB"


def _fields(mesh):
    """The mesh fields that set the size: n_fine, n_radial, n_axial, and the others where not default."""
    keys = ["n_fine", "n_radial", "n_axial"]
    others = ["full_revolution", "half_model", "plane_strain", "quadrature", "fine_half_angle", "growth"]
    if not mesh.full_revolution:
        others += ["phi_minus", "phi_plus"]
    keys += [k for k in others if getattr(mesh, k) != SCHEMA["mesh"][k]["default"]]

    def fmt(v):
        return ("true" if v else "false") if isinstance(v, bool) else f"{v:g}"

    return ", ".join(f"mesh.{k} = {fmt(getattr(mesh, k))}" for k in keys)


def discretization(model, disc=None, mode="roll", force=False):
    """The discretization of a ``skroll.model.Model``: ``disc`` if it was built for the same geometry, else a
    new one after the size guard (``check_size``: ``force`` builds a mesh it would refuse).  A ``disc`` of
    another geometry is a ``SceneError`` naming the sections that differ."""
    if disc is None:
        check_size(model, force=force, mode=mode)
    return for_geometry(model.geometry, disc)


def check_size(model, force=False, mode="roll", available=None):
    """The ``SizeEstimate`` of a scene or ``skroll.model.Model``; raises ``SizeError`` if it exceeds ``SAFETY`` ×
    the available memory.

    ``force`` skips the refusal (the estimate is still returned); ``available`` (bytes) overrides
    :func:`available_memory_bytes` (None there: nothing is refused).
    """
    model = resolve(model)
    est = estimate(model, mode)
    available = available_memory_bytes() if available is None else available
    if force or available is None or est.peak_memory_bytes <= SAFETY * available:
        return est
    method = _METHOD_NAMES.get(est.path.split("/")[1], est.path)
    solve = "rolling" if mode == "roll" else "static"
    dofs = f"{est.dofs:.1e}".replace("e+0", "e")
    raise SizeError(
        f"{_fields(model.mesh)}: about {dofs} DOFs and {_gb(est.peak_memory_bytes)} peak memory "
        f"({solve} solve, {method}), more than the {_gb(available)} available "
        f"(the estimate may use {SAFETY:.0%} of it); coarsen the mesh or pass --force"
    )


__all__ = [
    "SizeError",
    "SizeEstimate",
    "estimate",
    "check_size",
    "discretization",
    "available_memory_bytes",
    "n_angles",
    "MEMORY_FIT",
]

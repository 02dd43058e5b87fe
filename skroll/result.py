"""The answers of a solve as frozen records: ``StaticResult`` and ``RollingResult``.

Every field is named and documented with its unit; arrays are numpy arrays.  ``to_summary()`` is
the one conversion to the content of ``results.json`` (``output.write_results`` writes it): the
records' fields in order, optional fields left out while they are None, arrays as lists.  A
record whose field is optional says so in its docstring.  The functionality of these classes is
a struct: the numbers are made in ``skroll.post``.
"""

import dataclasses
import warnings
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .model import Model
from .numerics.active_set import Start
from .numerics.discretize import Discretization
from .scene import check_argument

OPTIONAL = {"optional": True}  # left out of the summary while None
INTERNAL = {"internal": True}  # never in the summary


def to_summary(record):
    """The summary (results.json) dict of a record: its fields in order, optional ones left out when None."""
    out = {}
    for f in dataclasses.fields(record):
        value = getattr(record, f.name)
        if f.metadata.get("internal") or (value is None and f.metadata.get("optional")):
            continue
        out[f.metadata.get("key", f.name)] = _summary_value(value)
    return out


def _summary_value(value):
    if isinstance(value, Model):
        return value.scene
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_summary(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def from_summary(cls, summary, **extra):
    """A record of class ``cls`` from its summary dict (the inverse of ``to_summary``) and ``extra`` fields."""
    values = {}
    for f in dataclasses.fields(cls):
        key = f.metadata.get("key", f.name)
        if key in summary and f.name not in extra and not f.metadata.get("internal"):
            sub = f.metadata.get("record")
            values[f.name] = from_summary(sub, summary[key]) if sub else _field_value(f, summary[key])
    return cls(**values, **extra)


def _field_value(f, value):
    return np.asarray(value, dtype=float) if f.metadata.get("array") else value


ARRAY = {"array": True}


@dataclass(frozen=True)
class MeshSize:
    """The size of the mesh solved on: elements, nodes, dofs (3 per node), free_dofs (not constrained),
    tread_points (the contact quadrature points), half_model (the symmetry plane x3 = 0 used)."""

    elements: int
    nodes: int
    dofs: int
    free_dofs: int
    tread_points: int
    half_model: bool


@dataclass(frozen=True)
class Contact:
    """The contact patch: length_mm and width_mm (its extent along x2 on the central line and along x3),
    area_mm2 (of the closed tread points, whole tire), peak_pressure_MPa at (peak_pressure_x2_mm,
    peak_pressure_x3_mm), x2_start_mm and x2_end_mm (its ends on the central line), points_per_contact_line
    (the most closed points on one tread line), patch_half_angle_rad (its largest |φ|).

    Rolling only (None in a static result): active_set_frozen (a cycling set was pinned), pinned_points,
    inconsistent_points (on the wrong side of the set solved for) with their largest pressure
    inconsistent_pressure_MPa, entry_x2_mm and exit_x2_mm (x2_start_mm and x2_end_mm by name).
    """

    length_mm: float
    width_mm: float
    area_mm2: float
    peak_pressure_MPa: float
    peak_pressure_x2_mm: float
    peak_pressure_x3_mm: float
    x2_start_mm: float
    x2_end_mm: float
    points_per_contact_line: int
    patch_half_angle_rad: float
    active_set_frozen: bool = field(default=None, metadata=OPTIONAL)
    pinned_points: int = field(default=None, metadata=OPTIONAL)
    inconsistent_points: int = field(default=None, metadata=OPTIONAL)
    inconsistent_pressure_MPa: float = field(default=None, metadata=OPTIONAL)
    entry_x2_mm: float = field(default=None, metadata=OPTIONAL)
    exit_x2_mm: float = field(default=None, metadata=OPTIONAL)


@dataclass(frozen=True)
class Profile:
    """Values along the central line x3 = 0 at the positions x2_mm (mm): pressure_MPa; rolling: shear_MPa
    (p_t2); with friction: friction_bound_MPa (μ p_n) and sliding (1 where the point slides, else 0)."""

    x2_mm: np.ndarray = field(metadata=ARRAY)
    pressure_MPa: np.ndarray = field(metadata=ARRAY)
    shear_MPa: np.ndarray = field(default=None, metadata={**OPTIONAL, **ARRAY})
    friction_bound_MPa: np.ndarray = field(default=None, metadata={**OPTIONAL, **ARRAY})
    sliding: np.ndarray = field(default=None, metadata={**OPTIONAL, **ARRAY})


@dataclass(frozen=True)
class Rolling:
    """The rolling answers (docs/model.md §6): rolling_resistance_N (F_R from the dissipation),
    rolling_resistance_drum_N (from the drum torque), rolling_resistance_stress_power_N (from the stress
    power), energy_out_N (the stored energy carried out of the sector per unit travel), energy_balance_error
    (|F_R + F_friction + E_out + M_axle/travel − F_R,drum| over the largest power flow), coefficient
    (F_R/F1), omega_rad_s and omega_drum_rad_s (the tire's and the drum's angular speeds), slip_mm_per_rad
    (s, R_e = R0 + s), axle_torque_Nmm (M_t), axle_force_x2_N, dissipated_power_W (F_R V), integrator,
    rk4_stability_exceeded with max_step_stiffness (max h λ of the march), full_revolution (the closed
    ring) and its periodicity_error."""

    rolling_resistance_N: float
    rolling_resistance_drum_N: float
    rolling_resistance_stress_power_N: float
    energy_out_N: float
    energy_balance_error: float
    coefficient: float
    omega_rad_s: float
    omega_drum_rad_s: float
    slip_mm_per_rad: float
    axle_torque_Nmm: float
    axle_force_x2_N: float
    dissipated_power_W: float
    integrator: str
    rk4_stability_exceeded: bool
    max_step_stiffness: float
    full_revolution: bool
    periodicity_error: float


@dataclass(frozen=True)
class Traction:
    """The tangential answers (docs/model.md §9): the law (friction_coefficient μ, drive, slip_angle_deg α,
    slip_ratio κ, nan unless prescribed), the axle (axle_torque_Nmm and its target, nan for a prescribed
    slip; axle_power_W; axle_force_equivalent_N = M_t/travel), the forces on the tire (longitudinal_force_N
    F2, lateral_force_N F3, aligning_moment_Nmm M_z, pressure_centre_x3_mm, force_over_load |F|/F1) and
    the friction (friction_force_N and friction_power_W of the sliding, sliding_fraction of the patch).

    With friction (None in adhesion): coulomb_residual (|p_t − march| over the peak pressure),
    slip_partition_frozen, coulomb_excess_MPa, coulomb_violation_N (the force a frozen partition misplaces)
    and over μ F1 coulomb_violation, coulomb_violation_peak_MPa, slip_zones (per tread line: x3_mm, entry,
    transition and exit x2_mm, sliding_fraction).  A prescribed slip ratio adds effective_radius_mm (R_e of
    free rolling) and free_rolling_resistance_N.
    """

    friction_coefficient: float
    drive: str
    slip_angle_deg: float
    slip_ratio: float
    axle_torque_Nmm: float
    axle_torque_target_Nmm: float
    axle_power_W: float
    axle_force_equivalent_N: float
    longitudinal_force_N: float
    lateral_force_N: float
    aligning_moment_Nmm: float
    pressure_centre_x3_mm: float
    force_over_load: float
    friction_force_N: float
    friction_power_W: float
    sliding_fraction: float
    coulomb_residual: float = field(default=None, metadata=OPTIONAL)
    slip_partition_frozen: bool = field(default=None, metadata=OPTIONAL)
    coulomb_excess_MPa: float = field(default=None, metadata=OPTIONAL)
    coulomb_violation_N: float = field(default=None, metadata=OPTIONAL)
    coulomb_violation: float = field(default=None, metadata=OPTIONAL)
    coulomb_violation_peak_MPa: float = field(default=None, metadata=OPTIONAL)
    slip_zones: list = field(default=None, metadata=OPTIONAL)
    effective_radius_mm: float = field(default=None, metadata=OPTIONAL)
    free_rolling_resistance_N: float = field(default=None, metadata=OPTIONAL)


@dataclass(frozen=True)
class StaticSolverStats:
    """What the static solve cost: iterations (active-set), linear_solves, factorizations, lowrank_updates,
    cg_iterations (per AMG solve), linear_method, setup_time_s and solve_time_s (linear solver), wall_time_s,
    peak_memory_mb."""

    iterations: int
    linear_solves: int
    factorizations: int
    lowrank_updates: int
    cg_iterations: list
    linear_method: str
    setup_time_s: float
    solve_time_s: float
    wall_time_s: float
    peak_memory_mb: float


@dataclass(frozen=True)
class RollingSolverStats:
    """What the rolling solve cost: linear_solves, factorizations, lowrank_updates, cg_iterations,
    linear_method, explicit_marches and implicit_marches (row integrations by integrator), iterations (outer),
    wall_time_s, peak_memory_mb, timing (s: assembly, operators, setup, solve, row integration, total) and the
    history of the outer iteration (one dict per iteration)."""

    linear_solves: int
    factorizations: int
    lowrank_updates: int
    cg_iterations: list
    linear_method: str
    explicit_marches: int
    implicit_marches: int
    iterations: int
    wall_time_s: float
    peak_memory_mb: float
    timing: dict
    history: list


@dataclass(frozen=True)
class Quality:
    """The quality gate (``checks.quality``): trusted, the checks made (name, value, limit, passed) and
    the reasons of the failed ones, each naming the scene field to change."""

    trusted: bool
    checks: list
    reasons: list


class Result:
    """What both results share: the summary (results.json) and, for one release, ``result["section"]``."""

    @cached_property
    def summary(self):
        """The content of results.json (``to_summary``); computed once."""
        return to_summary(self)

    @property
    def scene(self):
        """The scene dict solved (``model.scene``)."""
        return self.model.scene

    def __getitem__(self, key):
        warnings.warn(
            f'result["{key}"] is deprecated: use the attribute result.{key} (or result.summary["{key}"] for the '
            "results.json content)",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.summary[key]

    def but(self, **changes):
        """A copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    def __getstate__(self):
        """Pickled (multiprocessing) without ``start``: its operators hold closures, and it is only a warm start."""
        state = dict(self.__dict__)
        if "start" in state:
            state["start"] = None
        return state


@dataclass(frozen=True)
class _Answers(Result):
    """The fields both results begin with, in results.json's order."""

    mode: str
    converged: bool
    reason: str = field(default=None, metadata=OPTIONAL)
    model: object = field(default=None, metadata={"key": "scene"})
    mesh: MeshSize = field(default=None, metadata={"record": MeshSize})
    load_N: float = None
    approach_mm: float = None
    contact: Contact = field(default=None, metadata={"record": Contact})
    profile: Profile = field(default=None, metadata={"record": Profile})
    # the fields and the warm start: not in the summary, so their place among the fields is free
    sector: object = field(default=None, metadata=INTERNAL, repr=False)
    point_data: dict = field(default=None, metadata=INTERNAL, repr=False)
    cell_data: dict = field(default=None, metadata=INTERNAL, repr=False)
    start: object = field(default=None, metadata=INTERNAL, repr=False)


@dataclass(frozen=True)
class StaticResult(_Answers):
    """The immovable tire pressed on the drum: mode ("static"), converged and, if not, its reason; the model
    solved (written as "scene"); the mesh size; load_N (the load carried, N) and approach_mm (u0, mm); the
    contact patch and central profile; the solver's cost; the quality gate; with ``--accuracy`` the
    error_estimate (``studies.accuracy``).  The fields: displacement u (mm) and contact pressure at the
    nodes (point_data), element-mean stress (cell_data), on ``sector``; ``start``: what a later solve on the
    same geometry can start from (``numerics.active_set.Start``)."""

    solver: StaticSolverStats = field(default=None, metadata={"record": StaticSolverStats})
    quality: Quality = field(default=None, metadata={"record": Quality})
    error_estimate: dict = field(default=None, metadata=OPTIONAL)


@dataclass(frozen=True)
class RollingResult(_Answers):
    """Steady rolling: the static result's fields and the rolling answers (rolling) and tangential ones
    (traction); after a heat solve, the thermal summary (``thermal.heating``) and the flow factor 1/a_T
    at the points the hot state was solved with (flow_factor, (n_points,)); with ``--accuracy`` the
    error_estimate.  point_data adds the tread's sliding displacement and tangential traction with friction;
    cell_data the viscous strain and heat source (W/m³)."""

    rolling: Rolling = field(default=None, metadata={"record": Rolling})
    traction: Traction = field(default=None, metadata={"record": Traction})
    solver: RollingSolverStats = field(default=None, metadata={"record": RollingSolverStats})
    quality: Quality = field(default=None, metadata={"record": Quality})
    thermal: dict = field(default=None, metadata=OPTIONAL)
    error_estimate: dict = field(default=None, metadata=OPTIONAL)
    flow_factor: np.ndarray = field(default=None, metadata=INTERNAL, repr=False)


def check_solve_arguments(start=None, disc=None, force=False):
    """The TypeError of a solve's ``start=`` (a result or its ``.start``), ``disc=`` and ``force=`` of another type
    (solve_static, solve_rolling, the heat coupling)."""
    check_argument(
        "start", start, (StaticResult, RollingResult, Start),
        "an earlier result (skroll.result.StaticResult or RollingResult) or its .start "
        "(skroll.numerics.active_set.Start)",
    )  # fmt: skip
    check_argument("disc", disc, Discretization, "a skroll.numerics.discretize.Discretization")
    check_argument("force", force, (bool, np.bool_), "True or False")

"""The records of a rolling solve: what stays fixed (``RollingOperators``), what the outer iteration
changes (``RollingState``) and one iteration's outcome (``Iterate``), and the setup that builds them."""

import math
import time
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from ..numerics import friction
from ..numerics.active_set import ContactPinning, ContactSystem, SetHistory, initial_active_set, stiffness_and_assembly
from ..numerics.material import Rubber, instantaneous_shear_modulus
from ..numerics.traction import TangentialLaw
from ..numerics.viscous import ViscousMarch

# the share of the tire's own stiffness (diag K) a sliding point's tangent gets along its sliding
# direction: the first (a near-Newton step); if that diverges, the solve again with the last (damped)
# (docs/model.md §9.3, benchmarks/results/friction_tangent.md)
ALONG_SLIDING = (0.25, 1.0)


@dataclass(frozen=True)
class RollingOperators:
    """What stays fixed through the outer iteration: the model, its rubber at the points, K(G + G*) and the
    penalty assembly."""

    model: object  # skroll.model.Model
    disc: object
    rubber: Rubber
    K: object
    assemble: object  # weights (Wn, Wt[, Wt]) → A, on one sparsity pattern
    axial_closure: bool  # d_l = u3(φ0_l) too (not in plane strain)
    law: TangentialLaw = None  # friction, slip angle and the longitudinal condition (docs/model.md §9)

    @cached_property
    def stacked_tangential(self):
        """The tangential operators stacked as the friction coupling's gaps are: (T2; T3), or T2 in plane strain."""
        tread = self.disc.tread
        return sp.vstack([tread.T2, tread.T3]).tocsr() if self.axial_closure else tread.T2

    @cached_property
    def tread_stiffness(self):
        """The tire's own stiffness under each tread point along e2, diag(K) there per unit area (MPa/mm)."""
        tread = self.disc.tread
        k = abs(tread.T2).power(2) @ self.K.diagonal()
        with np.errstate(divide="ignore"):
            return np.where(tread.w > 0, k / np.maximum(tread.w, 1e-300), np.inf).reshape(tread.phi.shape)


@dataclass
class ContactState:
    """The contact set of the outer iteration and its solve: the set, its factorization, the sets met
    (for cycles), the tread lines in contact with the closure columns solved for them, and the pinning
    of a cycling set.  A struct."""

    active: np.ndarray
    system: ContactSystem
    history: SetHistory = field(default_factory=SetHistory)
    lines: np.ndarray = None  # tread lines in contact, for which ``columns`` hold
    columns: np.ndarray = None  # A⁻¹ [r_u0, T2ᵀ Wt φ, r_c_l, r_d_l] of the current set
    pinning: ContactPinning = field(default_factory=ContactPinning)  # the points of the set's cycles, kept


@dataclass
class FrictionStage:
    """The continuation stage's friction (docs/model.md §9.3, §9.6): μ, the stick/slip partitions met,
    the linearization and the tangent matrix's weights and coupling it was factorized with.  A struct."""

    mu: float = math.inf  # the friction coefficient of the current continuation stage
    slip: friction.SlipState = field(default_factory=friction.SlipState)  # stick/slip partitions met
    sliding: np.ndarray = None  # the last march's partition
    coupling: tuple = None  # (Q2, Q3) the upstream coupling of the friction tangent, or None
    solve: object = None  # A⁻¹ of the current matrix with its coupling
    weights: tuple = None  # (W2, W3) the current matrix was factorized with (friction)
    tangent: str = "consistent"  # the friction stage's linearization (traction.FRICTION_TANGENTS)
    along: float = ALONG_SLIDING[0]  # of the tire's stiffness, a sliding point's tangent along its direction
    linearization: tuple = None  # (partition, W2, W3, Q) of the friction stage, kept while it holds
    slide_direction: np.ndarray = None  # the last march's sliding directions (2, n_lines, n_along)
    reversed: np.ndarray = None  # the points whose sliding direction reversed at the last march


@dataclass
class RollingState:
    """What the outer iteration changes: the contact set, the friction stage, the march of e^v (its
    integrator choice and a ring's end state) and the timings.  A struct."""

    contact: ContactState
    march: ViscousMarch
    friction: FrictionStage = field(default_factory=FrictionStage)
    timing: dict = field(default_factory=dict)


@dataclass
class Iterate:
    """One outer iteration's new (u, z) and what was seen on the way."""

    u: np.ndarray
    z: np.ndarray
    changes: int
    active: np.ndarray
    e: np.ndarray
    ev: np.ndarray
    info: dict
    p_n: np.ndarray
    p_t2: np.ndarray
    load_error: float
    torque: float
    rolling_resistance: float
    p_t3: np.ndarray = None
    slip_changes: int = 0
    friction: dict = None  # the final Coulomb march and its zones (``final_march``)

    @property
    def x(self):
        return np.concatenate([self.u, self.z])


def rubber_at_points(rubber, disc, flow_factor=None):
    """``rubber`` with its B/ω scaled point by point by flow_factor ((n_points,), > 0, row-wise constant)."""
    if flow_factor is None:
        return rubber
    f = np.asarray(flow_factor, dtype=float)
    rows = disc.points.rows
    if f.shape != disc.points.phi.shape or not np.all(f > 0) or not np.all(f[rows] == f[rows[:, :1]]):
        raise ValueError("flow_factor must be positive, one value per quadrature point, constant along each point row")
    return replace(rubber, b_over_omega=rubber.b_over_omega * f)


def setup(model, disc, start, law, flow_factor=None):
    """The ``RollingOperators`` and the first ``RollingState`` of a solve from ``start`` (a ``Start``, or None)."""
    t = time.perf_counter()
    rubber = rubber_at_points(model.rubber, disc, flow_factor)
    G = instantaneous_shear_modulus(rubber)
    axial = not disc.sector.plane_strain
    K, assemble = stiffness_and_assembly(disc, rubber.bulk_modulus, G, [disc.tread.T2] + [disc.tread.T3] * axial, start)
    t_asm = time.perf_counter()
    disc.strain(np.zeros(disc.n_dofs))  # the shape-function gradients, once
    ops = RollingOperators(model, disc, rubber, K, assemble, axial, law)
    contact = ContactState(
        active=initial_active_set(disc) if start is None else start.active,
        system=ContactSystem(disc, model.solver, None if start is None else start.system),
    )
    state = RollingState(contact, march=ViscousMarch(disc, rubber, model.rolling.integrator))
    if start is not None:
        state.march.ev_last = start.ev_last
    state.timing = {
        "assembly_s": t_asm - t,
        "operators_s": time.perf_counter() - t_asm,
        "setup_s": 0.0,
        "solve_s": 0.0,
        "row_integration_s": 0.0,
    }
    return ops, state

"""One outer iteration of the rolling solve: the march at x, then the frozen-set linear solve
(docs/model.md §8; the algorithm in ``skroll.rolling``).

With the contact set Ω_c and e^v frozen the problem is linear, u = u_a + U z: ``iterate`` marches
e^v at x, decides the set and the entry points (``_frozen_contact``), the tangential weights
(adhesion or the Coulomb march, ``_frozen_tangential``), solves for u_a and the columns U
(``_frozen_set_solves``) and the scalar unknowns z from the bordered conditions.
"""

import math

import numpy as np

from ..checks.scope import ScopeError, check_contact
from ..numerics import energy
from ..numerics.closure import bordered_solve, entry_points, rolling_conditions
from ..numerics.material import frozen_viscous_stress
from ..numerics.tensor import to_cartesian
from ..numerics.traction import friction_weights, tractions
from .state import Iterate


def iterate(ops, state, x):
    """One outer iteration from x = (u, z) (None: the start, u = 0, e^v = 0)."""
    disc, model, law = ops.disc, ops.model, ops.law
    kt = model.contact.tangential_penalty
    R0 = model.tire.outer_radius
    tread, C = disc.tread, disc.normal
    start = x is None
    u, e, ev, info, active, changes, phi0, E, lines, Wn, phi_rel = _frozen_contact(ops, state, x)
    W2, W3, P2, P3, Q, slip_changes = _frozen_tangential(ops, state, x, active, changes, lines, Wn, E, phi_rel)
    r_a = C.T @ (Wn * tread.gap_shape)
    if not start:
        r_a = r_a + disc.internal_force(frozen_viscous_stress(to_cartesian(ev, disc.points.phi), ops.rubber))
    if P2 is not None:
        r_a = r_a + tread.T2.T @ P2 + (tread.T3.T @ P3 if ops.axial_closure else 0.0)
    ua, U = _frozen_set_solves(ops, state, r_a, Wn, W2, W3, phi0, phi_rel, start)
    conditions = rolling_conditions(
        disc, model.operation.load, u, Wn, W2, phi_rel, E, lines[: 0 if start else None], ops.axial_closure,
        offset=P2, torque=law.torque, slip=law.slip, coupling=Q, drift=law.tan_alpha,
    )  # fmt: skip
    z = bordered_solve(ua, U, conditions)
    if start:
        z = np.concatenate([z, np.zeros((1 + ops.axial_closure) * len(lines))])
    u_new = ua + U @ z[: U.shape[1]]
    # diagnostics from the new state, with the e^v it was solved for
    p_n = Wn * (tread.gap_shape + z[0] - C @ u_new) / np.maximum(tread.w, 1e-300)
    c_of = np.zeros(len(phi0))
    c_of[lines] = z[2 : 2 + len(lines)]
    p_t3 = None
    if P2 is None and law.tan_alpha == 0:
        p_t2 = kt * active * (z[1] * phi_rel + c_of[tread.line] - tread.T2 @ u_new)
    else:
        p_t2, p_t3 = tractions(ops, W2, W3, P2, P3, z, phi_rel, c_of, lines, u_new, Q)
    forces = energy.contact_forces(disc, p_n, p_t2, u_new)
    F_R = energy.dissipated_power(disc, info["dissipation"]) / law.travel(R0, z[1]) if not start else 0.0
    load_error = forces["load"] - model.operation.load
    return Iterate(u_new, z, changes, active, e, ev, info, p_n, p_t2, load_error, float(forces["torque"]), F_R,
                   p_t3, slip_changes)  # fmt: skip


def _frozen_contact(ops, state, x):
    """The march of e^v at x, the contact set, the entry points and the normal weights of this iteration."""
    disc, model = ops.disc, ops.model
    tread, C = disc.tread, disc.normal
    start = x is None
    if start:
        u, u0 = np.zeros(disc.n_dofs), 0.01 * (model.tire.outer_radius - model.tire.inner_radius)
        e = ev = np.zeros((6, disc.points.dx.size))
        info, active, changes = {}, state.contact.active, 0
    else:
        u, u0 = x[: disc.n_dofs], x[disc.n_dofs]
        e, ev, info = state.march(u)
        active = tread.gap_shape + u0 - C @ u > 0
        active = state.contact.pinning.apply(active)
        changes = int((active != state.contact.active).sum())
    overlap = tread.gap_shape + u0 - C @ u
    if start:
        overlap = np.where(active, np.maximum(overlap, 1e-12), -1.0)
    elif state.contact.pinning.pinned is not None:  # the entry points of the set used, pinned points included
        overlap = np.where(active, np.maximum(overlap, 1e-12), np.minimum(overlap, -1e-12))
    phi0, E = entry_points(overlap, tread.phi)
    lines = np.flatnonzero(np.isfinite(phi0))
    check_contact(disc, active)
    Wn = model.contact.normal_penalty * tread.w * active
    phi_rel = np.where(active, tread.phi.ravel() - phi0[tread.line], 0.0)
    return u, e, ev, info, active, changes, phi0, E, lines, Wn, phi_rel


def _frozen_tangential(ops, state, x, active, changes, lines, Wn, E, phi_rel):
    """Tangential weights and offsets (adhesion, or the Coulomb march at x), and the matrix factorized for them."""
    disc, tread = ops.disc, ops.disc.tread
    start = x is None
    Wt = ops.model.contact.tangential_penalty * tread.w * active
    W2, W3, P2, P3, Q, slip_changes = Wt, Wt, None, None, None, 0
    friction_on = math.isfinite(state.friction.mu) and not start
    if friction_on:  # the return mapping at x, linearised (docs/model.md §9.3)
        overlap = tread.gap_shape + x[disc.n_dofs] - disc.normal @ x[: disc.n_dofs]
        W2, W3, P2, P3, Q, slip_changes = friction_weights(ops, state, x, active, overlap, E, phi_rel)
    refactor = state.contact.lines is None or changes
    if friction_on and not refactor:
        refactor = not (np.array_equal(W2, state.friction.weights[0]) and np.array_equal(W3, state.friction.weights[1]))
    if refactor:  # the first iteration, a new set, or new friction weights: an update or a refactorization
        weights = (Wn, W2, W3) if ops.axial_closure else (Wn, W2)
        state.contact.system.factorize(
            ops.assemble(*weights), weights, [disc.normal, tread.T2, tread.T3][: len(weights)]
        )
        state.contact.active, state.contact.columns, state.friction.weights = active, None, (W2, W3)
        if state.contact.lines is None or changes:
            state.contact.lines = lines
    if refactor or not _same_coupling(Q, state.friction.coupling):
        state.contact.columns, state.friction.coupling, state.friction.solve = (
            None,
            Q,
            _coupled_solve(ops, state.contact.system, Q),
        )
    if not np.array_equal(lines, state.contact.lines):
        raise ScopeError("a tread line entered or left the contact patch at a frozen active set")
    return W2, W3, P2, P3, Q, slip_changes


def _same_coupling(a, b):
    if a is b:
        return True
    if a is None or b is None:
        return a is b
    return (a != b).nnz == 0


def _coupled_solve(ops, system, Q):
    """A⁻¹ for A = A_s + Tᵀ Q T, T = (T2; T3): the upstream coupling of the friction tangent (not symmetric).

    A_s is the factorized symmetric matrix; the coupling has one column per sliding point that
    points stick after (a few per line), so Woodbury: A⁻¹ b = y − Z (I + V Z)⁻¹ V y with
    y = A_s⁻¹ b, Z = A_s⁻¹ U, U = Tᵀ Q (its nonzero columns), V = those rows of T.
    """
    if Q is None:
        return system
    T = ops.stacked_tangential
    Qc = Q[: T.shape[0], : T.shape[0]].tocsc()
    cols = np.flatnonzero(np.diff(Qc.indptr))
    U, V = (T.T @ Qc[:, cols]).toarray(), T[cols]
    Z = system(U)
    S = np.eye(U.shape[1]) + V @ Z

    def solve(b):
        y = system(b)
        return y - Z @ np.linalg.solve(S, V @ y)

    return solve


def _tangential_forces(ops, state, W2, W3):
    """f2(v), f3(v): the nodal forces Tᵀ (W g + Q g) of a gap v in e2 (or in e3) alone (N)."""
    tread, Q = ops.disc.tread, state.friction.coupling
    T = None if Q is None else ops.stacked_tangential
    Qm = None if Q is None else Q[: T.shape[0], : T.shape[0]]  # the gaps T has (g2 alone in plane strain)
    n = tread.w.size

    def force(v, W, Top, part):
        f = Top.T @ (W * v)
        if Q is None:
            return f
        g = np.zeros(T.shape[0])
        g[part * n : (part + 1) * n] = v
        return f + T.T @ (Qm @ g)

    return (lambda v: force(v, W2, tread.T2, 0)), (lambda v: force(v, W3, tread.T3, 1))


def _frozen_set_solves(ops, state, r_a, Wn, W2, W3, phi0, phi_rel, start):
    """(u_a, U) of u = u_a + U z for the current set; U's columns are solved once per matrix.

    W2, W3: the circumferential and axial tangential weights (kt·w in adhesion).  A slip
    angle adds the drift (R0 + s) tan α φ_rel to the axial gap: tan α A⁻¹ T3ᵀ W3 φ_rel
    to the column of s and R0 times it to u_a.
    """
    C, tread = ops.disc.normal, ops.disc.tread
    system = state.friction.solve or state.contact.system
    f2, f3 = _tangential_forces(ops, state, W2, W3)
    tan_a, R0 = ops.law.tan_alpha, ops.model.tire.outer_radius
    lines = state.contact.lines
    if start:  # 3 right-hand sides instead of 2 + 2 n_lines (same iterates after it, to 1e-3 in the first change)
        r_s = f2(phi_rel)
        if tan_a:
            drift = f3(phi_rel)
            r_a, r_s = r_a + R0 * tan_a * drift, r_s + tan_a * drift
        X = system(np.column_stack([r_a, C.T @ Wn, r_s]))
        return X[:, 0], X[:, 1:]
    if state.contact.columns is None:
        cols = [C.T @ Wn, f2(tread.phi.ravel())] + [f2((tread.line == k).astype(float)) for k in lines]
        if ops.axial_closure:
            cols += [f3((tread.line == k).astype(float)) for k in lines]
        if tan_a:
            cols.append(f3(tread.phi.ravel()))
        state.contact.columns = system(np.column_stack(cols))
    columns, nl = state.contact.columns, len(lines)
    us = columns[:, 1] - columns[:, 2 : 2 + nl] @ phi0[lines]
    ua = system(r_a)
    if tan_a:  # A⁻¹ T3ᵀ W3 φ_rel = A⁻¹ T3ᵀ W3 φ − Σ_l φ0_l A⁻¹ r_d_l
        drift = columns[:, -1] - columns[:, 2 + nl : 2 + 2 * nl] @ phi0[lines]
        columns = columns[:, :-1]
        us, ua = us + tan_a * drift, ua + R0 * tan_a * drift
    return ua, np.column_stack([columns[:, 0], us, columns[:, 2:]])

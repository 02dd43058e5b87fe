"""Entry points of the tread lines and the bordered system of the scalar unknowns (docs/model.md §5, §8).

For a frozen active set and frozen viscous strain the displacement is affine in a
few scalars z (the approach u0, the slip s and, per tread line in contact, the
closure unknowns c_l = u2(φ0_l), d_l = u3(φ0_l)):

    u = u_a + U z,

u_a and the columns of U being solves with the one matrix of the set.  The
conditions on z — the load, the axle torque, the closures — are affine in (u, z),

    a_i · u + b_i · z = c_i,

so z solves the small dense system (a_i · U + b_i) z = c_i − a_i · u_a: the Schur
complement of the bordered system [[A, −R], [a, b]] [u; z] = [r_a; c] on its scalar
block.
"""

import numpy as np
import scipy.sparse as sp

from ..errors import ScopeError
from .active_set import load_row
from .energy import deformed_tread


def entry_points(overlap, phi):
    """Per tread line, the entry angle φ0 and the sparse rows E that interpolate at φ0.

    overlap: (n_lines · n_along,) g° − u_n at the points, line-major (mm); phi:
    (n_lines, n_along) their angles (rad), increasing along each line.  φ0 is the
    zero crossing of the overlap, interpolated linearly between the last open and
    the first closed point; E (n_lines × n_points) gives (1 − α) v(open) + α v(closed)
    of point values v.  Lines without contact get φ0 = nan and an empty row.
    Raises ``ScopeError`` when a line is closed at its first point (the entry
    lies outside the sector).
    """
    n_lines, n_along = phi.shape
    d = overlap.reshape(n_lines, n_along)
    closed = d > 0
    has = closed.any(axis=1)
    first = np.argmax(closed, axis=1)
    if np.any(has & (first == 0)):
        raise ScopeError("the contact patch reaches the inlet end of the sector: decrease mesh.phi_minus")
    idx = np.flatnonzero(has)
    k = first[idx]
    before, after = d[idx, k - 1], d[idx, k]
    alpha = before / (before - after)
    phi0 = np.full(n_lines, np.nan)
    phi0[idx] = phi[idx, k - 1] + alpha * (phi[idx, k] - phi[idx, k - 1])
    open_pt = idx * n_along + k - 1
    E = sp.csr_matrix(
        (np.concatenate([1 - alpha, alpha]), (np.concatenate([idx, idx]), np.concatenate([open_pt, open_pt + 1]))),
        shape=(n_lines, n_lines * n_along),
    )
    return phi0, E


def bordered_solve(ua, U, conditions):
    """z of u = u_a + U z that meets the conditions a_i · u + b_i · z = c_i.

    ua: (n,); U: (n, n_z); conditions: a list of (a, b, c) blocks, ``a`` a dense
    (n,) row or a sparse (k × n) block, ``b`` the matching (n_z,) or (k × n_z)
    coefficients of z, ``c`` a scalar or (k,).  Together the blocks must give n_z
    conditions.  Returns z (n_z,).
    """
    M = np.vstack([np.atleast_2d(a @ U) + b for a, b, _ in conditions])
    rhs = np.concatenate([np.atleast_1d(c - a @ ua) for a, _, c in conditions])
    return np.linalg.solve(M, rhs)


def rolling_conditions(
    disc, target, u, Wn, Wt, phi_rel, E, lines, axial, offset=None, torque=0.0, slip=None, coupling=None, drift=0.0
):
    """The rolling solve's conditions on z = (u0, s, c_l, d_l), as blocks for ``bordered_solve``.

    The load F1 = target (N); the axle torque M_t = Σ [p_n n_d-arm + p_t2 y1] w = 0 with the
    deformed lever arms y = x + u of the previous iterate u (so each iteration stays
    linear); per tread line in ``lines`` the closures E u2 − c_l = 0 and, if ``axial``,
    E u3 − d_l = 0.  Wn, Wt: penalty weights kn·w, kt·w on the active points; phi_rel:
    φ − φ0 of the active points (rad); E: the entry rows of ``entry_points``.  With
    ``lines`` empty (the start) z = (u0, s).

    Beyond free rolling (docs/model.md §9.5): ``Wt`` may be the circumferential
    tangent weights w D22 of the friction law, whose traction is w p_t2 = Wt g2 +
    ``offset`` (N per point); ``torque`` is the prescribed M_t (N·mm); ``slip``, if
    not None, replaces the torque condition by s = slip (mm/rad); ``coupling``, if not None, the
    sparse Q of the friction tangent on the stacked gaps (g2, g3), w p_t2 = Wt g2 + (Q g)_2 +
    offset (``traction.upstream_coupling``), with ``drift`` = tan α in g3.
    """
    tread, nl = disc.tread, len(lines)
    nz = 2 + (1 + axial) * nl
    a_load, b_u0, c_load = load_row(disc, Wn, target)
    b_load = np.zeros(nz)
    b_load[0] = b_u0
    # torque: Σ [kn a w (g + u0 − C u) lever_n + kt a w (s φ_rel + c − T2 u) y1] = 0
    y1, y2 = deformed_tread(disc, u)
    tn, tt = Wn * (y2 * (y1 / disc.geometry.drum.radius + 1.0)), Wt * y1  # deformed arms, n_d at y2
    n = tread.w.size
    tt3 = np.zeros(n)
    if coupling is not None:  # y1 · (Q g)_2 = (Q_22ᵀ y1) · g2 + (Q_23ᵀ y1) · g3
        lever = coupling[:n].T @ y1
        tt, tt3 = tt + lever[:n], lever[n:] if axial else tt3
    b_torque = np.zeros(nz)
    R0 = disc.geometry.tire.outer_radius
    b_torque[:2] = tn.sum(), tt @ phi_rel + drift * (tt3 @ phi_rel)  # g3 = d_l + (R0 + s) tan α φ_rel − u3
    for j, k in enumerate(lines):
        b_torque[2 + j] = tt[tread.line == k].sum()
        if axial:
            b_torque[2 + nl + j] = tt3[tread.line == k].sum()
    c_torque = -(tn @ tread.gap_shape) - R0 * drift * (tt3 @ phi_rel)
    if offset is not None:
        c_torque = c_torque - y1 @ offset
    if torque:  # the rows are over the model, the target over the whole tire
        c_torque = c_torque + torque / disc.mirror
    conditions = [(a_load, b_load, c_load)]
    if slip is None:
        conditions.append((-(disc.normal.T @ tn + tread.T2.T @ tt + tread.T3.T @ tt3), b_torque, c_torque))
    else:  # the slip prescribed (a slip ratio): s = slip, the torque an output
        b_slip = np.zeros(nz)
        b_slip[1] = 1.0
        conditions.append((np.zeros(disc.n_dofs), b_slip, float(slip)))
    for k, T in enumerate([tread.T2, tread.T3][: (1 + axial) * (nl > 0)]):
        b = np.zeros((nl, nz))  # closures: E u2 − c_l = 0, E u3 − d_l = 0
        b[:, 2 + k * nl : 2 + (k + 1) * nl] = -np.eye(nl)
        conditions.append((E[lines] @ T, b, np.zeros(nl)))
    return conditions

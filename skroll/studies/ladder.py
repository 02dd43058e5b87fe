"""The meshes of an accuracy ladder and the transfer from rung to rung: the rung counts, the coarsest
rung's counts from a contact length, the fine zone kept around the patch, a scene on a rung's mesh
and sector, and a rung's start interpolated from the rung before (docs/numerics.md#accuracy-on-request).
"""

import copy
import math

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from ..numerics.active_set import Start
from ..numerics.closure import entry_points
from ..scene import validate

# the fine zone is kept at least this many times the patch's half-angle
FINE_MARGIN = 2.0


def rung_counts(base, factor, k, plane_strain=False):
    """(n_fine, n_radial, n_axial) of rung k: base × factor^k, rounded (n_axial kept in plane strain)."""
    n = [max(1, int(round(c * factor**k))) for c in base]
    n[0] = _even(base[0] * factor**k)
    if plane_strain:
        n[2] = base[2]
    return tuple(n)


def _even(x):
    """The even integer nearest x (a node on φ = 0, where the patch is), at least 2."""
    return max(2, 2 * int(round(x / 2.0)))


def coarse_counts(acc, tire, length, fine_half_angle, plane_strain=False):
    """The coarsest rung's (n_fine, n_radial, n_axial) from a contact length (mm).

    The circumferential spacing h_c = length / elements_per_contact_length; at least
    elements_per_thickness radial elements, more where they would be over 3 h_c thick, and
    elements_per_half_width axial elements, more where they would be over 4 h_c wide.
    """
    R0, Ri = tire["outer_radius"], tire["inner_radius"]
    hc = length / acc["elements_per_contact_length"]
    n_fine = max(4, _even(2.0 * fine_half_angle * R0 / hc))
    n_radial = max(acc["elements_per_thickness"], int(math.ceil((R0 - Ri) / (3.0 * hc))))
    half_width = 0.5 * max(tire["tread_width"], tire["base_width"])
    n_axial = 1 if plane_strain else max(acc["elements_per_half_width"], int(math.ceil(half_width / (4.0 * hc))))
    return n_fine, n_radial, n_axial


def fine_zone_for(patch_half_angle, fine_half_angle, sector_half_angle):
    """(new fine half-angle, adapted?): at least FINE_MARGIN × the patch, inside 0.9 of the sector."""
    want = FINE_MARGIN * patch_half_angle
    if want <= fine_half_angle:
        return fine_half_angle, False
    return min(want, 0.9 * sector_half_angle), True


def interpolate_nodal(sector_from, values, sector_to):
    """Nodal values (n_nodes, k) on ``sector_from`` interpolated trilinearly in (r, φ, ξ) onto ``sector_to``."""
    r, phi, xi = sector_from.r, sector_from.phi, sector_from.xi
    v = np.asarray(values, dtype=float).reshape(len(xi), len(r), len(phi), -1).copy()
    if sector_from.periodic:  # the layer φ = +π is unused (the elements take φ = −π's nodes): copy it
        v[:, :, -1] = v[:, :, 0]
    axes = (xi, r, phi)
    fn = RegularGridInterpolator(axes, v, method="linear", bounds_error=False, fill_value=None)
    Z, R, P = np.meshgrid(sector_to.xi, sector_to.r, sector_to.phi, indexing="ij")
    pts = np.column_stack([np.clip(c.ravel(), a[0], a[-1]) for c, a in zip((Z, R, P), axes)])
    return fn(pts)


def transfer(result, disc):
    """A ``Start`` on ``disc`` from the rolling ``result`` of another mesh (same tire, drum, sector kind).

    u trilinearly interpolated node by node, u0 and s taken over, the contact set from the
    interpolated overlap, the closures c_l = u2(φ0_l), d_l = u3(φ0_l) re-derived; the operators and
    the factorization are built anew (nothing of the old mesh is reused but the state).
    """
    old = result.start
    n_old = old.disc.n_dofs
    u_old = old.x[:n_old].reshape(-1, 3)
    u = interpolate_nodal(old.disc.sector, u_old, disc.sector).ravel()
    u[disc.sector.fixed] = 0.0
    u0, s = float(old.x[n_old]), float(old.x[n_old + 1])
    tread = disc.tread
    overlap = tread.gap_shape + u0 - disc.normal @ u
    active = overlap > 0
    phi0, E = entry_points(np.where(active, np.maximum(overlap, 1e-12), np.minimum(overlap, -1e-12)), tread.phi)
    lines = np.flatnonzero(np.isfinite(phi0))
    c = (E @ (tread.T2 @ u))[lines]
    d = (E @ (tread.T3 @ u))[lines] if not disc.sector.plane_strain else np.zeros(0)
    x = np.concatenate([u, [u0, s], c, d])
    return Start("rolling", disc, (None,), {}, active, x, None)


def with_mesh(scene, counts=None, fine_half_angle=None, sector=False):
    """A copy of the scene with the mesh counts, fine zone and sector (half-angle, None = full ring; False: kept)."""
    s = copy.deepcopy(scene)
    m = s["mesh"]
    if counts is not None:
        m["n_fine"], m["n_radial"], m["n_axial"] = (int(c) for c in counts)
    if fine_half_angle is not None:
        m["fine_half_angle"] = float(fine_half_angle)
    if sector is not False:
        if sector is None:  # the sector ends are unused on the ring; ±π keep any fine zone valid
            m["full_revolution"] = True
            m["phi_minus"], m["phi_plus"] = -math.pi, math.pi
        else:
            m["full_revolution"] = False
            m["phi_minus"], m["phi_plus"] = -float(sector), float(sector)
    s["accuracy"]["target"] = 0.0  # a rung is one solve
    return validate(s)


def sector_half_angle(scene):
    m = scene["mesh"]
    return None if m["full_revolution"] else min(-m["phi_minus"], m["phi_plus"])


def _sector_name(half):
    return "full ring" if half is None else f"±{half:.4g} rad"


def _disc(scene, force):
    from ..checks.size import discretization
    from ..model import resolve

    return discretization(resolve(scene), None, "roll", force)

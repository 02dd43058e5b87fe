"""Results: the summary that becomes ``results.json`` and the fields of ``fields.vtu``.

Pressures are evaluated at the tread quadrature points, where the penalty
law holds (at the nodes the bilinear trace of u cannot follow the parabolic
gap, and kn·(g° − u_n) there is off by kn·h²/(12 R), several MPa at
kn = 2000 MPa/mm).  The profile along x3 = 0 is extrapolated from the two
point lines nearest that plane as an even function of x3:
p(0) = (p1 δ2² − p2 δ1²)/(δ2² − δ1²).
"""

import math
import resource
import sys
from dataclasses import dataclass

import numpy as np

from .assembly import to_tensor
from .contact import patch_extent
from .scene import SceneError

SMALL_STRAIN_LIMIT = 0.15  # largest approach u0 accepted, as a fraction of the rubber thickness


class ScopeError(SceneError):
    """The scene solved, but lies outside what the model can represent."""


@dataclass
class Result:
    """A solve's outcome: ``summary`` (the content of results.json) and VTU fields."""

    summary: dict
    sector: object
    point_data: dict
    cell_data: dict

    def __getitem__(self, key):
        return self.summary[key]

    @classmethod
    def of(cls, scene, disc, summary, u, pressure, cell_data):
        mesh = disc.sector.mesh
        head = {"mode": summary.pop("mode"), "converged": summary.pop("converged"), "scene": scene,
                "mesh": {"elements": int(mesh.nelements), "nodes": int(mesh.p.shape[1]), "dofs": int(u.size),
                         "free_dofs": int((~disc.sector.fixed).sum()), "tread_points": int(disc.surface.n_points),
                         "half_model": disc.mirror == 2.0}}
        point_data = {"displacement": u.reshape(-1, 3), "contact_pressure": nodal_pressure(disc, pressure)}
        return cls({**head, **summary}, disc.sector, point_data, cell_data)


def nodal_pressure(disc, pressure):
    """Lumped L2 projection of point pressures onto the tread nodes (0 elsewhere)."""
    n = disc.surface.n_points
    N = disc.surface.interpolation[:n, 0::3]
    w = disc.surface.weight.ravel()
    mass = N.T @ w
    out = np.zeros(N.shape[1])
    on = mass > 0
    out[on] = (N.T @ (w * pressure))[on] / mass[on]
    return out


def central_line_values(disc, values):
    """(x2, values at x3 = 0) extrapolated from the two point lines nearest x3 = 0."""
    values = values.reshape(disc.surface.weight.shape)
    if disc.sector.plane_strain:  # the solution does not depend on x3
        return disc.surface.x[1][0], values[0]
    x3 = disc.surface.x[2][:, 0]
    on_plane = np.flatnonzero(np.abs(x3) < 1e-9)
    if on_plane.size:  # nodal rule: a line of points lies on x3 = 0
        return disc.surface.x[1][on_plane[0]], values[on_plane[0]]
    order = np.flatnonzero(x3 > 0)[np.argsort(x3[x3 > 0])][:2]
    (d1, d2), (v1, v2) = x3[order], values[order]
    return disc.surface.x[1][order[0]], (v1 * d2**2 - v2 * d1**2) / (d2**2 - d1**2)


def contact_summary(disc, overlap, pressure):
    """Contact patch measures and the central profile (mm, mm², MPa)."""
    scene = disc.scene
    R0, H0 = scene["tire"]["outer_radius"], scene["tire"]["tread_width"]
    kn = scene["contact"]["normal_penalty"]
    phi = disc.sector.phi
    x2, d0 = central_line_values(disc, overlap)
    start, end = patch_extent(x2, d0, R0 * math.sin(phi[0]), R0 * math.sin(phi[-1]))
    shape = disc.surface.weight.shape
    x3 = disc.surface.x[2][:, 0]
    column = int(np.argmin(np.abs(disc.surface.x[1][0] - 0.5 * (start + end)))) if np.isfinite(start) else 0
    lo_edge = 0.0 if disc.mirror == 2.0 else -0.5 * H0
    if disc.sector.plane_strain:
        width = H0 if np.isfinite(start) else 0.0
    else:
        a, b = patch_extent(x3, overlap.reshape(shape)[:, column], lo_edge, 0.5 * H0)
        width = float((b - a) * disc.mirror) if np.isfinite(a) else 0.0
    k = int(np.argmax(pressure))
    contact = {
        "length_mm": float(end - start) if np.isfinite(start) else 0.0,
        "width_mm": width,
        "area_mm2": float(disc.mirror * disc.surface.weight.ravel()[overlap > 0].sum()),
        "peak_pressure_MPa": float(pressure[k]),
        "peak_pressure_x2_mm": float(disc.surface.x[1].ravel()[k]),
        "peak_pressure_x3_mm": float(disc.surface.x[2].ravel()[k]),
        "x2_start_mm": float(start),
        "x2_end_mm": float(end),
    }
    profile = {"x2_mm": x2.tolist(), "pressure_MPa": (kn * np.maximum(d0, 0.0)).tolist()}
    return contact, profile


def check_scope(scene, approach, overlap, disc):
    """Refuse results outside the small-strain range or cut by the sector edge."""
    thickness = scene["tire"]["outer_radius"] - scene["tire"]["inner_radius"]
    if approach > SMALL_STRAIN_LIMIT * thickness:
        raise ScopeError(
            f"operation.load = {scene['operation']['load']:g} N compresses the rubber by u0 = {approach:.3g} mm, "
            f"{100 * approach / thickness:.1f} % of its thickness {thickness:g} mm: beyond the small-strain "
            f"range of the model ({100 * SMALL_STRAIN_LIMIT:.0f} %); lower the load or use a thicker tire"
        )
    closed = (overlap > 0).reshape(disc.surface.weight.shape).any(axis=0)
    q = scene["mesh"]["quadrature"]
    if closed[:q].any() or closed[-q:].any():
        raise ScopeError(
            f"the contact patch reaches the sector edge (mesh.phi_minus = {scene['mesh']['phi_minus']:g}, "
            f"mesh.phi_plus = {scene['mesh']['phi_plus']:g} rad): widen the sector"
        )


def elastic_stress_fields(disc, u, shear_modulus, viscous_stress=None):
    """Element-mean Cauchy stress (MPa) of σ = K Θ I + 2 G e (+ viscous stress)."""
    dx = disc.basis.dx
    # the discretization's strain: with B̄ its trace is the element-mean dilatation, its deviator dev ε
    eps = to_tensor(disc.strain(u).reshape((6,) + dx.shape))  # (3, 3, ne, nq)
    theta = np.trace(eps)
    dev = eps - np.eye(3)[:, :, None, None] * theta / 3.0
    sigma = disc.scene["rubber"]["bulk_modulus"] * theta * np.eye(3)[:, :, None, None] + 2.0 * shear_modulus * dev
    if viscous_stress is not None:
        sigma = sigma + viscous_stress
    mean = (sigma * dx).sum(-1) / dx.sum(-1)  # (3, 3, ne)
    s = mean - np.eye(3)[:, :, None] * np.trace(mean) / 3.0
    return {
        "stress": mean.transpose(2, 0, 1).reshape(-1, 9),
        "mises_stress": np.sqrt(1.5 * np.einsum("ije,ije->e", s, s)),
        "hydrostatic_pressure": -np.trace(mean) / 3.0,
    }


def peak_memory_mb():
    """Peak resident memory of this process (MB)."""
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return rss / 1024.0**2 if sys.platform == "darwin" else rss / 1024.0

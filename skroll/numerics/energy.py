"""Energy terms of the rolling tire, per radian of rotation (docs/model.md §6).

Per radian the drum delivers the work F_R,drum (R0 + s); the rubber dissipates
P = ∫ S^v : ∂e^v/∂φ dV and, in a sector, the energy W stored in the material leaving
through φ+ is carried out (N·mm/rad):

    F_R,drum (R0 + s) = P + ∫_{φ+} W dA_φ,     F_R = P/(R0 + s),   E_out = ∫_{φ+} W dA_φ/(R0 + s),

and the stress power ∫ σ : ∂ε/∂φ dV = P + [W] is a third, independent route to the
same balance.  Integrals over the model are multiplied by ``disc.mirror`` to the
whole tire.  Arrays: strains are (6, n_points) in cylindrical components, the
dilatation Θ (n_points,) (the element-mean dilatation under B̄), point = element·n_q + q.
"""

import numpy as np

from . import material
from .tensor import double_dot, element_mean


def dissipated_power(disc, density):
    """P = mirror ∫ f̃ S^v:S^v dV (N·mm/rad) from the march's density (n_rows, n_phi) on the point rows (MPa/rad)."""
    pts = disc.points
    return disc.mirror * float((pts.dx[pts.rows] * density).sum())


def stored_energy_out(disc, rubber, theta, e, ev):
    """mirror ∫ W over the last element layer / its angle (N·mm/rad): the stored energy leaving per radian.

    On a closed ring nothing leaves: the energy goes round and is dissipated.
    """
    if disc.sector.periodic:
        return 0.0
    W = outlet_energy_density(disc, rubber, theta, e, ev)
    return disc.mirror * float(W @ disc.points.dx[disc.points.outlet]) / disc.points.outlet_step


def outlet_energy_density(disc, rubber, theta, e, ev):
    """W (MPa) at the points of the last element layer (``disc.points.outlet``), where the stored energy leaves."""
    out = disc.points.outlet
    return material.strain_energy(theta[out], e[:, out], ev[:, out], rubber)


def power_W(force_N, speed):
    """The power (W) of a force (N) at a speed (mm/s): F V."""
    return force_N * speed * 1e-3


def stress_power(disc, rubber, theta, e, ev):
    """mirror ∫ σ : ∂ε/∂φ dV = mirror ∫ [K Θ ∂Θ/∂φ + (2 G e + S^v) : ∂e/∂φ] dV (N·mm/rad), along the point rows."""
    pts = disc.points
    rows = pts.rows
    phi = pts.phi[rows]
    e_r, th_r = e[:, rows], theta[rows]
    density = rubber.bulk_modulus * th_r * row_derivative(th_r, phi) + double_dot(
        material.deviatoric_stress(e_r, ev[:, rows], rubber), row_derivative(e_r, phi)
    )
    return disc.mirror * float((density * pts.dx[rows]).sum())


def contact_forces(disc, p_n, p_t2, u):
    """Load F1, drum force F_R,drum (N), axle torque M_t (N·mm) and axle force along x2 (N) of the tractions.

    p_n, p_t2: normal and circumferential tractions at the tread points (MPa);
    u: the displacement, whose tread values give the deformed lever arms.
    """
    tread, mirror, Rd = disc.tread, disc.mirror, disc.geometry.drum.radius
    y1, y2 = deformed_tread(disc, u)
    return {
        "load": mirror * (tread.w @ p_n),
        "drum_force": mirror * float(tread.w @ p_t2),
        "torque": mirror * (tread.w @ (p_n * y2 * (y1 / Rd + 1.0) + p_t2 * y1)),
        "axle_force_x2": mirror * float(tread.w @ (p_n * tread.x2 / Rd + p_t2)),
    }


def deformed_tread(disc, u):
    """(y1, y2) = x + u at the tread points (mm)."""
    t = disc.tread
    y = (disc.interpolation @ u).reshape(3, -1)
    return t.x1 + y[0], t.x2 + y[1]


def heat_source(disc, rubber, e, ev, omega):
    """Element means of the dissipated power density ω f̃ S^v:S^v (W/m³; 1 MPa/s = 10⁶ W/m³)."""
    dx = disc.basis.dx
    return element_mean((omega * material.dissipation_per_radian(e, ev, rubber)).reshape(dx.shape) * 1e6, dx)


def row_derivative(f, phi):
    """∂f/∂φ along the last axis, second order on the non-uniform point spacing of each row."""
    d = np.empty_like(f)
    h1, h2 = phi[..., 1:-1] - phi[..., :-2], phi[..., 2:] - phi[..., 1:-1]
    d[..., 1:-1] = (
        -h2 / (h1 * (h1 + h2)) * f[..., :-2] + (h2 - h1) / (h1 * h2) * f[..., 1:-1] + h1 / (h2 * (h1 + h2)) * f[..., 2:]
    )
    d[..., 0] = (f[..., 1] - f[..., 0]) / (phi[..., 1] - phi[..., 0])
    d[..., -1] = (f[..., -1] - f[..., -2]) / (phi[..., -1] - phi[..., -2])
    return d

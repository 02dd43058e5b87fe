"""Structured hexahedral mesh of the tire sector, with its row structure.

The rubber ring between the rim radius Ri and the tread radius R0 is meshed in
tensor coordinates (r, φ, ξ) and mapped to Cartesian coordinates

    x1 = r cos φ,   x2 = r sin φ,   x3 = ξ · w(r) / 2,

where w(r) = Hi + (H0 − Hi)(r − Ri)/(R0 − Ri) is the width of the trapezoid
cross-section at radius r (lengths in mm, angles in rad).  ξ runs over [−1, 1]
(full model), [0, 1] (half model, x3 ≥ 0) or, in plane strain, x3 spans the
tread width H0 with a single element layer.

Node (ir, iφ, iz) has index iφ + nφ·ir + nφ·nr·iz and element (ir, iφ, iz)
has index iφ + (nφ−1)·ir + (nφ−1)(nr−1)·iz (the ordering of
``MeshHex.init_tensor``), so the elements of one circumferential row — same
radial and axial index — are contiguous and ordered by φ.
"""

from dataclasses import dataclass

import numpy as np
from skfem import MeshHex


@dataclass(frozen=True)
class SectorMesh:
    """The sector mesh and the tensor structure the solvers march along.

    ``mesh`` is the Cartesian scikit-fem mesh; ``r``, ``phi``, ``xi`` are the
    node coordinates of the tensor grid; ``fixed`` masks the constrained
    degrees of freedom (dof = 3·node + component).
    """

    mesh: MeshHex
    r: np.ndarray
    phi: np.ndarray
    xi: np.ndarray
    half_model: bool
    plane_strain: bool
    fixed: np.ndarray
    periodic: bool = False

    @property
    def shape(self):
        """Element counts (n_radial, n_phi, n_axial)."""
        return len(self.r) - 1, len(self.phi) - 1, len(self.xi) - 1

    @property
    def element_index(self):
        """(3, n_elements) radial, angular and axial index of every element."""
        nr, nphi, nz = self.shape
        iz, ir, iphi = np.unravel_index(np.arange(nr * nphi * nz), (nz, nr, nphi))
        return np.vstack([ir, iphi, iz])

    @property
    def element_rows(self):
        """(n_rows, n_phi) element indices; row k holds one (ir, iz) pair, by φ."""
        nr, nphi, nz = self.shape
        return np.arange(nr * nphi * nz).reshape(nz * nr, nphi)

    def node(self, ir, iphi, iz):
        """Node index of tensor position (ir, iφ, iz); accepts arrays.

        On a closed ring (``periodic``) the layer φ = +π is the layer φ = −π.
        """
        nphi, nr = len(self.phi), len(self.r)
        iphi = np.asarray(iphi)
        if self.periodic:
            iphi = iphi % (nphi - 1)
        return iphi + nphi * np.asarray(ir) + nphi * nr * np.asarray(iz)


def point_rows(element_rows, n_points):
    """(n_rows · n_points, n_phi) quadrature-point indices of every point row.

    Point q of element e has index e·n_points + q; a point row collects the
    same-name point q of every element of an element row, ordered by φ.
    """
    p = element_rows[:, None, :] * n_points + np.arange(n_points)[None, :, None]
    return p.reshape(-1, element_rows.shape[1])


def graded_angles(phi_minus, phi_plus, fine_half_angle, n_fine, growth):
    """Node angles: n_fine uniform elements on [−a, a], geometric growth outside.

    Each side grows from the fine step h = 2a/n_fine with ratio ≤ ``growth``
    (the ratio is lowered so that the last element ends exactly at φ±).
    """
    h = 2.0 * fine_half_angle / n_fine
    fine = np.linspace(-fine_half_angle, fine_half_angle, n_fine + 1)
    left = fine_half_angle + _growing_steps(-phi_minus - fine_half_angle, h, growth).cumsum()
    right = fine_half_angle + _growing_steps(phi_plus - fine_half_angle, h, growth).cumsum()
    return np.concatenate([-left[::-1], fine, right])


def _growing_steps(length, h, growth):
    """Steps h·q, h·q², … with q ≤ growth whose sum is exactly ``length``."""
    if growth == 1.0 or length <= h * growth:
        n = max(1, int(round(length / h)))
        return np.full(n, length / n)
    n = int(np.ceil(np.log1p(length * (growth - 1.0) / (h * growth)) / np.log(growth)))
    k = np.arange(1, n + 1)
    if n * h >= length:
        return np.full(n, length / n)
    lo, hi = 1.0, growth
    for _ in range(200):  # bisection on the ratio; the sum is monotone in q
        q = 0.5 * (lo + hi)
        lo, hi = (q, hi) if (h * q**k).sum() < length else (lo, q)
    steps = h * (0.5 * (lo + hi)) ** k
    return steps * (length / steps.sum())


def radial_nodes(inner_radius, outer_radius, n_radial, radial_ratio):
    """Radii of the node layers; innermost over outermost element thickness = ratio."""
    if n_radial == 1 or radial_ratio == 1.0:
        return np.linspace(inner_radius, outer_radius, n_radial + 1)
    steps = radial_ratio ** (-np.arange(n_radial) / (n_radial - 1))
    return inner_radius + (outer_radius - inner_radius) * np.concatenate([[0.0], steps.cumsum()]) / steps.sum()


def build_mesh(geometry):
    """The sector mesh of a ``skroll.model.Geometry``: its tire's section by its mesh specification."""
    tire, m = geometry.tire, geometry.mesh
    r = radial_nodes(tire.inner_radius, tire.outer_radius, m.n_radial, m.radial_ratio)
    periodic = m.full_revolution
    phi_minus, phi_plus = (-np.pi, np.pi) if periodic else (m.phi_minus, m.phi_plus)
    phi = graded_angles(phi_minus, phi_plus, m.fine_half_angle, m.n_fine, m.growth)
    if m.plane_strain:
        xi = np.array([-1.0, 1.0])
    elif m.half_model:
        xi = np.linspace(0.0, 1.0, m.n_axial + 1)
    else:
        xi = np.linspace(-1.0, 1.0, 2 * m.n_axial + 1)
    return sector_mesh(r, phi, xi, tire, half_model=m.half_model, plane_strain=m.plane_strain, periodic=periodic)


def sector_mesh(r, phi, xi, tire, half_model=False, plane_strain=False, periodic=False):
    """Map the tensor grid (r, φ, ξ) to the trapezoid ring sector and mark constraints.

    Constrained: every component on the rim r = Ri and on the faces φ = φ±;
    u3 on x3 = 0 in the half model; u3 everywhere in plane strain.  With
    ``periodic`` (phi spanning [−π, π]) the ring is closed: the elements of the
    last layer take the nodes of the layer φ = −π instead of their own, which
    stay in the node array unused and constrained (so the node numbering keeps
    its tensor structure).
    """
    R0, Ri = tire.outer_radius, tire.inner_radius
    H0, Hi = tire.tread_width, tire.base_width

    def x3(p):
        if plane_strain:
            return 0.5 * H0 * p[2]
        return 0.5 * p[2] * (Hi + (H0 - Hi) * (p[0] - Ri) / (R0 - Ri))

    mesh = MeshHex.init_tensor(r, phi, xi).morphed(lambda p: p[0] * np.cos(p[1]), lambda p: p[0] * np.sin(p[1]), x3)
    nphi, nr, nz = len(phi), len(r), len(xi)
    iphi, ir, iz = np.meshgrid(np.arange(nphi), np.arange(nr), np.arange(nz), indexing="ij")
    iphi, ir, iz = iphi.ravel(), ir.ravel(), iz.ravel()
    node = iphi + nphi * ir + nphi * nr * iz
    fixed = np.zeros((mesh.p.shape[1], 3), dtype=bool)
    if periodic:
        wrap = np.arange(mesh.p.shape[1])
        last = iphi == nphi - 1
        wrap[node[last]] = node[last] - (nphi - 1)
        mesh = MeshHex(mesh.p, wrap[mesh.t])
        fixed[node[(ir == 0) | last]] = True
    else:
        fixed[node[(ir == 0) | (iphi == 0) | (iphi == nphi - 1)]] = True
    if plane_strain:
        fixed[:, 2] = True
    elif half_model:
        fixed[node[iz == 0], 2] = True
    return SectorMesh(
        mesh, np.asarray(r), np.asarray(phi), np.asarray(xi), half_model, plane_strain, fixed.ravel(), periodic
    )

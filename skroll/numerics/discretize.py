"""Everything a solve needs from the mesh, built once per scene.

Dirichlet conditions (all homogeneous here) are imposed by zeroing the rows
and columns of constrained dofs and putting 1 on the diagonal, which keeps
the 3×3 node blocks that smoothed aggregation wants.  Operators that map
displacements to surface or quadrature-point values get the constrained
columns zeroed, so products with them are already constrained.
"""

import logging
import time
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from ..errors import SceneError
from .assembly import element_dofs, element_gradients, internal_force, quadrature_basis, stiffness, strain
from .contact import initial_penetration, normal_operator
from .linsolve import rigid_body_modes
from .mesh import SectorMesh, build_mesh, is_sharp, point_rows
from .surface import TreadSurface, tread_surface

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PointGeometry:
    """The quadrature points as the viscous march sees them.

    phi: (n_points,) angle of each point (rad; point = element·n_q + q); dx:
    (n_points,) volume weights (mm³); rows: (n_rows, n_phi) point indices of
    every point row, by φ (``mesh.point_rows``); outlet: the points of the last
    element of every row, and outlet_step its angular size (rad), where the
    stored energy leaves the sector.
    """

    phi: np.ndarray
    dx: np.ndarray
    rows: np.ndarray
    outlet: np.ndarray
    outlet_step: float


@dataclass(frozen=True)
class TreadLines:
    """The tread points flattened line-major, with the line structure the rolling solve needs.

    x1, x2: (n,) reference coordinates (mm); w: (n,) area weights (mm²); phi:
    (n_lines, n_along) angles (rad); line: (n,) the line of each point;
    gap_shape: (n,) g° at zero approach (mm, ``contact.initial_penetration``);
    T2, T3: sparse (n × n_dofs) maps u ↦ u2, u3 at the points.
    """

    x1: np.ndarray
    x2: np.ndarray
    w: np.ndarray
    phi: np.ndarray
    line: np.ndarray
    gap_shape: np.ndarray
    T2: sp.csr_matrix
    T3: sp.csr_matrix


@dataclass(frozen=True)
class Discretization:
    """Mesh, quadrature and constrained operators of one geometry (``skroll.model.Geometry``).

    ``mirror`` multiplies integrals over the model to the whole tire (2 for
    the half model); ``normal`` maps u to u_n at the tread points.
    """

    geometry: object  # skroll.model.Geometry: the tire, drum and mesh records it was built from
    sector: SectorMesh
    basis: object
    surface: TreadSurface
    interpolation: sp.csr_matrix
    normal: sp.csr_matrix
    rigid_modes: np.ndarray
    mirror: float

    @property
    def n_dofs(self):
        return self.sector.fixed.size

    def stiffness(self, shear_modulus, bulk_modulus):
        """Constrained stiffness of σ = K Θ I + 2 G e for the given G and K (MPa)."""
        t = time.perf_counter()
        K = stiffness(self.basis, bulk_modulus, shear_modulus, self.geometry.mesh.volumetric)
        K = constrain(K, self.sector.fixed)
        log.debug("stiffness assembled in %.2f s (%d nonzeros)", time.perf_counter() - t, K.nnz)
        return K

    @cached_property
    def _points(self):
        """(element gradients, point weights, element dofs) of the quadrature points."""
        return element_gradients(self.basis), self.basis.dx, element_dofs(self.sector.mesh)

    def strain(self, u):
        """Strain (6, n_points) at the quadrature points from u, constrained dofs taken as 0."""
        return strain(*self._points, np.where(self.sector.fixed, 0.0, u), self.geometry.mesh.volumetric)

    @cached_property
    def points(self):
        """The ``PointGeometry`` of the quadrature points."""
        basis = self.basis
        ne, nq = basis.dx.shape
        x = basis.mapping.F(basis.X).reshape(3, -1)
        last = self.sector.element_rows[:, -1]
        return PointGeometry(
            phi=np.arctan2(x[1], x[0]),
            dx=basis.dx.ravel(),
            rows=point_rows(self.sector.element_rows, nq),
            outlet=(last[:, None] * nq + np.arange(nq)).ravel(),
            outlet_step=float(np.diff(self.sector.phi)[-1]),
        )

    @cached_property
    def tread(self):
        """The ``TreadLines`` of the tread points."""
        surf, n, tire = self.surface, self.surface.n_points, self.geometry.tire
        shape = surf.weight.shape
        x1, x2 = surf.x[0].ravel(), surf.x[1].ravel()
        radius = None  # the flat tread: every point at R0
        if self.sector.tread is not None or not is_sharp(tire):  # the section radius R(x3) of the points
            radius = surf.interpolation[:n, 0::3] @ np.hypot(*self.sector.mesh.p[:2])
        return TreadLines(
            x1=x1,
            x2=x2,
            w=surf.weight.ravel(),
            phi=np.arctan2(surf.x[1], surf.x[0]),
            line=np.repeat(np.arange(shape[0]), shape[1]),
            gap_shape=initial_penetration(x2, 0.0, tire.outer_radius, self.geometry.drum.radius, x1, radius),
            T2=self.interpolation[n : 2 * n],
            T3=self.interpolation[2 * n :],
        )

    def internal_force(self, stress):
        """Constrained nodal forces ∫ Bᵀ σ dV (N) of a stress (6, n_points) at the points (MPa)."""
        f = internal_force(*self._points, stress, self.n_dofs, self.geometry.mesh.volumetric)
        f[self.sector.fixed] = 0.0
        return f


def constrain(A, fixed):
    """P A P + (I − P), P the projection onto the free dofs."""
    free = sp.diags((~fixed).astype(float))
    return (free @ A @ free + sp.diags(fixed.astype(float))).tocsr()


#: the scene sections a discretization depends on (with contact.quadrature, the ``Geometry``'s tread_quadrature)
GEOMETRY = ("tire", "drum", "mesh")


def for_geometry(geometry, disc=None):
    """``disc`` if it was built for ``geometry`` (a ``skroll.model.Geometry``), else a new discretization.

    Raises ``GeometryMismatch`` naming the sections that differ if ``disc`` was built for another geometry.
    """
    if disc is None:
        return discretize(geometry)
    changed = [s for s in (*GEOMETRY, "tread_quadrature") if getattr(disc.geometry, s) != getattr(geometry, s)]
    if changed:
        names = ", ".join("contact.quadrature" if s == "tread_quadrature" else f"[{s}]" for s in changed)
        raise GeometryMismatch(
            f"the discretization passed was built for another geometry ({names} differ): "
            "pass disc=None or discretize(model.geometry)"
        )
    return disc


class GeometryMismatch(SceneError):
    """A discretization passed for a geometry it was not built for."""


def discretize(geometry, sector=None):
    """Build the mesh (unless given), bases and contact operators of a ``skroll.model.Geometry``."""
    t = time.perf_counter()
    m = geometry.mesh
    sector = sector or build_mesh(geometry)
    basis = quadrature_basis(sector.mesh, m.quadrature)
    surface = tread_surface(sector, m.quadrature, geometry.tread_quadrature)
    free = sp.diags((~sector.fixed).astype(float))
    interpolation = (surface.interpolation @ free).tocsr()
    normal = normal_operator(interpolation, surface.x[1], geometry.drum.radius).tocsr()
    modes = rigid_body_modes(sector.mesh.p.T, sector.fixed)
    mirror = 2.0 if m.half_model and not m.plane_strain else 1.0
    log.info(
        "mesh: %d elements, %d nodes, %d dofs (%d free), %d tread points [%.2f s]",
        sector.mesh.nelements,
        sector.mesh.p.shape[1],
        sector.fixed.size,
        int((~sector.fixed).sum()),
        surface.n_points,
        time.perf_counter() - t,
    )
    return Discretization(geometry, sector, basis, surface, interpolation, normal, modes, mirror)

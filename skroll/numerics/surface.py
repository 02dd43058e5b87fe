"""Quadrature on the tread surface, arranged in circumferential lines.

The tread is the outer node layer of the structured mesh (with a shoulder
profile also the top of the side edges: ``SectorMesh.tread_path``, the node
columns (ir, iz) across the tread in order): quadrilateral facets (iφ, k)
between path columns k and k + 1, each with a Gauss rule of n×n points.  Point positions,
area weights and the interpolation operator come from the bilinear facet
(the trace of the trilinear hex), so they are exactly what a scikit-fem
``FacetBasis`` would give, but in the tensor order the contact law needs:
point (line, k) with the line at fixed x3 and k increasing with φ.
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


@dataclass(frozen=True)
class TreadSurface:
    """Tread quadrature points.

    x: (3, n_lines, n_along) reference positions (mm); weight: (n_lines,
    n_along) area weights (mm²); interpolation: sparse (3·n_points, n_dofs),
    row c·n_points + point, giving displacement component c at the points
    (points flattened line-major).
    """

    x: np.ndarray
    weight: np.ndarray
    interpolation: sp.csr_matrix

    @property
    def n_points(self):
        return self.weight.size


def gauss_rule(n):
    """Gauss–Legendre points and weights on [0, 1]."""
    s, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (s + 1.0), 0.5 * w


def tread_surface(sector, points_per_direction=2, rule="gauss"):
    """Quadrature points of the tread facets of a ``SectorMesh``.

    ``rule = "gauss"``: n×n Gauss points per facet.  ``rule = "nodal"``: the
    tread nodes themselves, each weighted by its lumped share of the facet
    areas (the trapezoidal rule): one contact constraint per node, which
    avoids the pressure oscillation of over-constrained Gauss-point penalty
    contact when kn·h is large compared with the modulus.
    """
    if rule == "nodal":
        return _nodal_surface(sector, tread_surface(sector, points_per_direction))
    _, nphi, _ = sector.shape
    path = sector.tread_path
    nz = path.shape[1] - 1  # facets across the tread
    p = sector.mesh.p
    ip, k = np.meshgrid(np.arange(nphi), np.arange(nz), indexing="ij")
    (ir, iz), (ir1, iz1) = path[:, k], path[:, k + 1]
    corners = np.stack(
        [
            sector.node(ir, ip, iz),
            sector.node(ir, ip + 1, iz),
            sector.node(ir1, ip, iz1),
            sector.node(ir1, ip + 1, iz1),
        ]
    )  # (4, nphi, nz)
    s, ws = gauss_rule(points_per_direction)
    # bilinear shape functions at (s_phi, s_z): N[a, qphi, qz]
    S, T = np.meshgrid(s, s, indexing="ij")
    N = np.stack([(1 - S) * (1 - T), S * (1 - T), (1 - S) * T, S * T])
    dNs = np.stack([-(1 - T), 1 - T, -T, T])
    dNt = np.stack([-(1 - S), -S, 1 - S, S])
    X = p[:, corners]  # (3, 4, nphi, nz)
    x = np.einsum("cafz,aij->cfizj", X, N)
    xs = np.einsum("cafz,aij->cfizj", X, dNs)
    xt = np.einsum("cafz,aij->cfizj", X, dNt)
    area = np.linalg.norm(np.cross(xs, xt, axis=0), axis=0) * ws[None, :, None, None] * ws[None, None, None, :]
    q = points_per_direction
    # axes (f, i, z, j) → lines (z, j), along (f, i)
    x = x.transpose(0, 3, 4, 1, 2).reshape(3, nz * q, nphi * q)
    weight = area.transpose(2, 3, 0, 1).reshape(nz * q, nphi * q)
    npts = weight.size
    node = np.broadcast_to(corners[:, :, None, :, None], (4, nphi, q, nz, q))
    shape = np.broadcast_to(N[:, None, :, None, :], (4, nphi, q, nz, q))
    node = node.transpose(0, 3, 4, 1, 2).reshape(4, npts)
    shape = shape.transpose(0, 3, 4, 1, 2).reshape(4, npts)
    point = np.broadcast_to(np.arange(npts), (4, npts))
    rows = np.concatenate([c * npts + point.ravel() for c in range(3)])
    cols = np.concatenate([3 * node.ravel() + c for c in range(3)])
    vals = np.tile(shape.ravel(), 3)
    interpolation = sp.csr_matrix((vals, (rows, cols)), shape=(3 * npts, 3 * sector.mesh.p.shape[1]))
    return TreadSurface(x, weight, interpolation)


def _nodal_surface(sector, gauss):
    """Tread nodes as quadrature points, weights lumped from a Gauss rule."""
    _, nphi, _ = sector.shape
    path = sector.tread_path
    # on a closed ring the node layer φ = +π is the layer φ = −π: take it once
    ip, k = np.meshgrid(np.arange(nphi + (0 if sector.periodic else 1)), np.arange(path.shape[1]), indexing="ij")
    node = sector.node(path[0][k], ip, path[1][k]).T  # (lines = path columns, along = iφ)
    n = gauss.n_points
    lumped = gauss.interpolation[:n, 0::3].T @ gauss.weight.ravel()
    weight = lumped[node]
    npts = node.size
    rows = np.concatenate([c * npts + np.arange(npts) for c in range(3)])
    cols = np.concatenate([3 * node.ravel() + c for c in range(3)])
    interpolation = sp.csr_matrix((np.ones(3 * npts), (rows, cols)), shape=(3 * npts, 3 * sector.mesh.p.shape[1]))
    return TreadSurface(sector.mesh.p[:, node], weight, interpolation)

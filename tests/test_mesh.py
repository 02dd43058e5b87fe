"""Mesh structure: grading, constraints and the rows the viscous march follows."""

import numpy as np
import pytest
from conftest import GRADED, MESH_8

from skroll.model import resolve
from skroll.numerics.assembly import quadrature_basis
from skroll.numerics.mesh import build_mesh, graded_angles, point_rows, radial_nodes
from skroll.scene import load_scene


def small_scene(*overrides):
    return load_scene(overrides=MESH_8 + GRADED + list(overrides))


@pytest.mark.parametrize("growth", [1.0, 1.1, 1.5])
def test_graded_angles_span_sector_with_uniform_fine_zone(growth):
    phi = graded_angles(-1.0, 0.8, 0.2, 10, growth)
    assert phi[0] == pytest.approx(-1.0) and phi[-1] == pytest.approx(0.8)
    h = np.diff(phi)
    assert (h > 0).all()
    fine = (phi[:-1] >= -0.2 - 1e-12) & (phi[1:] <= 0.2 + 1e-12)
    assert fine.sum() == 10 and np.allclose(h[fine], 0.04)
    ratio = h[1:] / h[:-1]
    assert ratio.max() <= growth * (1 + 1e-9)


def test_radial_nodes_grade_toward_tread():
    r = radial_nodes(272.8, 312.8, 5, 4.0)
    h = np.diff(r)
    assert r[0] == 272.8 and r[-1] == pytest.approx(312.8)
    assert h[0] / h[-1] == pytest.approx(4.0)


def test_trapezoid_cross_section_and_constraints():
    sc = small_scene("mesh.half_model=false")
    sm = build_mesh(resolve(sc).geometry)
    p = sm.mesh.p
    r = np.hypot(p[0], p[1])
    outer, inner = np.isclose(r, 312.8), np.isclose(r, 272.8)
    assert np.abs(p[2][outer]).max() == pytest.approx(149.0 / 2)
    assert np.abs(p[2][inner]).max() == pytest.approx(162.6 / 2)
    fixed = sm.fixed.reshape(-1, 3)
    assert fixed[inner].all()
    assert not fixed[outer & (np.abs(np.arctan2(p[1], p[0])) < 0.5)].any()


def test_half_model_and_plane_strain_constraints():
    sm = build_mesh(resolve(small_scene()).geometry)
    fixed = sm.fixed.reshape(-1, 3)
    on_plane = np.isclose(sm.mesh.p[2], 0.0)
    assert fixed[on_plane, 2].all() and sm.mesh.p[2].min() == 0.0
    ps = build_mesh(resolve(small_scene("mesh.half_model=false", "mesh.plane_strain=true")).geometry)
    assert ps.shape[2] == 1 and ps.fixed.reshape(-1, 3)[:, 2].all()


def test_element_index_matches_geometry():
    sm = build_mesh(resolve(small_scene("mesh.half_model=false")).geometry)
    ir, iphi, iz = sm.element_index
    centre = sm.mesh.p[:, sm.mesh.t].mean(axis=1)
    phi_mid = 0.5 * (sm.phi[iphi] + sm.phi[iphi + 1])
    assert np.allclose(np.arctan2(centre[1], centre[0]), phi_mid, atol=1e-12)
    r_mid = 0.5 * (sm.r[ir] + sm.r[ir + 1])
    sag = np.cos(0.5 * (sm.phi[iphi + 1] - sm.phi[iphi]))  # centroid lies on the chord
    assert np.allclose(np.hypot(centre[0], centre[1]), r_mid * sag, rtol=1e-12)
    assert (np.diff(np.sign(centre[2])[iz == 0]) == 0).all()


def test_point_rows_hold_same_name_points():
    """Along a point row on a uniform φ mesh, (r, x3) are equal and φ steps by Δφ."""
    sm = build_mesh(
        resolve(
            small_scene(
                "mesh.growth=1.0",
                "mesh.fine_half_angle=0.5",
                "mesh.phi_minus=-0.5",
                "mesh.phi_plus=0.5",
                "mesh.fine_half_angle=0.4",
            )
        ).geometry
    )
    basis = quadrature_basis(sm.mesh, 2)
    x = basis.mapping.F(basis.X).reshape(3, -1)
    rows = point_rows(sm.element_rows, basis.X.shape[1])
    xr = x[:, rows]
    r, phi = np.hypot(xr[0], xr[1]), np.arctan2(xr[1], xr[0])
    fine = np.abs(phi[0]) < 0.4  # the uniform part of the first row
    assert (np.diff(phi, axis=1) > 0).all()
    inner = slice(np.argmax(fine), len(fine) - np.argmax(fine[::-1]))
    assert np.allclose(r[:, inner], r[:, inner][:, :1], rtol=1e-12)
    assert np.allclose(xr[2][:, inner], xr[2][:, inner][:, :1], atol=1e-12)
    dphi = np.diff(phi[:, inner], axis=1)
    assert np.allclose(dphi, dphi[0, 0])


def test_full_revolution_closes_the_ring():
    sm = build_mesh(resolve(small_scene("mesh.full_revolution=true")).geometry)
    nr, nphi, nz = sm.shape
    assert sm.phi[0] == pytest.approx(-np.pi) and sm.phi[-1] == pytest.approx(np.pi)
    used = np.unique(sm.mesh.t)
    # every node layer but the duplicate at +π is used; the duplicate is unused and constrained
    assert used.size == nphi * (nr + 1) * (nz + 1)
    last = sm.node(np.arange(nr + 1)[:, None], np.full((nr + 1, 1), nphi), np.arange(nz + 1)[None, :])
    assert np.array_equal(
        last, sm.node(np.arange(nr + 1)[:, None], np.zeros((nr + 1, 1), int), np.arange(nz + 1)[None, :])
    )
    fixed = sm.fixed.reshape(-1, 3)
    r = np.hypot(sm.mesh.p[0], sm.mesh.p[1])
    assert not fixed[used, :2][~np.isclose(r[used], 272.8)].any()  # no φ faces: only the rim holds u1, u2

"""The VTU fields of a static solve, each against an evaluation written here.

stress: element-mean Cauchy stress recomputed from the displacement with
scikit-fem's own gradient of the field; hydrostatic_pressure and mises_stress
from their definitions and the sign of the pressure under the patch;
contact_pressure integrated over the tread with lumped areas computed from the
mesh facets, against the prescribed load.
"""

import numpy as np
import pytest
from conftest import COARSE_FIELDS
from skfem import Basis, ElementHex1, ElementVector

from skroll.model import resolve
from skroll.numerics.discretize import discretize
from skroll.scene import load_scene
from skroll.static import solve_static

INTORDER = {2: 3, 3: 5}  # n Gauss points per direction = skfem intorder 2n − 1


def coarse(*overrides):
    return load_scene(overrides=COARSE_FIELDS + list(overrides))


_SOLVES = {}


def solved(*overrides):
    """(scene, discretization, result), one solve per set of overrides in this module."""
    if overrides not in _SOLVES:
        sc = coarse(*overrides)
        disc = discretize(resolve(sc).geometry)
        _SOLVES[overrides] = sc, disc, solve_static(sc, disc)
    return _SOLVES[overrides]


def displacement_gradient(disc, u_nodes):
    """∇u (3, 3, ne, nq) at the quadrature points, by scikit-fem's interpolation of the vector field."""
    vb = Basis(disc.sector.mesh, ElementVector(ElementHex1()), intorder=INTORDER[disc.geometry.mesh.quadrature])
    assert np.allclose(vb.dx, disc.basis.dx, rtol=1e-14)  # the same points and weights
    field = np.zeros(vb.N)
    field[vb.nodal_dofs] = u_nodes.T  # nodal_dofs[c, node] ↔ u[node, c]
    return vb.interpolate(field).grad, vb.dx


def reference_stress(disc, u_nodes, bulk, shear):
    """Element-mean σ = K Θ I + 2 G dev ε, Θ the element-mean dilatation under B̄ (ne, 3, 3)."""
    grad, dx = displacement_gradient(disc, u_nodes)
    eps = 0.5 * (grad + grad.transpose(1, 0, 2, 3))
    tr = np.einsum("iieq->eq", eps)
    dev = eps - np.eye(3)[:, :, None, None] * tr / 3.0
    if disc.geometry.mesh.volumetric == "bbar":
        tr = np.broadcast_to(((tr * dx).sum(1) / dx.sum(1))[:, None], tr.shape)
    sigma = bulk * tr * np.eye(3)[:, :, None, None] + 2.0 * shear * dev
    return ((sigma * dx).sum(-1) / dx.sum(-1)).transpose(2, 0, 1)


# Two evaluations of the same sums (8 nodes × up to 27 points) in a different order:
# roundoff only, bounded by n·ε ≈ 200 · 1.1e-16 ≈ 2e-14 of the largest component; measured
# 6e-16 (stress), 1.4e-16 (Mises).  1e-14 is ~20× the measurement, and any wrong term
# (a sign, a factor 2, a wrong modulus) changes the fields by O(1).
ROUNDOFF = 1e-14


@pytest.mark.parametrize("volumetric", ["bbar", "full"])
def test_element_mean_stress_from_the_displacement(volumetric):
    sc, disc, r = solved(f'mesh.volumetric="{volumetric}"')
    u = r.point_data["displacement"]
    assert u.shape == (disc.sector.mesh.p.shape[1], 3)
    assert np.all(u.ravel()[disc.sector.fixed] == 0.0)  # Dirichlet dofs are zero in the field
    stress = r.cell_data["stress"]
    assert stress.shape == (disc.sector.mesh.nelements, 9)
    expected = reference_stress(disc, u, sc["rubber"]["bulk_modulus"], sc["rubber"]["shear_modulus"])
    assert np.abs(stress.reshape(-1, 3, 3) - expected).max() < ROUNDOFF * np.abs(expected).max()


@pytest.mark.parametrize("volumetric", ["bbar", "full"])
def test_discretization_strain_equals_the_skfem_gradient(volumetric):
    """disc.strain(u): sym ∇u in Voigt order [11, 22, 33, 23, 13, 12], its trace the element mean under B̄."""
    sc, disc, r = solved(f'mesh.volumetric="{volumetric}"')
    u = r.point_data["displacement"]
    grad, dx = displacement_gradient(disc, u)
    eps = 0.5 * (grad + grad.transpose(1, 0, 2, 3))
    if volumetric == "bbar":
        tr = np.einsum("iieq->eq", eps)
        mean = (tr * dx).sum(1) / dx.sum(1)
        eps = eps + np.eye(3)[:, :, None, None] * (mean[:, None] - tr) / 3.0
    expected = np.stack([eps[i, j] for i, j in ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))]).reshape(6, -1)
    got = disc.strain(u.ravel())
    assert np.abs(got - expected).max() < ROUNDOFF * np.abs(expected).max()


def test_hydrostatic_pressure_and_mises_from_their_definitions():
    sc, disc, r = solved()
    sigma = r.cell_data["stress"].reshape(-1, 3, 3)
    assert np.allclose(sigma, sigma.transpose(0, 2, 1), rtol=0, atol=1e-14 * np.abs(sigma).max())
    p = -np.trace(sigma, axis1=1, axis2=2) / 3.0
    s = sigma + p[:, None, None] * np.eye(3)
    mises = np.sqrt(1.5 * np.einsum("eij,eij->e", s, s))
    scale = np.abs(sigma).max()
    assert np.abs(r.cell_data["hydrostatic_pressure"] - p).max() < ROUNDOFF * scale
    assert np.abs(r.cell_data["mises_stress"] - mises).max() < ROUNDOFF * scale
    # uniaxial check of the formula itself: σ = diag(s, 0, 0) has Mises |s|
    assert np.sqrt(1.5 * np.sum((np.diag([2.0, 0, 0]) - 2.0 / 3.0 * np.eye(3)) ** 2)) == pytest.approx(2.0)


def test_rolling_stress_field_carries_the_viscous_branch_with_its_sign(coarse_rolling_solve):
    """fields.vtu of a rolling solve: the element-mean stress is the law σ = K Θ I + 2G e + 2G* (e − e^v)
    evaluated here from scikit-fem's gradient of the displacement field and the viscous-strain field.

    Static solves have e^v = 0, so only a rolling solve sees the viscous branch. The law is linear in
    (ε, e^v), so the element mean of the point stresses is the law of the element means (B̄ or not:
    Θ is the element-mean dilatation either way). The viscous term is 22 % of the largest stress
    component here (measured): a wrong sign of e^v or G* moves the field by ~44 %; the two evaluations
    agree to 1.4e-15 (measured), checked to ROUNDOFF. Mises from the deviator of that same tensor.
    """
    r = coarse_rolling_solve
    sc, mesh = r["scene"], r.sector.mesh
    rubber = sc["rubber"]
    K, G, Gs = rubber["bulk_modulus"], rubber["shear_modulus"], rubber["viscous_shear_modulus"]
    vb = Basis(mesh, ElementVector(ElementHex1()), intorder=INTORDER[sc["mesh"]["quadrature"]])
    field = np.zeros(vb.N)
    field[vb.nodal_dofs] = r.point_data["displacement"].T
    grad, dx = vb.interpolate(field).grad, vb.dx
    eps = 0.5 * (grad + grad.transpose(1, 0, 2, 3))
    eps = ((eps * dx).sum(-1) / dx.sum(-1)).transpose(2, 0, 1)  # (ne, 3, 3) element means
    identity = np.eye(3)
    theta = np.trace(eps, axis1=1, axis2=2)
    dev = eps - theta[:, None, None] * identity / 3.0
    ev = r.cell_data["viscous_strain"].reshape(-1, 3, 3)
    assert np.abs(np.trace(ev, axis1=1, axis2=2)).max() < 1e-12  # deviatoric
    expected = K * theta[:, None, None] * identity + 2.0 * G * dev + 2.0 * Gs * (dev - ev)
    scale = np.abs(expected).max()
    assert np.abs(2.0 * Gs * ev).max() > 0.1 * scale  # the viscous branch is there to be seen
    stress = r.cell_data["stress"].reshape(-1, 3, 3)
    assert np.abs(stress - expected).max() < ROUNDOFF * scale
    s = expected - np.trace(expected, axis1=1, axis2=2)[:, None, None] * identity / 3.0
    mises = np.sqrt(1.5 * np.einsum("eij,eij->e", s, s))
    assert np.abs(r.cell_data["mises_stress"] - mises).max() < ROUNDOFF * scale


def tread_nodes(disc):
    """Nodes on the tread cylinder r = R0."""
    p = disc.sector.mesh.p
    return np.abs(np.hypot(p[0], p[1]) - disc.geometry.tire.outer_radius) < 1e-6


@pytest.mark.parametrize("rule", ["nodal", "gauss"])
def test_elements_under_the_patch_are_in_compression(rule):
    """The drum presses the tread: in every tread-layer element touching a loaded node, p = −tr σ/3 > 0
    (nearly incompressible rubber confined under the patch), and the radial stress is compressive."""
    sc, disc, r = solved(f'contact.quadrature="{rule}"')
    mesh = disc.sector.mesh
    on_tread, loaded = tread_nodes(disc)[mesh.t], (r.point_data["contact_pressure"] > 0)[mesh.t]
    under = (on_tread.sum(0) == 4) & loaded.any(0)
    assert under.sum() >= 4
    assert np.all(r.cell_data["hydrostatic_pressure"][under] > 0.0)
    # radial normal stress σ_rr = n·σ·n, n = (x1, x2, 0)/r at the element centroid
    c = mesh.p[:, mesh.t].mean(axis=1)[:, under]
    n = np.vstack([c[:2] / np.hypot(c[0], c[1]), np.zeros(c.shape[1])])
    sigma = r.cell_data["stress"].reshape(-1, 3, 3)[under]
    assert np.all(np.einsum("ie,eij,je->e", n, sigma, n) < 0.0)


def lumped_tread_areas(disc):
    """Each tread node's share A/4 of the tread facets around it.

    The tread facets lie on r = R0 between two angles and two x3 values: planar rectangles, on
    which ∫ N_a dA = A/4 for every bilinear N_a, the lumped area of the contact rule.
    """
    mesh = disc.sector.mesh
    tread = tread_nodes(disc)
    facets = mesh.facets[:, mesh.boundary_facets()]
    facets = facets[:, tread[facets].all(axis=0)]
    corner = mesh.p[:, facets]  # (3, 4, nf)
    d = np.linalg.norm(corner[:, 1:] - corner[:, :1], axis=0)  # distances from corner 0, (3, nf)
    d.sort(axis=0)
    assert np.allclose(d[0] ** 2 + d[1] ** 2, d[2] ** 2, rtol=1e-10)  # rectangles
    area = d[0] * d[1]
    return np.bincount(
        facets.ravel(), weights=np.repeat(area[None] / 4.0, 4, axis=0).ravel(), minlength=mesh.p.shape[1]
    ), tread


# graded: the patch spans facets of growing length (growth 1.5 from φ = ±0.05), so the point
# weights differ from node to node and an unweighted projection would not conserve the force
GRADED = ("mesh.fine_half_angle=0.05", "mesh.n_fine=4", "mesh.growth=1.5")


@pytest.mark.parametrize(
    "rule, mesh",
    [("nodal", ()), ("gauss", ()), ("nodal", GRADED), ("gauss", GRADED)],
    ids=["nodal", "gauss", "nodal-graded", "gauss-graded"],
)
def test_nodal_contact_pressure_integrates_to_the_load(rule, mesh):
    """Σ_nodes m_n P_n · mirror = F1.

    The lumped L2 projection P_n = Σ N_n w p / m_n keeps Σ m_n P_n = Σ w p (as Σ_n N_n = 1):
    exact up to roundoff (measured 1e-16), checked against the solver's own Σ w p (load_N)
    to 1e-10.  The solver fixes the approach from the load condition in its last solve of the
    converged active set, so load_N = F1 to roundoff as well: measured 1.3e-13, the
    cancellation in (F1 − F_a)/F_b; bound 1e-12.
    """
    sc, disc, r = solved(f'contact.quadrature="{rule}"', *mesh)
    assert r["converged"]
    area, tread = lumped_tread_areas(disc)
    P = r.point_data["contact_pressure"]
    assert P.shape == (disc.sector.mesh.p.shape[1],)
    assert np.all(P[~tread] == 0.0) and np.all(P >= 0.0) and (P > 0).sum() >= 4
    # the facet areas add up to the tread of the model: H0/mirror wide, R0·2 sin(Δφ/2)-chords long
    p = disc.sector.mesh.p[:, tread]
    phi = np.unique(np.round(np.arctan2(p[1], p[0]), 12))
    chords = 2 * sc["tire"]["outer_radius"] * np.sin(0.5 * np.diff(phi)).sum()
    assert area.sum() == pytest.approx(chords * sc["tire"]["tread_width"] / disc.mirror, rel=1e-12)
    force = disc.mirror * np.dot(area, P)
    assert force == pytest.approx(r["load_N"], rel=1e-10)
    # the load condition is one scalar equation whose two terms nearly cancel (Σ kn w against the
    # tire's response): met to rounding amplified by that cancellation, 1e-13 to 2e-12 measured
    assert force == pytest.approx(sc["operation"]["load"], rel=1e-11)

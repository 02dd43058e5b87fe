"""Independent oracles: the hand-written stiffness against scikit-fem's own assembly,
the instantaneous static modulus, and the x3 = 0 extrapolation of the Gauss contact rule.

Every expected value is computed here from its formula; nothing is copied from
skroll's own output.
"""

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import COARSE_FIELDS
from skfem import Basis, BilinearForm, ElementHex1, ElementVector, asm
from skfem.helpers import ddot, div, eye, sym_grad
from skfem.models.elasticity import linear_elasticity

from skroll.model import resolve
from skroll.numerics.assembly import quadrature_basis, stiffness
from skroll.numerics.discretize import discretize
from skroll.numerics.mesh import build_mesh
from skroll.post import central_line_values
from skroll.scene import load_scene
from skroll.static import solve_static

K_MOD, G_MOD = 108.0, 3.9
# skroll's rule of n Gauss points per direction is skfem's intorder 2n − 1
INTORDER = {2: 3, 3: 5}


def coarse(*overrides):
    return load_scene(overrides=COARSE_FIELDS + list(overrides))


@pytest.fixture(scope="module")
def sector_mesh():
    """A small half-model sector: curved, tapered (non-affine) hexahedra."""
    return build_mesh(
        resolve(
            coarse("mesh.n_fine=4", "mesh.phi_minus=-0.3", "mesh.phi_plus=0.3", "mesh.fine_half_angle=0.2")
        ).geometry
    ).mesh


def skroll_order(vector_basis):
    """Permutation p with K_skroll = K_skfem[p][:, p]: skroll's dof 3·node + c is skfem's nodal_dofs[c, node]."""
    nodal = vector_basis.nodal_dofs  # (3, n_nodes)
    assert nodal.shape == (3, vector_basis.mesh.p.shape[1])
    return nodal.T.ravel()


def relative_difference(A, B):
    return abs(sp.csr_matrix(A) - sp.csr_matrix(B)).max() / abs(sp.csr_matrix(B)).max()


# Both assemblies sum the same products of the same gradients in a different order:
# the difference is roundoff, measured 2–3e-16 of the largest entry.  1e-12 is the bound
# the audit asked for (loose against roundoff, so robust to BLAS and summation order);
# every mutation tried moves the matrix by > 1e-2 relative, ten decades above it.
ROUNDOFF = 1e-12


@pytest.mark.parametrize("points_per_direction", [2, 3])
def test_full_stiffness_equals_skfem_linear_elasticity(sector_mesh, points_per_direction):
    mesh = sector_mesh
    vb = Basis(mesh, ElementVector(ElementHex1()), intorder=INTORDER[points_per_direction])
    lam, mu = K_MOD - 2.0 * G_MOD / 3.0, G_MOD
    reference = asm(linear_elasticity(lam, mu), vb)
    p = skroll_order(vb)
    reference = reference.tocsr()[p][:, p]
    K = stiffness(quadrature_basis(mesh, points_per_direction), K_MOD, G_MOD, "full")
    assert K.shape == reference.shape
    assert relative_difference(K, reference) < ROUNDOFF


def mean_dilatation_stiffness(mesh, bulk, shear, intorder):
    """Independent B̄ stiffness: ∫ 2G dev ε(u) : dev ε(v) + Σ_e K b_e b_eᵀ / V_e, b_e = ∫_e div N dV."""
    vb = Basis(mesh, ElementVector(ElementHex1()), intorder=intorder)

    @BilinearForm
    def deviatoric(u, v, w):
        eu, ev = sym_grad(u), sym_grad(v)
        du = eu - eye(div(u), 3) / 3.0
        dv = ev - eye(div(v), 3) / 3.0
        return 2.0 * shear * ddot(du, dv)

    K = asm(deviatoric, vb).tocsr()
    # b_e[i] = ∫_e div N_i dV for the 24 local vector shape functions
    b = np.stack([(np.trace(vb.basis[i][0].grad) * vb.dx).sum(axis=1) for i in range(vb.Nbfun)])  # (24, ne)
    volume = vb.dx.sum(axis=1)
    dofs = vb.element_dofs  # (24, ne)
    data = bulk * np.einsum("ie,je->eij", b, b) / volume[:, None, None]
    rows = np.broadcast_to(dofs.T[:, :, None], data.shape)
    cols = np.broadcast_to(dofs.T[:, None, :], data.shape)
    K = K + sp.csr_matrix((data.ravel(), (rows.ravel(), cols.ravel())), shape=K.shape)
    p = skroll_order(vb)
    return K.tocsr()[p][:, p]


@pytest.mark.parametrize("points_per_direction", [2, 3])
def test_bbar_stiffness_equals_independent_mean_dilatation(sector_mesh, points_per_direction):
    reference = mean_dilatation_stiffness(sector_mesh, K_MOD, G_MOD, INTORDER[points_per_direction])
    K = stiffness(quadrature_basis(sector_mesh, points_per_direction), K_MOD, G_MOD, "bbar")
    assert relative_difference(K, reference) < ROUNDOFF
    # and B̄ is really different from full integration here (K/G ≈ 28: locking matters)
    assert (
        relative_difference(
            stiffness(quadrature_basis(sector_mesh, points_per_direction), K_MOD, G_MOD, "full"), reference
        )
        > 1e-3
    )


def test_instantaneous_modulus_is_a_relaxed_solve_with_the_summed_modulus():
    """static.modulus = "instantaneous" is the relaxed solve of G → G + G* with no viscous branch."""
    G, G_star = 3.9, 3.2
    inst = solve_static(
        coarse(f"rubber.shear_modulus={G}", f"rubber.viscous_shear_modulus={G_star}", 'static.modulus="instantaneous"')
    )
    summed = solve_static(coarse(f"rubber.shear_modulus={G + G_star}", "rubber.viscous_shear_modulus=0.0"))
    relaxed = solve_static(coarse(f"rubber.shear_modulus={G}", f"rubber.viscous_shear_modulus={G_star}"))
    assert inst["converged"] and summed["converged"]
    # the same linear system solved twice: measured bitwise equal with the direct solver;
    # 1e-10 is the linear solver's rtol, the most an iterative solver may differ by
    assert inst["approach_mm"] == pytest.approx(summed["approach_mm"], rel=1e-10)
    assert inst["load_N"] == pytest.approx(summed["load_N"], rel=1e-10)
    p_inst, p_sum = inst.point_data["contact_pressure"], summed.point_data["contact_pressure"]
    assert np.abs(p_inst - p_sum).max() <= 1e-10 * np.abs(p_sum).max()
    u_inst, u_sum = inst.point_data["displacement"], summed.point_data["displacement"]
    assert np.abs(u_inst - u_sum).max() <= 1e-10 * np.abs(u_sum).max()
    # the stress fields use the same (instantaneous) modulus
    s_inst, s_sum = inst.cell_data["stress"], summed.cell_data["stress"]
    assert np.abs(s_inst - s_sum).max() <= 1e-10 * np.abs(s_sum).max()
    # not vacuous: G + G* = 1.8 G, and the approach of a nearly incompressible tire falls
    # like G^-α with α between 2/3 (Hertz) and 1 (thin layer), i.e. by a factor 0.55–0.67;
    # 0.9 only asks that the modulus is used at all (ignoring it gives exactly 1)
    assert inst["approach_mm"] < 0.9 * relaxed["approach_mm"]


def even_profile(x2, x3):
    """v = a(x2) + b(x2) x3²: the even-in-x3 profile the extrapolation must reproduce, and a(x2)."""
    a = 1.0 + 0.01 * x2 + np.cos(x2 / 50.0)
    b = 3e-3 + 1e-5 * x2
    return a + b * x3**2, a


@pytest.mark.parametrize("half_model", ["true", "false"])
def test_gauss_rule_extrapolates_even_profiles_exactly_to_the_central_plane(half_model):
    disc = discretize(resolve(coarse('contact.quadrature="gauss"', f"mesh.half_model={half_model}")).geometry)
    x = disc.surface.x  # (3, n_lines, n_along)
    assert np.abs(x[2]).min() > 1.0  # no point line on x3 = 0: extrapolation is needed
    values, a = even_profile(x[1], x[2])
    x2, v0 = central_line_values(disc, values.ravel())
    # every line of the tread has the same x2 positions (the facets are x3-extruded)
    assert np.allclose(x[1], x[1][0], atol=1e-9)
    assert np.allclose(x2, x[1][0], atol=1e-9)
    # exact for a quadratic even in x3: only roundoff (measured 2e-16 of the values;
    # the nearest line itself is b·δ1² ≈ 0.08 off, 1e11 times the tolerance)
    assert np.abs(v0 - a[0]).max() < 1e-12 * np.abs(a).max()
    nearest = values[np.argmin(np.abs(x[2][:, 0]))]
    assert np.abs(nearest - a[0]).min() > 1e-2  # the test would see an un-extrapolated line


def test_nodal_rule_returns_the_central_line_as_is():
    disc = discretize(resolve(coarse('contact.quadrature="nodal"')).geometry)
    x = disc.surface.x
    line = np.flatnonzero(np.abs(x[2][:, 0]) < 1e-9)
    assert line.size == 1
    values = np.random.default_rng(5).normal(size=disc.surface.weight.shape)
    x2, v0 = central_line_values(disc, values.ravel())
    assert np.array_equal(x2, x[1][line[0]])
    assert np.array_equal(v0, values[line[0]])


def test_gauss_and_nodal_contact_rules_give_the_same_central_peak():
    """Two quadratures of one penalty problem: once the patch spans enough elements for the
    Gauss rule not to oscillate (kn·h small against the modulus·patch), both central profiles
    approximate the same pressure, and their peaks differ by the discretization error only.
    That error, read from the nodal peak under refinement (n_fine 24 → 36, n_axial 3 → 6),
    is ~1 %; the two rules differ by 0.1–0.3 % on the meshes tried; 2 % is the bound.
    """
    mesh = ["mesh.n_fine=24", "mesh.n_radial=3", "mesh.n_axial=3"]
    peak = {}
    for rule in ("nodal", "gauss"):
        r = solve_static(coarse(*mesh, f'contact.quadrature="{rule}"'))
        assert r["converged"]
        profile = np.array(r["profile"]["pressure_MPa"])
        peak[rule] = profile.max()
        # and the peak of the central line is the whole patch's peak up to the same error
        assert peak[rule] == pytest.approx(r["contact"]["peak_pressure_MPa"], rel=0.02)
    assert peak["gauss"] == pytest.approx(peak["nodal"], rel=0.02)

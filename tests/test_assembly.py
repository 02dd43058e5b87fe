"""Strain, internal force and stiffness: patch test, adjointness, consistency, rigid-body modes."""

import numpy as np
import pytest
import scipy.sparse as sp
from skfem import MeshHex

from skroll.model import resolve
from skroll.numerics import material
from skroll.numerics.assembly import (
    element_dofs,
    element_gradients,
    internal_force,
    quadrature_basis,
    stiffness,
    strain,
    weighted_gram,
)
from skroll.numerics.material import Rubber
from skroll.numerics.mesh import build_mesh
from skroll.numerics.tensor import VOIGT, VOIGT_WEIGHT, to_tensor, to_voigt
from skroll.scene import load_scene


@pytest.fixture(scope="module")
def distorted():
    """A coarse half-model sector whose interior nodes are moved at random."""
    sc = load_scene(overrides=["mesh.n_fine=6", "mesh.n_radial=3", "mesh.n_axial=3", "mesh.growth=1.5"])
    sm = build_mesh(resolve(sc).geometry)
    p = sm.mesh.p.copy()
    rng = np.random.default_rng(1)
    h = 3.0  # well below the smallest element size (≈ 13 mm)
    p += rng.uniform(-h, h, p.shape)
    return MeshHex(p, sm.mesh.t)


def points(basis):
    return element_gradients(basis), basis.dx, element_dofs(basis.mesh)


@pytest.mark.parametrize("volumetric", ["full", "bbar"])
@pytest.mark.parametrize("points_per_direction", [2, 3])
def test_patch_linear_field_gives_exact_uniform_strain(distorted, volumetric, points_per_direction):
    basis = quadrature_basis(distorted, points_per_direction)
    rng = np.random.default_rng(2)
    grad = rng.normal(size=(3, 3)) * 1e-2
    u = (grad @ distorted.p + rng.normal(size=(3, 1))).T.ravel()
    eps = strain(*points(basis), u, volumetric)
    exact = to_voigt(0.5 * (grad + grad.T))
    assert np.abs(eps - exact[:, None]).max() < 1e-12


@pytest.mark.parametrize("volumetric", ["full", "bbar"])
def test_internal_force_is_the_adjoint_of_the_strain(distorted, volumetric):
    """u · f(σ) = Σ_q dx σ : ε(u) for any u and any (not even equilibrated) σ."""
    basis = quadrature_basis(distorted, 2)
    rng = np.random.default_rng(4)
    u = rng.normal(size=3 * distorted.p.shape[1])
    sigma = rng.normal(size=(6, basis.dx.size))
    f = internal_force(*points(basis), sigma, u.size, volumetric)
    work = (basis.dx.ravel() * (VOIGT_WEIGHT[:, None] * sigma * strain(*points(basis), u, volumetric)).sum(0)).sum()
    assert u @ f == pytest.approx(work, rel=1e-12)


@pytest.mark.parametrize("volumetric", ["full", "bbar"])
def test_stiffness_equals_the_internal_force_of_the_strain(distorted, volumetric):
    """K u = f(σ(ε(u))): the batched element matrices against the matrix-free evaluation of the law
    (``material.stress`` with e^v = 0 and G* = 0: the stiffness is the tangent of the one law)."""
    K_mod, G = 108.0, 3.9
    basis = quadrature_basis(distorted, 2)
    K = stiffness(basis, K_mod, G, volumetric)
    u = np.random.default_rng(3).normal(size=K.shape[0])
    eps = strain(*points(basis), u, volumetric)
    elastic = Rubber(K_mod, G, 0.0, 1.0, 1.0, 0.0, 0.01)
    sigma = material.stress(eps, np.zeros_like(eps), elastic)
    f = internal_force(*points(basis), sigma, K.shape[0], volumetric)
    assert np.allclose(K @ u, f, rtol=1e-10, atol=1e-10 * np.abs(f).max())
    assert abs(K - K.T).max() < 1e-10 * abs(K).max()


def test_rigid_motion_has_no_strain_energy(distorted):
    basis = quadrature_basis(distorted, 2)
    K = stiffness(basis, 108.0, 3.9)
    W = np.array([[0, -1, 2], [1, 0, -0.5], [-2, 0.5, 0]]) * 1e-3  # skew: infinitesimal rotation
    u = (W @ distorted.p + np.array([[1.0], [2.0], [3.0]])).T.ravel()
    assert np.abs(K @ u).max() < 1e-10 * abs(K).max()


def test_voigt_round_trip():
    t = np.random.default_rng(4).normal(size=(3, 3, 5))
    t = t + t.transpose(1, 0, 2)
    assert np.allclose(to_tensor(to_voigt(t)), t)
    assert [VOIGT[c] for c in range(3)] == [(0, 0), (1, 1), (2, 2)]


def test_weighted_gram_keeps_its_pattern_and_equals_the_sparse_products():
    rng = np.random.default_rng(3)
    n = 40
    K = sp.random(n, n, 0.1, random_state=4)
    K = (K + K.T + 10 * sp.eye(n)).tocsr()
    X1, X2 = sp.random(15, n, 0.1, random_state=5).tocsr(), sp.random(9, n, 0.2, random_state=6).tocsr()
    assemble = weighted_gram(K, [X1, X2])
    w1, w2 = rng.random(15) * (rng.random(15) > 0.5), rng.random(9)
    A = assemble(w1, w2)
    reference = K + X1.T @ sp.diags(w1) @ X1 + X2.T @ sp.diags(w2) @ X2
    assert abs(A - reference).max() < 1e-13
    empty = assemble(0 * w1, 0 * w2)
    assert np.array_equal(empty.indptr, A.indptr) and np.array_equal(empty.indices, A.indices)
    assert abs(empty - K).max() < 1e-13
    # a K whose pattern holds the products already (as the tire's stiffness holds its tread rows')
    K_full = (K + 1e-3 * (abs(X1).T @ abs(X1) + abs(X2).T @ abs(X2))).tocsr()
    A_full = weighted_gram(K_full, [X1, X2])(w1, w2)
    assert np.array_equal(A_full.indices, K_full.sorted_indices().indices)
    assert abs(A_full - (K_full + reference - K)).max() < 1e-13

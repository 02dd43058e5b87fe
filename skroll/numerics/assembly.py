"""Vectorized assembly: strains, internal forces and the isotropic stiffness.

scikit-fem supplies the trilinear hexahedron, the Gauss rule and the
isoparametric map (``CellBasis``); from its shape-function gradients we build,
once per mesh,

* the strain at the quadrature points from the nodal displacements (dof =
  3·node + c), components [ε11, ε22, ε33, ε23, ε13, ε12] (``strain``), and its
  adjoint, the nodal forces of a stress field (``internal_force``), both
  matrix-free over the shape-function gradients: they read 8·3 gradients
  per point where a sparse strain operator would read 6·24 entries and
  their indices;
* the stiffness of σ = K Θ I + 2 μ e from element matrices computed as
  batched matrix products (what both save: docs/numerics.md#the-default-rolling-solve).

``volumetric = "bbar"`` replaces the dilatation Θ at each point by its element
mean (mean-dilatation B̄), which removes the volumetric locking of the
trilinear hex for nearly incompressible rubber (K/G ≈ 28 here).
"""

import numpy as np
import scipy.sparse as sp
from skfem import CellBasis, ElementHex1

from .tensor import VOIGT, element_mean


def quadrature_basis(mesh, points_per_direction=2):
    """Scalar trilinear ``CellBasis`` with a Gauss rule of 2 or 3 points per direction."""
    return CellBasis(mesh, ElementHex1(), intorder={2: 3, 3: 5}[points_per_direction])


def shape_gradients(basis):
    """(n_elements, n_q, 8, 3) physical gradients ∂N_a/∂x_i at the quadrature points."""
    return np.stack([b[0].grad for b in basis.basis]).transpose(2, 3, 0, 1)


def element_dofs(mesh):
    """(n_elements, 24) global dofs of each hex, local order (node a, component i)."""
    return (3 * mesh.t.T[:, :, None] + np.arange(3)).reshape(mesh.nelements, 24)


def element_gradients(basis):
    """(n_elements, 8, 3·n_q) gradients ∂_j N_a, columns ordered (point q, direction j).

    Each element's block is the matrix that maps its nodal values to their
    gradients at all its points, so ``strain`` and ``internal_force`` are one
    batched (8 × 3n_q) product per element.
    """
    dN = shape_gradients(basis)
    ne, nq = dN.shape[:2]
    return np.ascontiguousarray(dN.transpose(0, 2, 1, 3).reshape(ne, 8, 3 * nq))


# the Voigt component of each entry of a symmetric 3 × 3 tensor
_SYMMETRIC = np.array([[0, 5, 4], [5, 1, 3], [4, 3, 2]])


def strain(grad, dx, dofs, u, volumetric="full"):
    """ε = sym ∇u at every quadrature point, (6, n_points) in Voigt order (point = element·n_q + q).

    grad: (n_elements, 8, 3·n_q) (``element_gradients``), dx: (n_elements, n_q) point
    weights, dofs: (n_elements, 24) (``element_dofs``), u: nodal displacements (mm).
    For ``"bbar"`` the dilatation Θ = tr ε at each point is replaced by its element mean.
    """
    ne, nq = dx.shape
    # g[e, q, j, i] = ∂u_i/∂x_j = Σ_a ∂_j N_a u_(a,i)
    g = np.matmul(grad.transpose(0, 2, 1), u[dofs].reshape(ne, 8, 3)).reshape(ne, nq, 3, 3)
    eps = np.empty((6, ne, nq))
    for c, (i, j) in enumerate(VOIGT):
        eps[c] = g[:, :, i, i] if i == j else 0.5 * (g[:, :, i, j] + g[:, :, j, i])
    if volumetric == "bbar":
        theta = eps[0] + eps[1] + eps[2]
        eps[:3] += (element_mean(theta, dx)[:, None] - theta) / 3.0
    return eps.reshape(6, -1)


def internal_force(grad, dx, dofs, stress, n_dofs, volumetric="full"):
    """f = ∫ Bᵀ σ dV (N), the nodal forces of the stress (6, n_points) (MPa), Voigt order.

    f_(a,i) = Σ_q dx σ_ij ∂_j N_a, summed into the global dofs; the adjoint of
    ``strain``: u · f = Σ_q dx σ : ε(u).  For ``"bbar"`` the pressure tr σ / 3 at
    each point is replaced by its element mean.
    """
    ne, nq = dx.shape
    s = stress.reshape(6, ne, nq) * dx
    if volumetric == "bbar":
        p = (s[0] + s[1] + s[2]) / 3.0  # dx-weighted
        s[:3] += p.sum(axis=1)[:, None] * (dx / dx.sum(axis=1)[:, None]) - p
    # (dx σ)[e, (q, j), i], then Σ_(q, j) ∂_j N_a (dx σ_ji) per element
    sigma = s[_SYMMETRIC.ravel()].reshape(3, 3, ne, nq).transpose(2, 3, 0, 1).reshape(ne, 3 * nq, 3)
    fe = np.matmul(grad, sigma)
    return np.bincount(dofs.ravel(), weights=fe.ravel(), minlength=n_dofs)


def stiffness(basis, bulk_modulus, shear_modulus, volumetric="full"):
    """Stiffness matrix (N/mm) of σ = K Θ I + 2 G e, e = dev ε: the tangent of ``material.stress`` with e^v
    frozen, in closed form per element (tests/test_assembly.py checks K u against the law's forces).

    K_e = Σ_q dx [G (∇N_a·∇N_b δ_ij + ∂_j N_a ∂_i N_b) − ⅔ G ∂_i N_a ∂_j N_b]
          + K Θ-term, the Θ-term being Σ_q dx ∂_i N_a ∂_j N_b (full) or
          (Σ_q dx ∂_i N_a)(Σ_q dx ∂_j N_b)/V_e (B̄).
    """
    mesh = basis.mesh
    dN, dx = shape_gradients(basis), basis.dx
    ne, nq = dx.shape
    g = dN.reshape(ne, nq, 24)
    # T[e, (a,i), (b,j)] = Σ_q dx ∂_i N_a ∂_j N_b, as one batched matmul
    T = np.matmul((g * dx[:, :, None]).transpose(0, 2, 1), g).reshape(ne, 8, 3, 8, 3)
    grad_dot = np.einsum("eakbk->eab", T)
    Ke = shear_modulus * (T.transpose(0, 1, 4, 3, 2) - (2.0 / 3.0) * T)
    Ke += shear_modulus * grad_dot[:, :, None, :, None] * np.eye(3)[None, None, :, None, :]
    if volumetric == "bbar":
        s = np.einsum("eq,eqai->eai", dx, dN)
        Ke += bulk_modulus * np.einsum("eai,ebj->eaibj", s, s) / dx.sum(axis=1)[:, None, None, None, None]
    else:
        Ke += bulk_modulus * T
    dofs = element_dofs(mesh)
    rows = np.broadcast_to(dofs[:, :, None], (ne, 24, 24))
    cols = np.broadcast_to(dofs[:, None, :], (ne, 24, 24))
    n = 3 * mesh.p.shape[1]
    return sp.csr_matrix((Ke.reshape(ne, 24, 24).ravel(), (rows.ravel(), cols.ravel())), shape=(n, n))


def weighted_gram(K, operators):
    """Assemble A(w) = K + Σ_k X_kᵀ diag(w_k) X_k on one fixed sparsity pattern.

    ``operators`` are sparse matrices X_k (n_k × n).  Returns ``assemble(*w)``
    giving the CSR matrix A for weights w_k of length n_k.  The pattern is that
    of |K| + Σ |X_k|ᵀ|X_k| whatever the weights, zeros included, so that a
    solver can keep its symbolic factorization while a penalty set switches
    points on and off (SciPy's sparse products and sums drop zeros, which
    would change the pattern with the set).
    """
    structure = abs(K).tocsr()
    for X in operators:
        structure = structure + abs(X).T @ abs(X)
    structure = structure.tocsr()
    structure.sort_indices()
    n = K.shape[0]
    keys = np.repeat(np.arange(n, dtype=np.int64), np.diff(structure.indptr)) * n + structure.indices

    def position(rows, cols):
        return np.searchsorted(keys, rows.astype(np.int64) * n + cols)

    Kc = K.tocsr()
    if not Kc.has_sorted_indices:
        Kc = Kc.sorted_indices()
    if np.array_equal(Kc.indptr, structure.indptr) and np.array_equal(Kc.indices, structure.indices):
        # the penalty rows couple dofs of one facet, which K couples already: K's own pattern
        base = Kc.data.astype(float)
    else:
        Kc = Kc.tocoo()
        base = np.bincount(position(Kc.row, Kc.col), weights=Kc.data, minlength=keys.size)
    maps = []
    for X in operators:
        X = sp.csr_matrix(X)
        X.sort_indices()
        count, start = np.diff(X.indptr), X.indptr[:-1]
        at, point, value = [], [], []
        # X_kᵀ diag(w) X_k = Σ_i w_i x_iᵀ x_i over every pair (a, b) of the few entries of row i
        for a in range(count.max(initial=0)):
            for b in range(count.max(initial=0)):
                i = np.flatnonzero(count > max(a, b))
                ja, jb = start[i] + a, start[i] + b
                at.append(position(X.indices[ja], X.indices[jb]))
                point.append(i)
                value.append(X.data[ja] * X.data[jb])
        maps.append((np.concatenate(at), np.concatenate(point), np.concatenate(value)))
    # compact maps over the few touched entries: an assembly costs a copy of K's data, not a pass over it
    touched, where = np.unique(np.concatenate([m[0] for m in maps]), return_inverse=True)
    offsets = np.cumsum([0] + [m[0].size for m in maps])
    maps = [
        sp.csr_matrix((v, (where[offsets[k] : offsets[k + 1]], i)), shape=(touched.size, X.shape[0]))
        for k, ((_, i, v), X) in enumerate(zip(maps, operators))
    ]

    def assemble(*weights):
        data = base.copy()
        data[touched] += sum(M @ w for M, w in zip(maps, weights))
        return sp.csr_matrix((data, structure.indices, structure.indptr), shape=K.shape)

    return assemble

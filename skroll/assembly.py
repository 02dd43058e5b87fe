"""Vectorized assembly: the strain operator and the isotropic stiffness.

scikit-fem supplies the trilinear hexahedron, the Gauss rule and the
isoparametric map (``CellBasis``); from its shape-function gradients we build,
once per mesh,

* the strain operator ``B``: nodal displacements (dof = 3·node + c) → strain
  components [ε11, ε22, ε33, ε23, ε13, ε12] at every quadrature point
  (rows c·n_points + p, point p = element·n_q + q), so that strains are
  ``B @ u`` and internal forces ``B.T @ (dx · σ̂)`` with σ̂ the stress in the
  same order, shear entries doubled;
* the stiffness of σ = K Θ I + 2 μ e from element matrices computed as
  batched matrix products (about 15× faster than a generic BilinearForm).

``volumetric = "bbar"`` replaces the dilatation Θ at each point by its element
mean (mean-dilatation B̄), which removes the volumetric locking of the
trilinear hex for nearly incompressible rubber (K/G ≈ 28 here).
"""

import numpy as np
import scipy.sparse as sp
from skfem import CellBasis, ElementHex1

# Voigt order of symmetric tensor components and the factor that turns
# σ:δε into a dot product of the 6-vectors.
VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
VOIGT_WEIGHT = np.array([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])


def quadrature_basis(mesh, points_per_direction=2):
    """Scalar trilinear ``CellBasis`` with a Gauss rule of 2 or 3 points per direction."""
    return CellBasis(mesh, ElementHex1(), intorder={2: 3, 3: 5}[points_per_direction])


def shape_gradients(basis):
    """(n_elements, n_q, 8, 3) physical gradients ∂N_a/∂x_i at the quadrature points."""
    return np.stack([b[0].grad for b in basis.basis]).transpose(2, 3, 0, 1)


def element_dofs(mesh):
    """(n_elements, 24) global dofs of each hex, local order (node a, component i)."""
    return (3 * mesh.t.T[:, :, None] + np.arange(3)).reshape(mesh.nelements, 24)


def _strain_rows(dN, dx, volumetric):
    """(n_elements, n_q, 6, 24) dense strain rows of every point."""
    ne, nq = dN.shape[:2]
    rows = np.zeros((ne, nq, 6, 8, 3))
    for c, (i, j) in enumerate(VOIGT):
        rows[:, :, c, :, i] += 0.5 * dN[:, :, :, j]
        rows[:, :, c, :, j] += 0.5 * dN[:, :, :, i]
    if volumetric == "bbar":
        mean = np.einsum("eq,eqai->eai", dx, dN) / dx.sum(axis=1)[:, None, None]
        shift = (mean[:, None] - dN) / 3.0
        for c in range(3):
            rows[:, :, c] += shift
    return rows.reshape(ne, nq, 6, 24)


def strain_operator(basis, volumetric="full"):
    """Sparse B (6·n_points × n_dofs): strain components at the points from u.

    Every row holds the 24 dofs of its element (some entries zero), so the CSR
    arrays are written directly, without a COO sort.
    """
    mesh = basis.mesh
    dN, dx = shape_gradients(basis), basis.dx
    rows = _strain_rows(dN, dx, volumetric)  # (ne, nq, 6, 24)
    ne, nq = dx.shape
    npts = ne * nq
    data = rows.transpose(2, 0, 1, 3).reshape(-1)  # row c·n_points + point
    dofs = element_dofs(mesh).astype(np.int32)
    indices = np.broadcast_to(dofs[None, :, None, :], (6, ne, nq, 24)).reshape(-1)
    indptr = np.arange(0, 24 * 6 * npts + 1, 24, dtype=np.int32)
    return sp.csr_matrix((data, indices, indptr), shape=(6 * npts, 3 * mesh.p.shape[1]))


def stiffness(basis, bulk_modulus, shear_modulus, volumetric="full"):
    """Stiffness matrix (N/mm) of σ = K Θ I + 2 G e, e = dev ε.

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


def to_tensor(v):
    """(6, ...) Voigt components → (3, 3, ...) symmetric tensor."""
    t = np.empty((3, 3) + v.shape[1:])
    for c, (i, j) in enumerate(VOIGT):
        t[i, j] = t[j, i] = v[c]
    return t


def to_voigt(t):
    """(3, 3, ...) symmetric tensor → (6, ...) Voigt components."""
    return np.stack([t[i, j] for i, j in VOIGT])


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

    Kc = K.tocoo()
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
    maps = [sp.csr_matrix((v, (where[offsets[k]:offsets[k + 1]], i)), shape=(touched.size, X.shape[0]))
            for k, ((_, i, v), X) in enumerate(zip(maps, operators))]

    def assemble(*weights):
        data = base.copy()
        data[touched] += sum(M @ w for M, w in zip(maps, weights))
        return sp.csr_matrix((data, structure.indices, structure.indptr), shape=K.shape)

    return assemble

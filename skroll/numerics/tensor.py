"""Symmetric tensors as Voigt 6-vectors, and the few operations skroll needs on them.

A symmetric tensor is a (6, ...) array of its components [11, 22, 33, 23, 13, 12]
along axis 0 (tensor components, not engineering shears: the double dot weighs the
shear entries twice).  Cylindrical components (r, φ, 3) are taken in the frame
e_r = (cos φ, sin φ, 0), e_φ = (−sin φ, cos φ, 0), e_3 of each point.  This module
imports nothing from skroll: material, viscous march and FE layer all build on it.
"""

import numpy as np

# Voigt order of symmetric tensor components and the factor that turns
# σ:δε into a dot product of the 6-vectors.
VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
VOIGT_WEIGHT = np.array([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])
_IDENTITY = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])


def identity(ndim):
    """I as a 6-vector shaped to broadcast against (6, ...) arrays of ``ndim`` dimensions."""
    return _IDENTITY.reshape((6,) + (1,) * (ndim - 1))


def double_dot(a, b):
    """A:B = Σ_c w_c A_c B_c of (6, ...) arrays, w = VOIGT_WEIGHT (shear entries count twice)."""
    return np.einsum("c,c...,c...->...", VOIGT_WEIGHT, a, b)


def trace(eps):
    """tr ε = ε11 + ε22 + ε33 of a (6, ...) array."""
    return eps[0] + eps[1] + eps[2]


def deviator(eps):
    """dev ε = ε − (tr ε / 3) I, a (6, ...) array."""
    return eps - trace(eps) / 3.0 * identity(np.ndim(eps))


def to_tensor(v):
    """(6, ...) Voigt components → (3, 3, ...) symmetric tensor."""
    t = np.empty((3, 3) + v.shape[1:])
    for c, (i, j) in enumerate(VOIGT):
        t[i, j] = t[j, i] = v[c]
    return t


def to_voigt(t):
    """(3, 3, ...) symmetric tensor → (6, ...) Voigt components."""
    return np.stack([t[i, j] for i, j in VOIGT])


def to_cylindrical(v, phi):
    """Cartesian → cylindrical (r, φ, 3) components of (6, ...) tensors at angles ``phi``: Qᵀ T Q.

    Q = [e_r e_φ e_3]; ``phi`` broadcasts against v[0].
    """
    return _rotate(v, phi)


def to_cartesian(v, phi):
    """Cylindrical (r, φ, 3) → Cartesian components of (6, ...) tensors at angles ``phi``: Q T Qᵀ."""
    return _rotate(v, -np.asarray(phi))


def element_mean(values, dx):
    """dx-weighted mean over the last axis (the points of an element): (..., ne, nq) → (..., ne)."""
    return (values * dx).sum(-1) / dx.sum(-1)


def _rotate(v, angle):
    """Components Qᵀ T Q of the (6, ...) tensor T in the basis turned by ``angle`` about x3."""
    c, s = np.cos(angle), np.sin(angle)
    t11, t22, t33, t23, t13, t12 = v
    return np.stack(
        [
            c * c * t11 + 2 * c * s * t12 + s * s * t22,
            s * s * t11 - 2 * c * s * t12 + c * c * t22,
            t33 + 0.0 * c,  # broadcast like the other components
            c * t23 - s * t13,
            c * t13 + s * t23,
            c * s * (t22 - t11) + (c * c - s * s) * t12,
        ]
    )

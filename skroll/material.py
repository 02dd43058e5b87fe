"""Small-strain Bergström–Boyce rubber: pure functions on quadrature-point arrays.

Symmetric tensors are 6-vectors of tensor components [11, 22, 33, 23, 13, 12]
along axis 0 (see ``skroll.assembly``).  Stresses and moduli in MPa, strains
dimensionless, angles in rad.  With the flow written per radian of rotation
(MODEL §3, steady rolling: ė^v = ω de^v/dφ)

    σ      = K Θ I + 2 G e + S^v,       S^v = 2 G* (e − e^v)
    de^v/dφ = f̃ S^v,                    f̃ = (B/ω) σ_v^m / (λ_ch − 1 + ε0)^n
    σ_v    = sqrt(3/2 S^v:S^v),         λ_ch = sqrt(1 + e^v:e^v / 3)

``rubber`` is the scene's rubber table: bulk_modulus, shear_modulus,
viscous_shear_modulus, flow_exponent_m, flow_exponent_n, b_over_omega, epsilon0.
"""

import numpy as np

from skroll.assembly import VOIGT_WEIGHT

_IDENTITY = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])


def _identity(ndim):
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
    return eps - trace(eps) / 3.0 * _identity(np.ndim(eps))


def viscous_stress(e, ev, viscous_shear_modulus):
    """S^v = 2 G* (e − e^v) (MPa), the deviatoric stress of the viscous branch."""
    return 2.0 * viscous_shear_modulus * (e - ev)


def stress_intensity(S):
    """σ_v = sqrt(3/2 S:S) (MPa); equals the von Mises stress of a deviator S."""
    return np.sqrt(1.5 * double_dot(S, S))


def chain_stretch(ev):
    """λ_ch = sqrt(tr[(I + e^v)²] / 3) = sqrt(1 + e^v:e^v / 3) for a traceless e^v (1)."""
    return np.sqrt(1.0 + double_dot(ev, ev) / 3.0)


def stretch_excess(evev):
    """λ_ch − 1 from e^v:e^v, computed as (λ_ch² − 1)/(λ_ch + 1) (1).

    For strains of a few per cent λ_ch − 1 ≈ e^v:e^v/6 is of order 1e-4: the
    direct difference sqrt(1 + e^v:e^v/3) − 1 would lose four digits of the
    quantity the flow divides by.
    """
    q = evev / 3.0
    return q / (np.sqrt(1.0 + q) + 1.0)


def flow_law(sigma_v, excess, b_over_omega, m, n, epsilon0):
    """f̃ = (B/ω) σ_v^m / (λ_ch − 1 + ε0)^n from σ_v (MPa) and ``excess`` = λ_ch − 1.

    At σ_v = 0 the power is 0 for m > 0 and 1 for m = 0 (linear Maxwell flow);
    ε0 > 0 keeps the denominator positive.
    """
    # m = n = 1, the paper's law: two power calls fewer in every Newton sweep of the implicit march
    if m == 1 and n == 1:
        return b_over_omega * sigma_v / (excess + epsilon0)
    return b_over_omega * np.power(sigma_v, m) / np.power(excess + epsilon0, n)


def flow_coefficient(S, ev, b_over_omega, m, n, epsilon0):
    """f̃ = (B/ω) σ_v^m / (λ_ch − 1 + ε0)^n, per radian of rotation (MPa^-1 rad^-1).

    B/ω is in MPa^-(m+1); de^v/dφ = f̃ S^v with S = S^v (6, ...) and ev = e^v (6, ...).
    """
    return flow_law(stress_intensity(S), stretch_excess(double_dot(ev, ev)), b_over_omega, m, n, epsilon0)


def _flow(e, ev, rubber):
    """(S^v, f̃) at the points."""
    S = viscous_stress(e, ev, rubber["viscous_shear_modulus"])
    f = flow_coefficient(S, ev, rubber["b_over_omega"], rubber["flow_exponent_m"],
                         rubber["flow_exponent_n"], rubber["epsilon0"])
    return S, f


def viscous_rate(e, ev, rubber):
    """de^v/dφ = f̃ S^v (rad^-1), a (6, ...) array."""
    S, f = _flow(e, ev, rubber)
    return f * S


def flow_stiffness(f, excess, ev_dot_S, rubber):
    """Spectral radius of ∂(de^v/dφ)/∂e^v (rad^-1) from invariants of the state.

    f = f̃, excess = λ_ch − 1, ev_dot_S = e^v:S^v.  At fixed e, with
    ∂σ_v/∂S = 3 S/(2 σ_v) and ∂λ_ch/∂e^v = e^v/(3 λ_ch),

        ∂(f̃ S^v)/∂e^v = −f̃ [2 G* I + S^v ⊗ w],
        w = 2 G* m S^v/(S^v:S^v) + n e^v/(3 λ_ch (λ_ch − 1 + ε0)),

    the identity plus a rank-one term: its eigenvalues are −2 G* f̃ and, along S^v,

        −λ_S,   λ_S = f̃ [(m + 1) 2 G* + n e^v:S^v / (3 λ_ch (λ_ch − 1 + ε0))],

    and the stiffness is λ = max(|λ_S|, 2 G* f̃).  MODEL §3 keeps the first term
    of λ_S.  The λ_ch term grows as ε0 shrinks (λ_ch − 1 ≈ e^v:e^v/6 against
    ε0); it is kept because it is exact and cheap (its size measured:
    docs/numerics.md#flow-stiffness).  An explicit step h is stable on the flow
    when h λ lies in the method's real stability interval.
    """
    g2 = 2.0 * rubber["viscous_shear_modulus"]
    stretch_term = rubber["flow_exponent_n"] * ev_dot_S / (3.0 * (1.0 + excess) * (excess + rubber["epsilon0"]))
    along_S = f * ((rubber["flow_exponent_m"] + 1.0) * g2 + stretch_term)
    return np.maximum(np.abs(along_S), g2 * f)


def relaxation_rate(e, ev, rubber):
    """Stiffness λ of the flow per radian at the points (rad^-1): see ``flow_stiffness``."""
    S, f = _flow(e, ev, rubber)
    return flow_stiffness(f, stretch_excess(double_dot(ev, ev)), double_dot(ev, S), rubber)


def dissipation_per_radian(e, ev, rubber):
    """S^v : de^v/dφ = f̃ S^v:S^v ≥ 0 (MPa rad^-1).

    Times ω (rad/s) it is the dissipated power density S^v:ė^v in MPa/s = N·mm/(mm³·s).
    """
    S, f = _flow(e, ev, rubber)
    return f * double_dot(S, S)


def stress(eps, ev, rubber, volumetric_strain=None):
    """σ = K Θ I + 2 G e + 2 G* (e − e^v) (MPa), a (6, ...) array.

    eps is the total strain, e = dev ε; Θ = tr ε unless ``volumetric_strain``
    gives it (e.g. the element-mean dilatation of B̄).
    """
    theta = trace(eps) if volumetric_strain is None else volumetric_strain
    e = deviator(eps)
    return (rubber["bulk_modulus"] * theta * _identity(np.ndim(eps))
            + 2.0 * rubber["shear_modulus"] * e
            + viscous_stress(e, ev, rubber["viscous_shear_modulus"]))

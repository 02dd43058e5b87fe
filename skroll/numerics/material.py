"""Small-strain Bergström–Boyce rubber: a frozen parameter object and pure functions.

Arrays are quadrature-point arrays, symmetric tensors (6, ...) Voigt vectors
(``skroll.numerics.tensor``).  Stresses and moduli in MPa, strains dimensionless, angles
in rad.  With the flow written per radian of rotation (docs/model.md §3, steady
rolling: ė^v = ω de^v/dφ)

    σ      = K Θ I + 2 G e + S^v,       S^v = 2 G* (e − e^v)
    de^v/dφ = f̃ S^v,                    f̃ = (B/ω) σ_v^m / (λ_ch − 1 + ε0)^n
    σ_v    = sqrt(3/2 S^v:S^v),         λ_ch = sqrt(1 + e^v:e^v / 3)
    W      = ½ K Θ² + G e:e + G* (e − e^v):(e − e^v)   (stored energy density)

The immovable tire is the limit of either branch: relaxed (e^v = e, σ = K Θ I +
2 G e) or instantaneous (e^v = 0, shear modulus G + G*).
"""

from dataclasses import dataclass

import numpy as np

from .tensor import deviator, double_dot, identity, trace


@dataclass(frozen=True)
class Rubber:
    """The parameters of the law, as the scene's ``[rubber]`` table names them (``skroll.model.resolve(scene).rubber``).

    bulk_modulus K, shear_modulus G, viscous_shear_modulus G* (MPa);
    flow_exponent_m m, flow_exponent_n n (1); b_over_omega B/ω (MPa^-(m+1));
    epsilon0 ε0 (1).
    """

    bulk_modulus: float
    shear_modulus: float
    viscous_shear_modulus: float
    flow_exponent_m: float
    flow_exponent_n: float
    b_over_omega: float
    epsilon0: float


def viscous_stress(e, ev, rubber):
    """S^v = 2 G* (e − e^v) (MPa), the deviatoric stress of the viscous branch."""
    return 2.0 * rubber.viscous_shear_modulus * (e - ev)


def instantaneous_shear_modulus(rubber):
    """G + G* (MPa): the shear modulus of both branches while e^v holds still (the rolling solve's K, the
    instantaneous immovable tire)."""
    return rubber.shear_modulus + rubber.viscous_shear_modulus


def frozen_viscous_stress(ev, rubber):
    """2 G* e^v (MPa): what a frozen viscous strain adds to the right-hand side of the elastic solve with G + G*
    (σ = K Θ I + 2 (G + G*) e − 2 G* e^v)."""
    return 2.0 * rubber.viscous_shear_modulus * ev


def deviatoric_stress(e, ev, rubber):
    """dev σ = 2 G e + S^v (MPa) of the deviatoric strain e and viscous strain e^v."""
    return 2.0 * rubber.shear_modulus * e + viscous_stress(e, ev, rubber)


def stress(eps, ev, rubber, volumetric_strain=None):
    """σ = K Θ I + 2 G e + 2 G* (e − e^v) (MPa), a (6, ...) array.

    eps is the total strain, e = dev ε; Θ = tr ε unless ``volumetric_strain``
    gives it.  (With the discretization's B̄ strain, tr ε already is the
    element-mean dilatation.)
    """
    theta = trace(eps) if volumetric_strain is None else volumetric_strain
    return rubber.bulk_modulus * theta * identity(np.ndim(eps)) + deviatoric_stress(deviator(eps), ev, rubber)


def strain_energy(theta, e, ev, rubber):
    """W = ½ K Θ² + G e:e + G* (e − e^v):(e − e^v) (MPa = N·mm/mm³), stored in both branches."""
    d = e - ev
    return (
        0.5 * rubber.bulk_modulus * theta**2
        + rubber.shear_modulus * double_dot(e, e)
        + rubber.viscous_shear_modulus * double_dot(d, d)
    )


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


def flow_coefficient(S, ev, rubber):
    """f̃ = (B/ω) σ_v^m / (λ_ch − 1 + ε0)^n, per radian of rotation (MPa^-1 rad^-1).

    de^v/dφ = f̃ S^v with S = S^v (6, ...) and ev = e^v (6, ...).
    """
    return flow_law(
        stress_intensity(S),
        stretch_excess(double_dot(ev, ev)),
        rubber.b_over_omega,
        rubber.flow_exponent_m,
        rubber.flow_exponent_n,
        rubber.epsilon0,
    )


def _flow(e, ev, rubber):
    """(S^v, f̃) at the points."""
    S = viscous_stress(e, ev, rubber)
    return S, flow_coefficient(S, ev, rubber)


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

    and the stiffness is λ = max(|λ_S|, 2 G* f̃).  docs/model.md §3 keeps the first
    term of λ_S.  The λ_ch term grows as ε0 shrinks (λ_ch − 1 ≈ e^v:e^v/6 against
    ε0); it is kept because it is exact and cheap (its size measured:
    docs/numerics.md#flow-stiffness).  An explicit step h is stable on the flow
    when h λ lies in the method's real stability interval.
    """
    g2 = 2.0 * rubber.viscous_shear_modulus
    stretch_term = rubber.flow_exponent_n * ev_dot_S / (3.0 * (1.0 + excess) * (excess + rubber.epsilon0))
    along_S = f * ((rubber.flow_exponent_m + 1.0) * g2 + stretch_term)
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

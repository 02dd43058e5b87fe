"""The plausible ranges that involve several fields (``RANGE_CHECKS``, run by ``skroll.scene.validate``
after each field's own bounds and range), and the physical constants behind them.

Each check takes a scene whose fields are each valid and returns an error message naming the field,
its value, the range and why, or None.
"""

import math

#: the largest value of an integer field (a count or an index past it does not fit in 32 bits)
INT_MAX = 2**31 - 1
#: density of a rubber compound, t/mm³ (1100 kg/m³), for the inertia the model neglects
RUBBER_DENSITY = 1.1e-9
#: the speed ceiling: ρ V² at most this fraction of the instantaneous shear modulus G + G*
#: (V at most half the shear wave speed; docs/model.md#27-plausible-ranges-and-the-speed-ceiling)
INERTIA_FRACTION = 0.25
#: K / (G + G*) at most this (Poisson's ratio 0.499995): beyond it the volumetric term swamps the shear one
BULK_RATIO_MAX = 1e5


def _g(x):
    return f"{x:.4g}"


def _speed_ceiling(scene):
    """ρ V² ≤ INERTIA_FRACTION (G + G*): the model neglects inertia (the centrifugal stress ρ ω² R² = ρ V²)."""
    rubber, v = scene["rubber"], scene["operation"]["speed_kmh"]
    g = rubber["shear_modulus"] + rubber["viscous_shear_modulus"]
    v_max = math.sqrt(INERTIA_FRACTION * g / RUBBER_DENSITY) * 3600.0 / 1e6  # km/h
    if not v <= v_max:
        return (
            f"operation.speed_kmh = {v!r}: must be <= {_g(v_max)} km/h (the model neglects inertia: the "
            f"centrifugal stress rho V^2, rho = {RUBBER_DENSITY:g} t/mm3, must stay below {INERTIA_FRACTION:g} of "
            f"the instantaneous shear modulus G + G* = {_g(g)} MPa, i.e. V below half the shear wave speed)"
        )
    return None


def _moduli_make_a_solid(scene):
    """K ≥ (2/3) G (Poisson's ratio of the relaxed rubber ≥ 0) and K ≤ BULK_RATIO_MAX (G + G*), and also
    K ≤ BULK_RATIO_MAX G for a relaxed modulus G > 0 (the static footprint's)."""
    r = scene["rubber"]
    K, G, G_star = r["bulk_modulus"], r["shear_modulus"], r["viscous_shear_modulus"]
    if not K >= 2.0 / 3.0 * G:
        return (
            f"rubber.bulk_modulus = {K!r}: must be >= 2/3 rubber.shear_modulus = {_g(2 * G / 3)} MPa (a Poisson's "
            "ratio below 0 is a foam, not the near-incompressible rubber of the small-strain law)"
        )
    for name, g in (("rubber.shear_modulus + rubber.viscous_shear_modulus", G + G_star), ("rubber.shear_modulus", G)):
        if g > 0 and not K <= BULK_RATIO_MAX * g:
            return (
                f"rubber.bulk_modulus = {K!r}: must be <= {BULK_RATIO_MAX:g} x {name} = {_g(BULK_RATIO_MAX * g)} MPa "
                "(a Poisson's ratio past 0.499995: the volumetric stiffness swamps the shear one and the linear "
                f"solve loses log10(K/G) of its 16 digits)"
            )
    return None


def _thickness(scene):
    """R0 − Ri ≥ 1e-4 R0: thinner, the radial elements' aspect ratio passes 1e4."""
    tire = scene["tire"]
    thickness = tire["outer_radius"] - tire["inner_radius"]
    if thickness > 0 and not thickness >= 1e-4 * tire["outer_radius"]:
        return (
            f"tire.inner_radius = {tire['inner_radius']!r}: the rubber thickness R0 - Ri = {_g(thickness)} mm must be "
            f">= 1e-4 tire.outer_radius = {_g(1e-4 * tire['outer_radius'])} mm (the radial elements' aspect ratio "
            "would pass 1e4)"
        )
    return None


def _drum_radius(scene):
    """Rd ≥ (R0 − Ri)/8: the patch half-length a ≈ √(2 u0 Rd) stays within Rd/4 (the drum's gap parabolic)
    only for u0 ≤ Rd/32, here at least (R0 − Ri)/256 (0.4 % of the rubber thickness)."""
    rd, tire = scene["drum"]["radius"], scene["tire"]
    least = (tire["outer_radius"] - tire["inner_radius"]) / 8.0
    if not rd >= least:
        return (
            f"drum.radius = {rd!r}: must be >= (tire.outer_radius - tire.inner_radius)/8 = {_g(least)} mm (the patch "
            "half-length a = sqrt(2 u0 Rd) stays within |x2| <= Rd/4, where the drum's gap is parabolic, only for "
            "an approach u0 <= Rd/32: on a smaller drum for no load worth solving)"
        )
    return None


def _axle_torque(scene):
    """|M_axle| ≤ 2 F1 R0: a larger torque needs a friction force over twice the load (rubber: μ ≤ about 1.5)."""
    op, R0 = scene["operation"], scene["tire"]["outer_radius"]
    most = 2.0 * op["load"] * R0
    if not abs(op["axle_torque"]) <= most:
        return (
            f"operation.axle_torque = {op['axle_torque']!r}: must be within +-2 operation.load x tire.outer_radius "
            f"= +-{_g(most)} N.mm (a larger torque needs a friction force over twice the load; rubber's mu is "
            "at most about 1.5)"
        )
    return None


def _wlf_pole(scene):
    """With the WLF law, every boundary temperature above its pole T_ref − C2 (log a_T diverges there)."""
    th = scene["thermal"]
    if th["shift_law"] != "wlf":
        return None
    pole = th["reference_temperature"] - th["wlf_c2"]
    temperatures = [("thermal.ambient_temperature", th["ambient_temperature"])]
    if th["rim"] == "fixed":
        temperatures.append(("thermal.rim_temperature", th["rim_temperature"]))
    for name, t in temperatures:
        if not t > pole + 1.0:
            return (
                f"thermal.wlf_c2 = {th['wlf_c2']!r}: {name} = {t!r} degC must be above the WLF pole "
                f"thermal.reference_temperature - thermal.wlf_c2 = {_g(pole)} degC by 1 K at least "
                "(log10 a_T = -C1 (T - T_ref)/(C2 + T - T_ref) diverges there): raise thermal.wlf_c2"
            )
    return None


#: the plausible ranges that involve several fields (run by ``skroll.scene.validate`` after the rows'
#: own ranges); each takes a scene of valid fields and returns an error message, or None
RANGE_CHECKS = [_thickness, _drum_radius, _moduli_make_a_solid, _speed_ceiling, _axle_torque, _wlf_pole]

"""What the model can represent: a solved scene outside it is refused, not reported."""

import numpy as np

from ..errors import ScopeError
from ..numerics.material import instantaneous_shear_modulus

SMALL_STRAIN_LIMIT = 0.15  # largest approach u0 accepted, as a fraction of the rubber thickness
# penalties at least this multiple of the rubber layer's stiffness 3 (G + G*) / thickness: below it
# the tire sinks into the drum instead of deforming (the default kn is ~4000 times it)
PENALTY_OVER_LAYER = 10.0
# the gap x2²/(2 Rd) is the drum's paraboloid: the patch's half-length at most this fraction of Rd
DRUM_PATCH_FRACTION = 0.25


def check_penalties(model):
    """Refuse penalties too soft to keep the tire out of the drum, before any solve (``model``: skroll.model.Model)."""
    tire = model.tire
    layer = 3.0 * instantaneous_shear_modulus(model.rubber) / (tire.outer_radius - tire.inner_radius)
    for key in ("normal_penalty", "tangential_penalty"):
        k = getattr(model.contact, key)
        if k < PENALTY_OVER_LAYER * layer:
            raise ScopeError(
                f"contact.{key} = {k:g} MPa/mm: too soft, the tire would sink into the drum instead of deforming "
                f"(the rubber layer's stiffness 3 (G + G*)/thickness is {layer:.3g} MPa/mm); use at least "
                f"{PENALTY_OVER_LAYER * layer:.3g} MPa/mm (default 2000)"
            )


def check_approach(model, approach):
    """Refuse an approach u0 (mm) beyond the small-strain range: the load bottoms the tire out."""
    thickness = model.tire.outer_radius - model.tire.inner_radius
    if approach > SMALL_STRAIN_LIMIT * thickness:
        raise ScopeError(
            f"operation.load = {model.operation.load:g} N compresses the rubber by u0 = {approach:.3g} mm, "
            f"{100 * approach / thickness:.1f} % of its thickness {thickness:g} mm: beyond the small-strain "
            f"range of the model ({100 * SMALL_STRAIN_LIMIT:.0f} %); lower the load or use a thicker tire"
        )


def check_contact(disc, active):
    """Refuse a contact set without a single tread point: the mesh is too coarse to carry the patch."""
    if not np.any(active):
        m, R0 = disc.geometry.mesh, disc.geometry.tire.outer_radius
        raise ScopeError(
            f"no tread point is in contact: they are {2 * m.fine_half_angle * R0 / m.n_fine:.3g} mm apart in "
            f"the fine zone (mesh.n_fine = {m.n_fine} over mesh.fine_half_angle = {m.fine_half_angle:g} rad), "
            "more than the contact patch is long; refine mesh.n_fine"
        )


def check_scope(model, approach, overlap, disc, active=None):
    """Refuse results outside the model: a patch too long for the drum's paraboloid gap, a
    penalty that lets the tread sink in, the small-strain range, a patch cut by the sector edge.

    approach: u0 (mm); overlap: g° − u_n at the tread points (mm); active: the contact set solved
    for (default: overlap > 0).  The sink is the penalty's at the points in it: a point pinned out
    of a cycling set that sinks in is the quality gate's to report (contact_set_consistent).
    """
    closed_x2 = np.abs(disc.tread.x2[overlap > 0])
    Rd = model.drum.radius
    if closed_x2.size and closed_x2.max() > DRUM_PATCH_FRACTION * Rd:
        raise ScopeError(
            f"drum.radius = {Rd:g} mm: the contact patch reaches x2 = {closed_x2.max():.3g} mm, more than "
            f"{DRUM_PATCH_FRACTION:g} Rd, where the drum's parabolic gap x2²/(2 Rd) no longer holds; use a larger drum"
        )
    sink = float(np.max(overlap if active is None else overlap[active], initial=0.0))
    if sink > 0.1 * approach:
        kn = model.contact.normal_penalty
        raise ScopeError(
            f"contact.normal_penalty = {kn:g} MPa/mm: the tread sinks {sink:.3g} mm into the drum, more than a "
            f"tenth of the approach u0 = {approach:.3g} mm; raise contact.normal_penalty"
        )
    check_approach(model, approach)
    closed = (overlap > 0).reshape(disc.surface.weight.shape).any(axis=0)
    q = model.mesh.quadrature
    if closed[:q].any() or closed[-q:].any():
        raise ScopeError(
            f"the contact patch reaches the sector edge (mesh.phi_minus = {model.mesh.phi_minus:g}, "
            f"mesh.phi_plus = {model.mesh.phi_plus:g} rad): widen the sector"
        )

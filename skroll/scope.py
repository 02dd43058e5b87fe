"""What the model can represent: a solved scene outside it is refused, not reported."""

from .scene import SceneError

SMALL_STRAIN_LIMIT = 0.15  # largest approach u0 accepted, as a fraction of the rubber thickness


class ScopeError(SceneError):
    """The scene solved, but lies outside what the model can represent."""


def check_scope(scene, approach, overlap, disc):
    """Refuse results outside the small-strain range or cut by the sector edge.

    approach: u0 (mm); overlap: g° − u_n at the tread points (mm).
    """
    thickness = scene["tire"]["outer_radius"] - scene["tire"]["inner_radius"]
    if approach > SMALL_STRAIN_LIMIT * thickness:
        raise ScopeError(
            f"operation.load = {scene['operation']['load']:g} N compresses the rubber by u0 = {approach:.3g} mm, "
            f"{100 * approach / thickness:.1f} % of its thickness {thickness:g} mm: beyond the small-strain "
            f"range of the model ({100 * SMALL_STRAIN_LIMIT:.0f} %); lower the load or use a thicker tire"
        )
    closed = (overlap > 0).reshape(disc.surface.weight.shape).any(axis=0)
    q = scene["mesh"]["quadrature"]
    if closed[:q].any() or closed[-q:].any():
        raise ScopeError(
            f"the contact patch reaches the sector edge (mesh.phi_minus = {scene['mesh']['phi_minus']:g}, "
            f"mesh.phi_plus = {scene['mesh']['phi_plus']:g} rad): widen the sector"
        )

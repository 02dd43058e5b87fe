"""Structured hexahedral mesh of the tire sector, with its row structure, and the tread profile.

The rubber ring between the rim radius Ri and the tread radius R0 is meshed in
tensor coordinates (r, φ, ξ) and mapped to Cartesian coordinates

    x1 = r cos φ,   x2 = r sin φ,   x3 = ξ · w(r) / 2,

where w(r) = Hi + (H0 − Hi)(r − Ri)/(R0 − Ri) is the width of the trapezoid
cross-section at radius r (lengths in mm, angles in rad).  ξ runs over [−1, 1]
(full model), [0, 1] (half model, x3 ≥ 0) or, in plane strain, x3 spans the
tread width H0 with a single element layer.

Node (ir, iφ, iz) has index iφ + nφ·ir + nφ·nr·iz and element (ir, iφ, iz)
has index iφ + (nφ−1)·ir + (nφ−1)(nr−1)·iz (the ordering of
``MeshHex.init_tensor``), so the elements of one circumferential row — same
radial and axial index — are contiguous and ordered by φ.  A tread profile
(tire.shoulder_radius, tire.crown_radius) replaces the map of (r, ξ) by
``section_points`` on the same grid (docs/model.md, Profiles).
"""

import math
from dataclasses import dataclass

import numpy as np
from skfem import MeshHex

from ..errors import SceneError


@dataclass(frozen=True)
class SectorMesh:
    """The sector mesh and the tensor structure the solvers march along.

    ``mesh`` is the Cartesian scikit-fem mesh; ``r``, ``phi``, ``xi`` are the
    node coordinates of the tensor grid; ``fixed`` masks the constrained
    degrees of freedom (dof = 3·node + component).
    """

    mesh: MeshHex
    r: np.ndarray
    phi: np.ndarray
    xi: np.ndarray
    half_model: bool
    plane_strain: bool
    fixed: np.ndarray
    periodic: bool = False
    tread: np.ndarray | None = None  # (2, K) (ir, iz) of the tread's node columns; None: the top layer

    @property
    def tread_path(self):
        """(2, K) tensor positions (ir, iz) of the tread node columns, across the tread in order."""
        if self.tread is not None:
            return self.tread
        nr, _, nz = self.shape
        return np.vstack([np.full(nz + 1, nr), np.arange(nz + 1)])

    @property
    def shape(self):
        """Element counts (n_radial, n_phi, n_axial)."""
        return len(self.r) - 1, len(self.phi) - 1, len(self.xi) - 1

    @property
    def element_index(self):
        """(3, n_elements) radial, angular and axial index of every element."""
        nr, nphi, nz = self.shape
        iz, ir, iphi = np.unravel_index(np.arange(nr * nphi * nz), (nz, nr, nphi))
        return np.vstack([ir, iphi, iz])

    @property
    def element_rows(self):
        """(n_rows, n_phi) element indices; row k holds one (ir, iz) pair, by φ."""
        nr, nphi, nz = self.shape
        return np.arange(nr * nphi * nz).reshape(nz * nr, nphi)

    def node(self, ir, iphi, iz):
        """Node index of tensor position (ir, iφ, iz); accepts arrays.

        On a closed ring (``periodic``) the layer φ = +π is the layer φ = −π.
        """
        nphi, nr = len(self.phi), len(self.r)
        iphi = np.asarray(iphi)
        if self.periodic:
            iphi = iphi % (nphi - 1)
        return iphi + nphi * np.asarray(ir) + nphi * nr * np.asarray(iz)


def point_rows(element_rows, n_points):
    """(n_rows · n_points, n_phi) quadrature-point indices of every point row.

    Point q of element e has index e·n_points + q; a point row collects the
    same-name point q of every element of an element row, ordered by φ.
    """
    p = element_rows[:, None, :] * n_points + np.arange(n_points)[None, :, None]
    return p.reshape(-1, element_rows.shape[1])


def graded_angles(phi_minus, phi_plus, fine_half_angle, n_fine, growth):
    """Node angles: n_fine uniform elements on [−a, a], geometric growth outside.

    Each side grows from the fine step h = 2a/n_fine with ratio ≤ ``growth``
    (the ratio is lowered so that the last element ends exactly at φ±).
    """
    h = 2.0 * fine_half_angle / n_fine
    fine = np.linspace(-fine_half_angle, fine_half_angle, n_fine + 1)
    left = fine_half_angle + _growing_steps(-phi_minus - fine_half_angle, h, growth).cumsum()
    right = fine_half_angle + _growing_steps(phi_plus - fine_half_angle, h, growth).cumsum()
    return np.concatenate([-left[::-1], fine, right])


def _growing_steps(length, h, growth):
    """Steps h·q, h·q², … with q ≤ growth whose sum is exactly ``length``."""
    if growth == 1.0 or length <= h * growth:
        n = max(1, int(round(length / h)))
        return np.full(n, length / n)
    n = int(np.ceil(np.log1p(length * (growth - 1.0) / (h * growth)) / np.log(growth)))
    k = np.arange(1, n + 1)
    if n * h >= length:
        return np.full(n, length / n)
    lo, hi = 1.0, growth
    for _ in range(200):  # bisection on the ratio; the sum is monotone in q
        q = 0.5 * (lo + hi)
        lo, hi = (q, hi) if (h * q**k).sum() < length else (lo, q)
    steps = h * (0.5 * (lo + hi)) ** k
    return steps * (length / steps.sum())


def radial_nodes(inner_radius, outer_radius, n_radial, radial_ratio):
    """Radii of the node layers; innermost over outermost element thickness = ratio."""
    if n_radial == 1 or radial_ratio == 1.0:
        return np.linspace(inner_radius, outer_radius, n_radial + 1)
    steps = radial_ratio ** (-np.arange(n_radial) / (n_radial - 1))
    return inner_radius + (outer_radius - inner_radius) * np.concatenate([[0.0], steps.cumsum()]) / steps.sum()


def build_mesh(geometry):
    """The sector mesh of a ``skroll.model.Geometry``: its tire's section by its mesh specification."""
    tire, m = geometry.tire, geometry.mesh
    r = radial_nodes(tire.inner_radius, tire.outer_radius, m.n_radial, m.radial_ratio)
    periodic = m.full_revolution
    phi_minus, phi_plus = (-np.pi, np.pi) if periodic else (m.phi_minus, m.phi_plus)
    phi = graded_angles(phi_minus, phi_plus, m.fine_half_angle, m.n_fine, m.growth)
    if m.plane_strain:
        xi = np.array([-1.0, 1.0])
    elif not is_sharp(tire):
        half = axial_nodes(section_profile(tire), 0.5 * tire.tread_width, m.n_axial)
        xi = half if m.half_model else np.concatenate([-half[:0:-1], half])
    elif m.half_model:
        xi = np.linspace(0.0, 1.0, m.n_axial + 1)
    else:
        xi = np.linspace(-1.0, 1.0, 2 * m.n_axial + 1)
    return sector_mesh(r, phi, xi, tire, half_model=m.half_model, plane_strain=m.plane_strain, periodic=periodic)


def sector_mesh(r, phi, xi, tire, half_model=False, plane_strain=False, periodic=False):
    """Map the tensor grid (r, φ, ξ) to the trapezoid ring sector and mark constraints.

    Constrained: every component on the rim r = Ri and on the faces φ = φ±;
    u3 on x3 = 0 in the half model; u3 everywhere in plane strain.  With
    ``periodic`` (phi spanning [−π, π]) the ring is closed: the elements of the
    last layer take the nodes of the layer φ = −π instead of their own, which
    stay in the node array unused and constrained (so the node numbering keeps
    its tensor structure).  A profiled tire (``is_sharp`` false) is mapped by
    ``section_points`` and its tread follows the outer boundary (``tread_path``).
    """
    mesh, tread = _mapped_mesh(r, phi, xi, tire, half_model, plane_strain)
    nphi, nr, nz = len(phi), len(r), len(xi)
    iphi, ir, iz = np.meshgrid(np.arange(nphi), np.arange(nr), np.arange(nz), indexing="ij")
    iphi, ir, iz = iphi.ravel(), ir.ravel(), iz.ravel()
    node = iphi + nphi * ir + nphi * nr * iz
    fixed = np.zeros((mesh.p.shape[1], 3), dtype=bool)
    if periodic:
        wrap = np.arange(mesh.p.shape[1])
        last = iphi == nphi - 1
        wrap[node[last]] = node[last] - (nphi - 1)
        mesh = MeshHex(mesh.p, wrap[mesh.t])
        fixed[node[(ir == 0) | last]] = True
    else:
        fixed[node[(ir == 0) | (iphi == 0) | (iphi == nphi - 1)]] = True
    if plane_strain:
        fixed[:, 2] = True
    elif half_model:
        fixed[node[iz == 0], 2] = True
    return SectorMesh(
        mesh, np.asarray(r), np.asarray(phi), np.asarray(xi), half_model, plane_strain, fixed.ravel(), periodic, tread
    )


def _mapped_mesh(r, phi, xi, tire, half_model, plane_strain):
    """The Cartesian mesh of the tensor grid and the tread path (None: the top layer)."""
    R0, Ri = tire.outer_radius, tire.inner_radius
    H0, Hi = tire.tread_width, tire.base_width
    if is_sharp(tire):

        def x3(p):
            if plane_strain:
                return 0.5 * H0 * p[2]
            return 0.5 * p[2] * (Hi + (H0 - Hi) * (p[0] - Ri) / (R0 - Ri))

        grid = MeshHex.init_tensor(r, phi, xi)
        return grid.morphed(lambda p: p[0] * np.cos(p[1]), lambda p: p[0] * np.sin(p[1]), x3), None
    if plane_strain:
        raise SceneError(
            "tire.shoulder_radius, tire.crown_radius: plane strain has one axial layer and no tread profile: "
            "set tire.shoulder_radius = 0 and tire.crown_radius = inf, or mesh.plane_strain = false"
        )
    profile = section_profile(tire)
    grid = MeshHex.init_tensor(r, phi, xi)
    radius, x3 = section_points(profile, grid.p[0], grid.p[2])
    mesh = MeshHex(np.vstack([radius * np.cos(grid.p[1]), radius * np.sin(grid.p[1]), x3]), grid.t)
    path = tread_path(profile, np.asarray(r), np.asarray(xi), half_model)
    return mesh, path


# ---------------------------------------------------------------------------- the tread profile
#: the block corner of the section grid sits this far along the shoulder fillet (0: its start, 1: its end)
SPLIT = 0.5
#: the sides of the section join the tread lines down to this drop below R0, as a fraction of R0 − Ri
TOUCH = 0.25
#: ratio of consecutive axial element sizes away from the start of the fillet
AXIAL_GROWTH = 1.3
#: axial elements per quarter turn of the fillet, per mesh.n_axial, at the fillet's start
ARC_ELEMENTS = 1.0


def is_sharp(tire):
    """True for today's section: sharp tread corners and a flat tread (the trapezoid's code path)."""
    return getattr(tire, "shoulder_radius", 0.0) == 0.0 and getattr(tire, "crown_radius", math.inf) == math.inf


@dataclass(frozen=True)
class Profile:
    """The half section x3 ≥ 0 in the (r, x3) plane: a crown arc, a shoulder fillet and the sidewall.

    The crown is the circle of radius ``crown`` through (R0, 0) centred on x3 = 0 (inf: the line
    r = R0); the sidewall is the trapezoid's line from the rim corner A = (Ri, Hi/2) through
    (R0, H0/2); the fillet of radius ``shoulder`` is tangent to both, centred at ``centre``.
    Along the outer curve (arc length s from (R0, 0)) the crown ends at s = ``crown_length``
    (crown angle ``alpha``) and the fillet turns from ``alpha`` to ``beta``, the angle of the
    sidewall's outward normal (angles from e_r toward e_3).
    """

    R0: float
    Ri: float
    Hi: float
    crown: float
    shoulder: float
    alpha: float
    beta: float
    crown_length: float
    centre: tuple

    @property
    def fillet_length(self):
        return self.shoulder * (self.beta - self.alpha)

    @property
    def split(self):
        """Arc length of the block corner: the end of the top edge of the section grid."""
        return self.crown_length + SPLIT * self.fillet_length

    def outer(self, s):
        """(r, x3) of the outer curve at arc length s (mm; crown, then fillet)."""
        s = np.asarray(s, dtype=float)
        if math.isinf(self.crown):
            cr, cz = self.R0 + 0.0 * s, s
        else:
            cr, cz = self.R0 - self.crown + self.crown * np.cos(s / self.crown), self.crown * np.sin(s / self.crown)
        b = self.alpha + (s - self.crown_length) / self.shoulder if self.shoulder > 0 else np.full_like(s, self.alpha)
        fr, fz = self.centre[0] + self.shoulder * np.cos(b), self.centre[1] + self.shoulder * np.sin(b)
        on_crown = s <= self.crown_length
        return np.where(on_crown, cr, fr), np.where(on_crown, cz, fz)

    @property
    def fillet_end(self):
        """T_s, where the fillet meets the sidewall (the corner when the shoulder is sharp)."""
        r, z = self.outer(self.crown_length + self.fillet_length)
        return float(r), float(z)

    @property
    def wall_length(self):
        """Length of the straight sidewall, from the rim corner A to T_s."""
        return math.hypot(self.fillet_end[0] - self.Ri, self.fillet_end[1] - 0.5 * self.Hi)

    @property
    def side_length(self):
        return self.wall_length + (1.0 - SPLIT) * self.fillet_length

    def side(self, u):
        """(r, x3) at arc length u up the side edge: the sidewall from A, then the fillet back to the split."""
        u, (tr, tz), length = np.asarray(u, dtype=float), self.fillet_end, self.wall_length
        c, (fr, fz) = np.clip(u / length, 0.0, 1.0), self.outer(self.crown_length + self.fillet_length - (u - length))
        wall = (self.Ri + c * (tr - self.Ri), 0.5 * self.Hi + c * (tz - 0.5 * self.Hi))
        return np.where(u <= length, wall[0], fr), np.where(u <= length, wall[1], fz)


def section_profile(tire):
    """The ``Profile`` of a tire's section; ``SceneError`` naming the fields if the fillet does not fit."""
    R0, Ri, H0, Hi = tire.outer_radius, tire.inner_radius, tire.tread_width, tire.base_width
    rc, rho = getattr(tire, "crown_radius", math.inf), getattr(tire, "shoulder_radius", 0.0)
    dr, dz = R0 - Ri, 0.5 * (H0 - Hi)
    ell = math.hypot(dr, dz)
    nu = (-dz / ell, dr / ell)  # outward normal of the sidewall
    c = nu[0] * R0 + nu[1] * 0.5 * H0  # the sidewall: nu · x = c
    beta = math.atan2(nu[1], nu[0])
    if math.isinf(rc):
        centre = (R0 - rho, (c - rho - nu[0] * (R0 - rho)) / nu[1])
        alpha, crown_length = 0.0, centre[1]
    else:
        cos_gap = (c - rho - nu[0] * (R0 - rc)) / (rc - rho)
        if not -1.0 < cos_gap < 1.0:
            raise SceneError(_misfit(tire, "the crown arc does not meet the sidewall"))
        alpha = beta - math.acos(cos_gap)
        centre = (R0 - rc + (rc - rho) * math.cos(alpha), (rc - rho) * math.sin(alpha))
        crown_length = rc * alpha
    profile = Profile(R0, Ri, Hi, rc, rho, alpha, beta, crown_length, centre)
    tr, tz = profile.fillet_end
    if not (0.0 <= alpha < beta and centre[1] > 0.0):
        raise SceneError(_misfit(tire, "the shoulder fillet does not fit on the tread"))
    if not (tr - Ri) * dr + (tz - 0.5 * Hi) * dz > 0.0:
        raise SceneError(_misfit(tire, "the profile drops below the rim"))
    return profile


def _misfit(tire, why):
    return (
        f"tire.shoulder_radius = {getattr(tire, 'shoulder_radius', 0.0)!r}, "
        f"tire.crown_radius = {getattr(tire, 'crown_radius', math.inf)!r}: {why} "
        f"(tread width {tire.tread_width!r}, rubber {tire.outer_radius - tire.inner_radius!r} mm thick)"
    )


def axial_nodes(profile, half_width, n_axial):
    """ξ ∈ [0, 1] of the node columns: arc length along the top edge over its length.

    Element size h0 = half_width / n_axial on the crown (today's spacing), h_arc = min(h0,
    ρ π / (2 ARC_ELEMENTS n_axial)) at the start of the fillet, growing by ``AXIAL_GROWTH`` per
    element with the distance from it both ways: the fillet's loaded part has nodes on every mesh,
    refined with n_axial.  A node sits on the start of the fillet (where the curvature jumps);
    each side is equidistributed in ∫ ds / h, no element longer than h; at least n_axial elements.
    """
    h0, length, start = half_width / n_axial, profile.split, profile.crown_length
    if profile.shoulder == 0.0:
        return np.linspace(0.0, 1.0, max(n_axial, int(round(length / h0))) + 1)
    h_arc = min(h0, profile.shoulder * 0.5 * math.pi / (ARC_ELEMENTS * n_axial))
    crown = _equidistributed(0.0, start, h0, h_arc, start, n_min=1)
    fillet = _equidistributed(start, length, h0, h_arc, start, n_min=2)
    if len(crown) + len(fillet) - 2 < n_axial:
        crown = _equidistributed(0.0, start, h0, h_arc, start, n_min=n_axial - len(fillet) + 1)
    xi = np.concatenate([crown, fillet[1:]]) / length
    xi[0], xi[-1] = 0.0, 1.0
    return xi


def _equidistributed(a, b, h0, h_arc, start, n_min):
    """Nodes on [a, b] equidistributed in ∫ ds/h, h = min(h0, h_arc + (q − 1)|s − start|); ≥ n_min elements."""
    s = np.linspace(a, b, 4001)
    h = np.minimum(h0, h_arc + (AXIAL_GROWTH - 1.0) * np.abs(s - start))
    density = np.concatenate([[0.0], np.cumsum(0.5 * (1.0 / h[1:] + 1.0 / h[:-1]) * np.diff(s))])
    n = max(n_min, int(math.ceil(density[-1] - 1e-9)))  # no element over its size h
    nodes = np.interp(np.linspace(0.0, density[-1], n + 1), density, s)
    nodes[0], nodes[-1] = a, b
    return nodes


def section_points(profile, r, xi):
    """(radius, x3) of tensor points (r, ξ): a Coons patch of the rim, mid-plane, top edge and side edge.

    t = (r − Ri)/(R0 − Ri); the top edge (t = 1) is the outer curve up to ``profile.split`` at arc
    length |ξ| · split, the rim (t = 0) is x3 = |ξ| Hi/2, the mid-plane (ξ = 0) r = Ri + t (R0 − Ri)
    and the side edge (|ξ| = 1) the sidewall and the rest of the fillet at arc length t · side_length.
    For the sharp flat section this is today's map x3 = ξ w(r)/2 (the rim terms cancel); x3 ± as ξ.
    """
    p = profile
    t, a = (np.asarray(r, dtype=float) - p.Ri) / (p.R0 - p.Ri), np.abs(xi)
    top_r, top_z = p.outer(a * p.split)
    side_r, side_z = p.side(t * p.side_length)
    end_r, end_z = p.outer(p.split)
    radius = (1 - a) * (p.Ri + t * (p.R0 - p.Ri)) + a * side_r + t * top_r - (1 - a) * t * p.R0 - a * t * end_r
    x3 = a * side_z + t * top_z - a * t * end_z
    return radius, np.sign(xi) * x3


def tread_path(profile, sector_r, xi, half_model):
    """(2, K) tensor positions (ir, iz) of the outer boundary's node columns, in order across the tread.

    The top edge, and, with a shoulder, the side edges down to the drop TOUCH · (R0 − Ri) below R0
    (the rest of the fillet and the sidewall's top, which a loaded tire can press on the drum).
    """
    nr, nz = len(sector_r) - 1, len(xi) - 1
    top = np.vstack([np.full(nz + 1, nr), np.arange(nz + 1)])
    if profile.shoulder == 0.0:
        return top
    radius, _ = section_points(profile, sector_r, np.ones_like(sector_r))
    below = radius[:nr][::-1] < profile.R0 - TOUCH * (profile.R0 - profile.Ri)  # from ir = nr − 1 down
    side = np.arange(nr - 1, nr - 1 - int(np.argmax(np.append(below, True))), -1)
    right = np.vstack([side, np.full(len(side), nz)]).astype(int)
    if half_model:
        return np.hstack([top, right])
    left = np.vstack([side[::-1], np.zeros(len(side))]).astype(int)
    return np.hstack([left, top, right])

"""The tread profile: tire.shoulder_radius rounds the tread corners, tire.crown_radius crowns the tread.

The default (sharp, flat) section is today's mesh node for node; a profile is mapped to the same
structured grid, its tread lines follow the outer boundary and its gap is that of the curved surface.
"""

import math
import warnings

import numpy as np
import pytest
from conftest import MESH_24, MESH_36
from skfem import MeshHex

from skroll.errors import SceneError
from skroll.model import resolve
from skroll.numerics.assembly import quadrature_basis
from skroll.numerics.contact import initial_penetration
from skroll.numerics.discretize import discretize
from skroll.numerics.mesh import AXIAL_GROWTH, build_mesh, is_sharp, section_profile, sector_mesh
from skroll.scene import load_scene
from skroll.static import solve_static

COARSE = MESH_24 + ["mesh.growth=1.4", "mesh.fine_half_angle=0.2"]


def model(*overrides):
    return resolve(load_scene(overrides=list(overrides)))


def static(*overrides, disc=None):
    m = model(*overrides)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        r = solve_static(m, disc).summary
    assert r["converged"]
    return r


def todays_mesh(r, phi, xi, tire):
    """The trapezoid map of the sector mesher before profiles (x3 = ξ w(r)/2)."""
    R0, Ri, H0, Hi = tire.outer_radius, tire.inner_radius, tire.tread_width, tire.base_width
    return MeshHex.init_tensor(r, phi, xi).morphed(
        lambda p: p[0] * np.cos(p[1]),
        lambda p: p[0] * np.sin(p[1]),
        lambda p: 0.5 * p[2] * (Hi + (H0 - Hi) * (p[0] - Ri) / (R0 - Ri)),
    )


@pytest.mark.parametrize("sets", [[], ["mesh.half_model=false"], ["mesh.full_revolution=true"]])
def test_default_scene_is_todays_mesh_node_for_node(sets):
    m = model(*MESH_24, *sets)
    assert m.tire.shoulder_radius == 0.0 and m.tire.crown_radius == math.inf and is_sharp(m.tire)
    sector = build_mesh(m.geometry)
    n = m.mesh.n_axial
    xi = np.linspace(0.0, 1.0, n + 1) if m.mesh.half_model else np.linspace(-1.0, 1.0, 2 * n + 1)
    assert np.array_equal(sector.xi, xi) and sector.tread is None
    old = todays_mesh(sector.r, sector.phi, xi, m.tire)
    assert np.array_equal(sector.mesh.p, old.p)
    if not m.mesh.full_revolution:
        assert np.array_equal(sector.mesh.t, old.t)
    disc = discretize(m.geometry, sector)
    x1, x2 = disc.tread.x1, disc.tread.x2
    assert np.array_equal(disc.tread.gap_shape, initial_penetration(x2, 0.0, 312.8, m.drum.radius, x1))
    assert np.array_equal(disc.surface.x[2][:, 0], old.p[2][sector.node(len(sector.r) - 1, 0, np.arange(len(xi)))])


@pytest.mark.parametrize("rho, rc", [(4.0, math.inf), (0.0, 500.0), (6.0, 400.0)])
def test_fillet_is_tangent_to_crown_and_sidewall(rho, rc):
    tire = model(f"tire.shoulder_radius={rho}", f"tire.crown_radius={rc}").tire
    p = section_profile(tire)
    (fr, fz), (dr, dz) = p.centre, (40.0, 0.5 * (149.0 - 162.6))
    wall = (-dz * (fr - 272.8) + dr * (fz - 81.3)) / math.hypot(dr, dz)  # signed distance to the sidewall
    assert wall == pytest.approx(-rho, abs=1e-9)
    crown = math.hypot(fr - (312.8 - rc), fz) if math.isfinite(rc) else 312.8 - fr
    assert (rc - crown if math.isfinite(rc) else crown) == pytest.approx(rho, abs=1e-9)
    s = np.linspace(0.0, p.crown_length + p.fillet_length, 2001)
    r, z = p.outer(s)
    assert np.allclose(np.hypot(np.diff(r), np.diff(z)), np.diff(s), rtol=1e-5)  # arc length, continuous
    assert r[0] == 312.8 and z[0] == 0.0


@pytest.mark.parametrize("sets", [MESH_24, MESH_36, []])
def test_tread_nodes_lie_on_the_profile_and_the_loaded_arc_has_nodes(sets):
    m = model(*sets, "tire.shoulder_radius=4", "tire.crown_radius=600")
    sector, p = build_mesh(m.geometry), section_profile(m.tire)
    ir, iz = sector.tread_path
    nodes = sector.node(ir, 0, iz)[ir == len(sector.r) - 1]  # the top edge (the sides go on down the wall)
    radius, x3 = np.hypot(*sector.mesh.p[:2, nodes]), sector.mesh.p[2, nodes]
    s = np.linspace(0.0, p.crown_length + p.fillet_length, 200001)
    cr, cz = p.outer(s)
    distance = np.hypot(radius[:, None] - cr[None, :], x3[:, None] - cz[None, :]).min(axis=1)
    assert distance.max() < 1e-3
    # a node on the start of the fillet, the next within about a quarter turn / n_axial (the loaded part)
    angle = np.arctan2(x3 - p.centre[1], radius - p.centre[0])
    on_arc = angle[(angle > p.alpha - 1e-9) & (x3 > p.centre[1] - 1.0)]
    assert np.abs(on_arc - p.alpha).min() < 1e-9
    assert ((on_arc > p.alpha + 1e-9) & (on_arc <= p.alpha + AXIAL_GROWTH * 0.5 * math.pi / m.mesh.n_axial)).any()
    basis = quadrature_basis(sector.mesh, 2)
    det = basis.mapping.detDF(basis.X)
    assert (det < 0).all() or (det > 0).all()


def test_gap_is_the_curved_surface_overlap():
    """g° against the exact overlap Rd − |x − drum axis| of the undeformed tread nodes."""
    m = model(*COARSE, "tire.shoulder_radius=5", "tire.crown_radius=400")
    disc = discretize(m.geometry)
    t, Rd = disc.tread, m.drum.radius
    exact = Rd - np.hypot(312.8 + Rd - t.x1, t.x2)
    near = np.abs(t.x2) < 15.0
    assert np.abs(t.gap_shape - exact)[near].max() < 5e-4  # O(x2⁴/R³)
    drop = 312.8 - np.hypot(t.x1, t.x2)
    assert drop[near].max() > 3.0 and np.abs(t.gap_shape - exact)[near & (drop > 3.0)].max() < 5e-4


def test_large_crown_radius_is_the_flat_result():
    flat = static(*COARSE)
    for rc, tol in ((1e9, 1e-6), (1e7, 1e-4)):
        crowned = static(*COARSE, f"tire.crown_radius={rc}")
        assert crowned["approach_mm"] == pytest.approx(flat["approach_mm"], rel=tol)
        for key in ("peak_pressure_MPa", "length_mm", "width_mm"):
            assert crowned["contact"][key] == pytest.approx(flat["contact"][key], rel=tol)
    # the difference is the crown's drop (H0/2)²/(2 Rc), not round-off: it scales as 1/Rc
    d7, d8 = (static(*COARSE, f"tire.crown_radius={rc}")["approach_mm"] - flat["approach_mm"] for rc in (1e7, 1e8))
    assert d7 / d8 == pytest.approx(10.0, rel=0.05)


def sharp_on(sector, m):
    """The sharp section meshed with a profile's axial nodes (ξ as a fraction of the width)."""
    sharp = sector_mesh(sector.r, sector.phi, sector.xi, model(*COARSE).tire, half_model=True)
    return discretize(m.geometry, sharp)


def test_small_shoulder_radius_tends_to_the_sharp_result():
    """ρ = 8, 4, 2, 1 mm: approach and contact width tend to the sharp corner's on the same axial nodes."""
    gaps = []
    for rho in (8.0, 4.0, 2.0, 1.0):
        m = model(*COARSE, f"tire.shoulder_radius={rho}")
        round_ = static(*COARSE, f"tire.shoulder_radius={rho}")
        sharp = static(*COARSE, disc=sharp_on(build_mesh(m.geometry), model(*COARSE)))
        gaps.append(
            (
                abs(round_["approach_mm"] / sharp["approach_mm"] - 1.0),
                abs(round_["contact"]["width_mm"] / sharp["contact"]["width_mm"] - 1.0),
            )
        )
    gaps = np.array(gaps)
    assert (np.diff(gaps, axis=0) < 0).all()  # monotone
    assert gaps[-1, 0] < 0.3 * gaps[0, 0] and gaps[-1, 1] < 0.3 * gaps[0, 1]
    assert gaps[-1, 1] < 0.02


@pytest.mark.slow
def test_shoulder_peak_pressure_converges_under_refinement():
    """A heavily loaded flat tread with a 4 mm shoulder: the peak sits on the start of the fillet and converges.

    Reference 2.63 MPa: 32 fine elements over ±0.2 rad (growth 1.4), 24 radial layers graded 16:1 toward
    the tread, n_axial = 18 (2.65 with 16 layers 8:1 and n_axial = 12).  The ladder is not yet asymptotic:
    72 × 12 × 9 gives 2.85 (docs/model.md, Profiles).  The sharp corner under stick grows instead.
    """
    ladder = (MESH_24, MESH_36, ["mesh.n_fine=48", "mesh.n_radial=8", "mesh.n_axial=6"])
    results = [static(*mesh, "tire.shoulder_radius=4", "operation.load=16000")["contact"] for mesh in ladder]
    peaks = [c["peak_pressure_MPa"] for c in results]
    start = section_profile(model("tire.shoulder_radius=4").tire).crown_length
    assert all(c["peak_pressure_x3_mm"] == pytest.approx(start, abs=1e-6) for c in results)
    assert abs(peaks[2] - peaks[1]) < 0.5 * abs(peaks[1] - peaks[0])
    assert peaks == pytest.approx([2.63] * 3, rel=0.08)
    stick = ["contact.static_tangential=stick"]  # 11.5 kN
    sharp = [static(*mesh, *stick)["contact"] for mesh in ladder]
    assert all(c["peak_pressure_x3_mm"] == pytest.approx(74.5) for c in sharp)  # on the corner
    assert sharp[0]["peak_pressure_MPa"] < sharp[1]["peak_pressure_MPa"] < sharp[2]["peak_pressure_MPa"]


@pytest.mark.parametrize(
    "sets, words",
    [
        (["tire.shoulder_radius=-1"], ["tire.shoulder_radius = -1.0", ">= 0"]),
        (["tire.crown_radius=0"], ["tire.crown_radius = 0.0", "> 0"]),
        (["tire.crown_radius=-inf"], ["tire.crown_radius = -inf"]),
        (["tire.shoulder_radius=80"], ["tire.shoulder_radius = 80.0", "below the rim"]),
        (["tire.shoulder_radius=100"], ["tire.shoulder_radius = 100.0", "does not fit"]),
        (["tire.shoulder_radius=39", "tire.crown_radius=100"], ["tire.crown_radius = 100.0", "below the rim"]),
        (["tire.crown_radius=75"], ["tire.crown_radius = 75.0", "does not meet the sidewall"]),
        (
            ["tire.shoulder_radius=2", "mesh.plane_strain=true", "mesh.half_model=false"],
            ["tire.shoulder_radius", "plane strain"],
        ),
    ],
)
def test_profile_errors_name_the_field(sets, words):
    with pytest.raises(SceneError) as err:
        build_mesh(model(*MESH_24, *sets).geometry)
    assert all(w in str(err.value) for w in words), str(err.value)


@pytest.mark.parametrize("extra", [["tire.shoulder_radius=4"], ["tire.shoulder_radius=4", "mesh.half_model=false"]])
def test_the_size_estimate_counts_the_profiled_mesh_exactly(extra):
    from skroll.checks.size import estimate

    scene = load_scene(overrides=["mesh.n_fine=16", "mesh.n_radial=3", "mesh.n_axial=2", *extra])
    assert estimate(scene).dofs == discretize(resolve(scene).geometry).n_dofs  # the fillet adds columns


def test_self_heating_of_a_profiled_tire_is_refused_by_name():
    from skroll.thermal.heating import steady_heating

    with pytest.raises(SceneError, match="tire.shoulder_radius"):
        steady_heating(load_scene(overrides=["tire.shoulder_radius=4", "mesh.n_fine=16", "mesh.n_radial=3"]))

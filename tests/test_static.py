"""Static footprint: load control, Hertz verification, penalty limit, symmetry, solvers."""

import numpy as np
import pytest
from conftest import MESH_16

from skroll.model import resolve
from skroll.numerics.discretize import discretize
from skroll.numerics.linsolve import available_methods
from skroll.numerics.mesh import sector_mesh
from skroll.scene import load_scene
from skroll.static import solve_static

COARSE = MESH_16 + ["mesh.n_axial=3", "mesh.growth=1.4", "mesh.fine_half_angle=0.2"]


def coarse(*overrides):
    return load_scene(overrides=COARSE + list(overrides))


@pytest.fixture(scope="module")
def half():
    return solve_static(coarse())


def test_load_met_to_1e6(half):
    assert half["converged"]
    assert half["load_N"] == pytest.approx(11500.0, rel=1e-6)
    assert 0 < half["approach_mm"] < 0.15 * 40.0
    c = half["contact"]
    assert c["x2_start_mm"] < 0 < c["x2_end_mm"]
    assert 0 < c["area_mm2"] <= c["length_mm"] * c["width_mm"] * 1.2


def test_half_model_equals_full_model(half):
    full = solve_static(coarse("mesh.half_model=false"))
    assert full["approach_mm"] == pytest.approx(half["approach_mm"], rel=1e-7)
    for key in ("length_mm", "width_mm", "area_mm2", "peak_pressure_MPa"):
        assert full["contact"][key] == pytest.approx(half["contact"][key], rel=1e-6)
    assert np.allclose(full["profile"]["pressure_MPa"], half["profile"]["pressure_MPa"], atol=1e-6)


def test_plane_strain_equals_wide_slab_with_u3_fixed():
    """Plane strain (one layer) is the same problem as a slab of 4 layers with u3 = 0."""
    sc = coarse("mesh.half_model=false", "mesh.plane_strain=true", "operation.load=3000.0")
    thin = solve_static(sc)
    disc = discretize(resolve(sc).geometry)
    s = disc.sector
    slab = sector_mesh(s.r, s.phi, np.linspace(-1, 1, 5), resolve(sc).tire, plane_strain=True)
    wide = solve_static(sc, discretize(resolve(sc).geometry, slab))
    assert wide["approach_mm"] == pytest.approx(thin["approach_mm"], rel=1e-7)
    assert wide["contact"]["peak_pressure_MPa"] == pytest.approx(thin["contact"]["peak_pressure_MPa"], rel=1e-6)


def hertz_scene(n_fine, n_radial):
    """Plane-strain cylinder (R = 100 mm) on a flat plate, contact half-width 4 mm ≪ depth 80 mm."""
    G, nu, R, H, a = 1.0, 0.3, 100.0, 10.0, 4.0
    K = 2 * (1 + nu) * G / (3 * (1 - 2 * nu))
    e_star = 2 * G / (1 - nu)  # E/(1 − ν²)
    P = a**2 * np.pi * e_star / (4 * R)  # load per unit width for half-width a
    sc = load_scene(
        overrides=[
            f"tire.outer_radius={R}",
            "tire.inner_radius=20.0",
            f"tire.tread_width={H}",
            f"tire.base_width={H}",
            f"rubber.bulk_modulus={K}",
            f"rubber.shear_modulus={G}",
            "drum.radius=inf",
            f"operation.load={P * H}",
            "mesh.plane_strain=true",
            "mesh.half_model=false",
            "mesh.fine_half_angle=0.08",
            f"mesh.n_fine={n_fine}",
            f"mesh.n_radial={n_radial}",
            "mesh.radial_ratio=60.0",
            "mesh.growth=1.2",
        ]
    )
    return sc, a, 2 * P / (np.pi * a)


def test_hertz_line_contact_converges():
    errors = []
    for n_fine, n_radial in [(25, 20), (100, 40)]:
        sc, a, p0 = hertz_scene(n_fine, n_radial)
        r = solve_static(sc)
        half_width = 0.5 * r["contact"]["length_mm"]
        peak = max(r["profile"]["pressure_MPa"])
        errors.append((abs(half_width / a - 1), abs(peak / p0 - 1)))
    (a_coarse, p_coarse), (a_fine, p_fine) = errors
    # the patch edge is located to about one node spacing: the half-width error falls with h
    assert a_fine < 0.01 and a_fine < 0.5 * a_coarse
    assert p_coarse < 0.01 and p_fine < 0.01


def test_penetration_falls_like_inverse_penalty_and_approach_converges():
    runs = {kn: solve_static(coarse(f"contact.normal_penalty={kn}")) for kn in (200.0, 2000.0, 20000.0)}
    # the central pressure converges, so the penetration p/kn falls like 1/kn (the peak at the
    # tread edge is a corner singularity that keeps growing with kn: not a measure here)
    penetration = {kn: max(r["profile"]["pressure_MPa"]) / kn for kn, r in runs.items()}
    assert penetration[200.0] / penetration[2000.0] == pytest.approx(10.0, rel=0.1)
    assert penetration[2000.0] / penetration[20000.0] == pytest.approx(10.0, rel=0.05)
    u0 = {kn: r["approach_mm"] for kn, r in runs.items()}
    assert abs(u0[2000.0] - u0[20000.0]) < 0.2 * abs(u0[200.0] - u0[2000.0])


@pytest.mark.skipif("cholmod" not in available_methods(), reason="cholespy not installed")
def test_direct_and_amg_give_the_same_displacement():
    d = solve_static(coarse('solver.linear="cholmod"'))
    a = solve_static(coarse('solver.linear="amg"', "solver.rtol=1e-11"))
    ud, ua = d.point_data["displacement"], a.point_data["displacement"]
    assert np.abs(ud - ua).max() < 1e-6 * np.abs(ud).max()
    assert a["solver"]["cg_iterations"] and not d["solver"]["cg_iterations"]


def test_stick_holds_contact_points_tangentially():
    free = solve_static(coarse())
    stick = solve_static(coarse('contact.static_tangential="stick"'))
    assert stick["load_N"] == pytest.approx(11500.0, rel=1e-6)
    # adhesion stiffens the tire: less approach for the same load
    assert stick["approach_mm"] < free["approach_mm"]

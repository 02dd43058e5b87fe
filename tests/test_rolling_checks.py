"""Rolling: the checks a mutation audit found missing (penalties, energy terms, periodic seam, F_R level).

Each test's reference is computed here, not taken from the code under test; the numbers in
the comments were measured on the branch tests-roll (2-core test machine), the mutations named
were applied to skroll/ by hand and each made its test fail.
"""

import numpy as np
import pytest
from conftest import COARSE_ROLLING

from skroll.model import resolve
from skroll.numerics.discretize import discretize
from skroll.numerics.rows import march
from skroll.rolling import solve_rolling
from skroll.scene import load_scene

# outlet 0.2 rad, just past the contact exit (≈ 0.075 rad): a large stored energy leaves the sector
SHORT = ["mesh.fine_half_angle=0.15", "mesh.phi_plus=0.2"]
VOIGT = np.array([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])  # A:B of [11, 22, 33, 23, 13, 12] components


def _rubber(scene):
    """What rows.march takes as its material argument."""
    return resolve(scene).rubber


def _scene(*overrides):
    return load_scene(overrides=COARSE_ROLLING + list(overrides))


def _solve(*overrides):
    scene = _scene(*overrides)
    return scene, solve_rolling(scene)


def _ddot(a, b):
    return np.einsum("c,c...,c...->...", VOIGT, a, b)


def _voigt(tensors):
    """(n, 3, 3) → (6, n) in the order [11, 22, 33, 23, 13, 12]."""
    t = tensors
    return np.stack([t[:, 0, 0], t[:, 1, 1], t[:, 2, 2], t[:, 1, 2], t[:, 0, 2], t[:, 0, 1]])


def _mirror(scene):
    return 2.0 if scene["mesh"]["half_model"] and not scene["mesh"]["plane_strain"] else 1.0


# --- 1. the tangential penalty -----------------------------------------------------------------


def test_slip_falls_as_the_tangential_penalty_grows():
    """Stiffer tangential adhesion (kt), kn fixed: less micro-slip in the patch, so less slip s.

    Measured s = 5.776, 5.693, 5.566 mm/rad at kt = 1000, 2000, 4000 MPa/mm (drops 1.4 % and
    2.2 %); with kt replaced by kn in the solve s would not move at all.  (s also moves with kn at
    fixed kt, the other way and by as much: 5.565, 5.693, 5.776 at kn = 1000, 2000, 4000, so
    no kn-invariance is asserted.)
    """
    slip = [
        _solve(f"contact.tangential_penalty={kt}")[1]["rolling"]["slip_mm_per_rad"] for kt in (1000.0, 2000.0, 4000.0)
    ]
    assert slip[0] > 1.005 * slip[1] > 1.005**2 * slip[2] > 0


# --- 2. the stored energy leaving through φ+ ---------------------------------------------------


def _energy_out_reference(scene, result):
    """E_out = mirror ∫_(last element layer) W dV / Δφ_last / (R0 + s), recomputed here.

    W = ½ K Θ² + G e:e + G* |e − e^v|² at the quadrature points, with ε from the result's
    displacement (the discretization's strain operator, B̄ included), e^v the element mean of
    the result's viscous strain (its variation inside an element is the ~1.3 % error of this
    reference); the last layer and its Δφ from the node coordinates.
    """
    disc = discretize(resolve(scene).geometry)
    ne, nq = disc.basis.dx.shape
    eps = disc.strain(result.point_data["displacement"].ravel()).reshape(6, ne, nq)
    theta = eps[:3].sum(0)
    e = eps - theta / 3.0 * np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])[:, None, None]
    ev = _voigt(result.cell_data["viscous_strain"].reshape(ne, 3, 3))[:, :, None]
    r = scene["rubber"]
    W = (
        0.5 * r["bulk_modulus"] * theta**2
        + r["shear_modulus"] * _ddot(e, e)
        + r["viscous_shear_modulus"] * _ddot(e - ev, e - ev)
    )
    mesh = result.sector.mesh
    centre = mesh.p[:, mesh.t].mean(1)
    phi_el = np.arctan2(centre[1], centre[0])
    last = phi_el > phi_el.max() - 1e-9
    phi_nodes = np.unique(np.round(np.arctan2(mesh.p[1], mesh.p[0]), 10))
    travel = scene["tire"]["outer_radius"] + result["rolling"]["slip_mm_per_rad"]
    return _mirror(scene) * float((W[last] * disc.basis.dx[last]).sum()) / (phi_nodes[-1] - phi_nodes[-2]) / travel


@pytest.fixture(scope="module")
def short():
    return _solve(*SHORT)


def test_energy_out_matches_the_energy_density_at_the_outlet(short):
    """Measured E_out/reference − 1 = −1.27 % (E_out 26.9 N, 14 % of F_R); without the bulk
    ½ K Θ² term E_out is 14.5 % low, without G* |e − e^v|² 36 % low."""
    scene, r = short
    reference = _energy_out_reference(scene, r)
    assert r["rolling"]["energy_out_N"] > 0.1 * r["rolling"]["rolling_resistance_N"]
    assert r["rolling"]["energy_out_N"] == pytest.approx(reference, rel=0.04)


def test_half_model_energy_terms_equal_the_full_model(short):
    """Same mesh per half: the mirrored half model gives the full model's energy terms.

    Measured agreement 3e-8 relative at most; without the half-model factor the half model's
    E_out is half the full one's."""
    _, half = short
    _, full = _solve(*SHORT, "mesh.half_model=false")
    for key in (
        "energy_out_N",
        "rolling_resistance_N",
        "rolling_resistance_stress_power_N",
        "rolling_resistance_drum_N",
    ):
        assert half["rolling"][key] == pytest.approx(full["rolling"][key], rel=1e-6)


# --- 3. the stress power ------------------------------------------------------------------------


def test_stress_power_equals_dissipation_plus_outflow():
    """∫ σ:∂ε/∂φ dV = [W]_out − [W]_in + ∫ S^v:∂e^v/∂φ dV, so F_stress = F_R + E_out.

    The volumetric part ∫ K Θ ∂Θ/∂φ dV is a total derivative: it carries only the ½ K Θ²
    leaving through φ+, which the short sector makes large.  At K = 20 MPa (h = 0.00625 rad)
    measured (F_stress − F_R − E_out)/(F_R + E_out) = +0.33 %; without K Θ ∂Θ/∂φ −3.3 %.
    (At the paper's K = 108 MPa the identity is off by +2.4..2.8 % at h = 0.0125..0.003 rad,
    not falling under φ refinement, n_radial 8 or full integration (1.9 %), while dropping
    the term moves it to −1.5..+0.6 %: there the test could not tell the two apart.)
    """
    _, r = _solve(*SHORT, "mesh.n_fine=48", "rubber.bulk_modulus=20.0")
    ro = r["rolling"]
    expected = ro["rolling_resistance_N"] + ro["energy_out_N"]
    assert ro["energy_out_N"] > 0.1 * ro["rolling_resistance_N"]
    assert ro["rolling_resistance_stress_power_N"] == pytest.approx(expected, rel=0.01)


# --- 4. the periodic seam of a closed ring ------------------------------------------------------


def test_periodic_march_across_a_nonuniform_seam():
    """Closed ring on a non-uniform φ grid over [−π, π), strain bump straddling ±π.

    The grid is fine toward +π and coarse after −π: seam step 2π − (φ_last − φ_0) = 0.0135 rad,
    first step φ_1 − φ_0 = 0.156 rad.  Reference: the open march (start=None) over 8 revolutions
    of the same periodic strain, its last revolution (the history forgets its start: revolutions
    6 and 8 agree to 1e-13).  Measured error of the periodic fixed point 1e-13 relative; with the
    seam step taken as φ_1 − φ_0 it is 5 %, as 2π 13 %.
    """
    rubber = _rubber(load_scene())
    n = 60
    u = np.arange(n) / n
    phi = -np.pi + 2.0 * np.pi * (1.0 - (1.0 - u) ** 1.5)
    assert phi[1] - phi[0] > 5 * (phi[0] + 2 * np.pi - phi[-1])
    centre = np.pi - 0.05
    distance = np.angle(np.exp(1j * (phi - centre)))  # periodic distance to the bump's centre
    bump = np.exp(-((distance / 0.1) ** 2))
    assert bump[0] > 0.5 and bump[-1] > 0.5  # the bump straddles the seam
    e = np.array([0.02, -0.01, -0.01, 0.0, 0.0, 0.015])[:, None, None] * bump[None, None, :]
    revolutions = 8
    long_phi = (phi[None, :] + 2.0 * np.pi * np.arange(revolutions)[:, None]).reshape(1, -1)
    reference = march(np.tile(e, (1, 1, revolutions)), long_phi, rubber)[0][:, :, -n:]
    ev_last = np.zeros((6, 1))
    for _ in range(100):
        ev = march(e, phi[None, :], rubber, start=(e[:, :, -1], ev_last))[0]
        change = np.abs(ev[:, :, -1] - ev_last).max()
        ev_last = np.array(ev[:, :, -1])
        if change < 1e-15:
            break
    assert change < 1e-15
    assert np.abs(ev - reference).max() < 1e-8 * np.abs(reference).max()


# --- 5. the level of F_R ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def paper_phi72():
    """The paper's scene on the coarse mesh with 3× the φ elements (h = 0.0083 rad)."""
    return _solve("mesh.n_fine=72")


def test_rolling_resistance_is_the_heat_power_over_the_drum_speed(paper_phi72):
    """F_R = P/V: the heat source field (ω f̃ S:S per element, W/m³) integrated over the tire and
    divided by the drum surface speed V; the route needs no R0 + s.  Measured equal to rounding; with
    F_R = P/R0 instead of P/(R0 + s) the two differ by s/R0 = 1.8 %."""
    scene, r = paper_phi72
    disc = discretize(resolve(scene).geometry)
    volume = disc.basis.dx.sum(1)  # mm³ per element
    heat = r.cell_data["heat_source_W_m3"] * 1e-6  # N·mm/(mm³·s)
    speed = scene["operation"]["speed_kmh"] * 1e6 / 3600.0  # mm/s
    power = _mirror(scene) * float(heat @ volume)  # N·mm/s
    assert r["rolling"]["rolling_resistance_N"] == pytest.approx(power / speed, rel=1e-6)


def test_drum_torque_pins_the_rolling_resistance_level(paper_phi72):
    """F_R + E_out = F_R,drum (the drum's from the contact shear, not from the dissipation).

    Measured (F_R + E_out − F_R,drum)/F_R = −0.05 % here (h = 0.0083 rad; −0.09 % at
    h = 0.00625, +1.3 % at 0.0125, +6.9 % at 0.025); with F_R = P/R0 it is +1.8 %, with the
    total strain marched −0.06 % (not caught here: see the next test)."""
    _, r = paper_phi72
    ro = r["rolling"]
    assert ro["rolling_resistance_N"] + ro["energy_out_N"] - ro["rolling_resistance_drum_N"] == pytest.approx(
        0.0, abs=0.005 * ro["rolling_resistance_N"]
    )


def test_viscous_strain_is_deviatoric(paper_phi72):
    """The flow marches the deviatoric strain, so tr e^v = 0 (measured 2e-17 absolute, e^v up to
    0.07).  Marching the total strain instead moves F_R by only +0.2 % at K = 108 MPa (+17 % at
    K = 10) and leaves the energy balance as it is (the solve stays consistent with it): the
    trace is what shows it."""
    _, r = paper_phi72
    ev = r.cell_data["viscous_strain"].reshape(-1, 3, 3)
    trace = np.trace(ev, axis1=1, axis2=2)
    assert np.abs(ev).max() > 1e-3
    assert np.abs(trace).max() < 1e-10 * np.abs(ev).max()

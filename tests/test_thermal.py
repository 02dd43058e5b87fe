"""Self-heating (docs/model.md §10): the section's conduction against closed forms, the transient,
the shift law, the revolution-averaged source and the coupled fixed point on a coarse rolling mesh."""

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import MESH_24, PAPER_RUBBER

from skroll import load_scene
from skroll.cli import main
from skroll.numerics import rows
from skroll.scene import SceneError
from skroll.thermal.conduction import Boundary, Conduction, annulus_section, log_shift, shift_factor
from skroll.thermal.heating import (
    Coupling,
    FrozenSource,
    HeatingNotConverged,
    mcadams_h,
    model_step,
    steady_heating,
    warm_up,
)

# the calibrated rubber of the paper figures (README, "Reproduce the paper")
CALIBRATED = ["rubber.epsilon0=0.0032", "rubber.viscous_shear_modulus=4.85"]
K, RHO_C = 0.25, 2.0e6  # W/(m K), J/(m3 K)
RI, R0, HEIGHT = 272.8, 312.8, 20.0  # mm
CALIBRATED_RUBBER = replace(PAPER_RUBBER, epsilon0=0.0032, viscous_shear_modulus=4.85)
# the hot result is solved at the last iterate's temperature, not the reported one: its flow factor
# differs from 1/a_T(T) by the last temperature change (0.025 K): measured 1.9e-4, checked to 2x
FLOW_FACTOR_RTOL = 4e-4


def annulus_exact(r, q, h, T_rim, T_air, k=K, Ri=RI * 1e-3, Ro=R0 * 1e-3):
    """T(r) = −q r²/(4k) + A ln r + B with T(Ri) = T_rim and −k T'(R0) = h (T(R0) − T_air)."""
    M = np.array([[np.log(Ri), 1.0], [k / Ro + h * np.log(Ro), h]])
    rhs = np.array([T_rim + q * Ri**2 / (4 * k), q * Ro / 2 + h * (T_air + q * Ro**2 / (4 * k))])
    A, B = np.linalg.solve(M, rhs)
    return -q * r**2 / (4 * k) + A * np.log(r) + B


def annulus_problem(n, h=60.0, T_rim=40.0, T_air=25.0):
    s = annulus_section(RI, R0, HEIGHT, n, 2)
    return s, Conduction(s, K, RHO_C, Boundary({"tread": (h, T_air)}, {"rim": T_rim}))


def test_annulus_with_uniform_source_matches_the_closed_form_at_second_order():
    q = 2e5
    errors = []
    for n in (4, 8, 16, 32):
        s, c = annulus_problem(n)
        T = c.steady(np.full(s.mesh.nelements, q))
        errors.append(np.abs(T - annulus_exact(s.mesh.p[0], q, 60.0, 40.0, 25.0)).max())
    orders = np.log2(np.array(errors[:-1]) / errors[1:])
    assert errors[-1] < 2e-3  # K, of a rise of about 50 K
    assert np.all(orders > 1.95), orders


def test_slab_with_convection_on_both_faces():
    """T(z) only (insulated rim and tread): −k T'' = q, −k ∂T/∂n = h_i (T − T_air) at z = 0 and z = L."""
    q, h1, h2, Ta, L = 1e5, 30.0, 90.0, 20.0, HEIGHT * 1e-3
    # T = −q z²/(2k) + a z + b:  k a = h1 (b − Ta),  k (q L/k − a) = h2 (T(L) − Ta)
    M = np.array([[K, -h1], [-K - h2 * L, -h2]])
    rhs = np.array([-h1 * Ta, -q * L + h2 * (-q * L**2 / (2 * K) - Ta)])
    a, b = np.linalg.solve(M, rhs)
    errors = []
    for n in (4, 8, 16):
        s = annulus_section(RI, R0, HEIGHT, 2, n)
        c = Conduction(s, K, RHO_C, Boundary({"symmetry": (h1, Ta), "side": (h2, Ta)}, {}))
        T = c.steady(np.full(s.mesh.nelements, q))
        z = s.mesh.p[1]
        errors.append(np.abs(T - (-q * z**2 / (2 * K) + a * z + b)).max())
    assert errors[-1] < 1e-9 * 1e3 or np.log2(errors[-2] / errors[-1]) > 1.95
    assert errors[-1] < 1e-2


def test_steady_heat_out_equals_the_source():
    q = 3e5
    s, c = annulus_problem(8)
    qc = np.full(s.mesh.nelements, q)
    out, source = c.heat_out(c.steady(qc), qc)
    ring = np.pi * ((R0 * 1e-3) ** 2 - (RI * 1e-3) ** 2) * HEIGHT * 1e-3
    assert source == pytest.approx(q * ring, rel=1e-12)
    assert sum(out.values()) == pytest.approx(source, rel=1e-10)
    assert out["rim"] > 0 and out["tread"] > 0


def test_transient_tends_to_steady_at_second_order_in_time():
    s, c = annulus_problem(6)
    qc = np.full(s.mesh.nelements, 2e5)
    T0 = np.full(s.section.basis.N if hasattr(s, "section") else s.basis.N, 25.0)
    steady = c.steady(qc)
    late = c.transient(T0, lambda T, t: qc, 2000.0, 150)  # 10 diffusion times L²ρc/k
    assert np.abs(late - steady).max() < 1e-6
    t_end = 2000.0

    def at(order, n):
        return c.transient(T0, lambda T, t: qc, t_end / n, n, order=order)

    ref = at(2, 512)
    for order in (1, 2):
        e = [np.abs(at(order, n) - ref).max() for n in (8, 16, 32)]
        observed = np.log2(e[1] / e[2])
        assert observed == pytest.approx(order, abs=0.25), (order, e)


def test_without_source_the_section_stays_at_ambient():
    s, c = annulus_problem(4, T_rim=25.0, T_air=25.0)
    T = c.transient(np.full(s.basis.N, 25.0), lambda T, t: np.zeros(s.mesh.nelements), 60.0, 20)
    assert np.abs(T - 25.0).max() < 1e-10


def test_shift_laws():
    assert shift_factor(25.0, "wlf", 25.0) == 1.0
    a = shift_factor(np.array([0.0, 25.0, 60.0, 100.0]), "wlf", 25.0)
    assert np.all(np.diff(a) < 0) and a[2] == pytest.approx(10 ** (-6.14 * 35 / 181.6))
    b = shift_factor(np.array([25.0, 80.0]), "arrhenius", 25.0, activation_energy=60.0)
    assert b[0] == 1.0 and b[1] == pytest.approx(np.exp(60e3 / 8.314462618 * (1 / 353.15 - 1 / 298.15)))
    assert shift_factor(300.0, "none", 25.0) == 1.0
    assert mcadams_h(16.67) == pytest.approx(7.2 * 16.67**0.78)
    assert mcadams_h(2.0) == pytest.approx(5.7 + 7.6)


def test_a_shift_law_that_overflows_names_its_field():
    with pytest.raises(SceneError, match="thermal.activation_energy"):
        log_shift(np.array([25.0, 150.0]), "arrhenius", 25.0, activation_energy=1e5)
    with pytest.raises(SceneError, match="thermal.wlf_c2"):
        log_shift(np.array([-130.0]), "wlf", 25.0, c2=146.6)
    with pytest.raises(SceneError, match="thermal.wlf_c1"):
        log_shift(np.array([200.0]), "wlf", 25.0, c1=1e4)


@pytest.mark.parametrize("field", ["conductivity", "heat_capacity", "h_tread", "h_side", "h_rim", "h_scale"])
def test_negative_thermal_constants_are_refused_naming_the_field(field):
    with pytest.raises(SceneError, match=f"thermal.{field} = -1.0: must be"):
        load_scene(overrides=[f"thermal.{field}=-1"])
    with pytest.raises(SceneError, match="thermal.conductivity"):
        Conduction(annulus_section(RI, R0, HEIGHT, 2, 2), -0.1, RHO_C, Boundary({}, {}))


@pytest.fixture(scope="module")
def isothermal():
    """The coupled steady state with a_T ≡ 1 on the coarse calibrated scene."""
    return steady_heating(load_scene(overrides=MESH_24 + CALIBRATED + ["thermal.shift_law=none"]))


def test_source_integral_and_heat_out_equal_the_dissipated_power(isothermal):
    t, res = isothermal.thermal, isothermal.result
    r = res["rolling"]
    speed = res["scene"]["operation"]["speed_kmh"] / 3.6  # m/s
    P = (r["rolling_resistance_N"] + r["energy_out_N"]) * speed
    # the power by the other route, the drum's work F_R,drum V: equal to the dissipation and the outflow
    # within the energy-balance residual of this mesh (measured 0.29 %, checked to 2x)
    assert t["power_W"] == pytest.approx(r["rolling_resistance_drum_N"] * speed, rel=0.006)
    assert t["source_integral_W"] == pytest.approx(P, rel=1e-6)
    assert t["heat_out_total_W"] == pytest.approx(P, rel=1e-6)
    assert t["heat_balance_error"] < 1e-6 and t["source_error"] < 1e-6
    # the sector's share, by an independent route: the heat-source cell field times the 3D element volumes
    disc = isothermal.coupling.disc
    volume = disc.basis.dx.sum(axis=1) * 1e-9  # m³
    sector = disc.mirror * float(res.cell_data["heat_source_W_m3"] @ volume)
    assert sector == pytest.approx(r["dissipated_power_W"], rel=1e-6)
    assert 0 < t["energy_out_W"] < 0.01 * P


def test_with_no_shift_the_hot_rolling_resistance_is_the_cold_one(isothermal):
    t = isothermal.thermal
    assert t["rolling_resistance_hot_N"] == pytest.approx(t["rolling_resistance_cold_N"], rel=1e-5)
    assert t["coupling_iterations"] == 2
    assert t["peak_temperature_C"] > t["mean_temperature_C"] > t["ambient_temperature_C"]


def test_a_very_large_film_coefficient_keeps_the_tire_at_ambient():
    """h → ∞: the surfaces at ambient (the Robin condition becomes T = T_air); with k → ∞ as well the
    whole section is at ambient, a_T = 1 everywhere and the hot F_R (WLF active) is the cold one."""
    films = ["thermal.convection=given", "thermal.h_tread=1e9", "thermal.h_side=1e9", "thermal.h_rim=1e9"]
    h = steady_heating(load_scene(overrides=MESH_24 + CALIBRATED + films + ["thermal.shift_law=none"]))
    c = h.coupling.conduction
    surface = np.unique(
        np.concatenate(
            [
                h.coupling.section.basis.get_dofs(h.coupling.section.boundaries[n]).all()
                for n in ("tread", "side", "rim")
            ]
        )
    )
    assert np.abs(h.T[surface] - 25.0).max() < 1e-3
    fixed = Conduction(c.section, 0.25, 2e6, Boundary({}, {n: 25.0 for n in ("tread", "side", "rim")}))
    assert np.abs(h.T - fixed.steady(h.q)).max() < 1e-3
    cold = steady_heating(load_scene(overrides=MESH_24 + CALIBRATED + films + ["thermal.conductivity=1e9"]))
    t = cold.thermal
    assert t["peak_temperature_C"] - 25.0 < 1e-3
    assert t["rolling_resistance_hot_N"] == pytest.approx(t["rolling_resistance_cold_N"], rel=1e-5)


@pytest.fixture(scope="module")
def coupled():
    return steady_heating(load_scene(overrides=MESH_24 + CALIBRATED))


def test_the_coupled_fixed_point_converges_and_hot_rubber_dissipates_less(coupled):
    t = coupled.thermal
    assert t["coupling_iterations"] <= 5
    # the inner solves may be inexact, the reported hot state is solved at the scene's rolling tolerance
    assert coupled.result["scene"]["rolling"]["tolerance"] == coupled.coupling.scene["rolling"]["tolerance"]
    assert t["history"][-1]["temperature_change_K"] < 0.1
    assert t["rolling_resistance_hot_N"] < t["rolling_resistance_cold_N"]
    assert t["heat_balance_error"] < 1e-6 and t["source_error"] < 1e-6
    # consistent: the hot result's flow factor is 1/a_T of the final temperature, the WLF law written
    # here (10^(c1 d/(c2 + d)), d = T − T_ref) at the point rows' probed temperatures
    c = coupled.coupling
    th = c.scene["thermal"]
    d = c.points(c.probe @ coupled.T) - th["reference_temperature"]
    expected = 10.0 ** (th["wlf_c1"] * d / (th["wlf_c2"] + d))
    assert np.all(expected > 1.0)  # the whole section warmer than T_ref: faster flow everywhere
    assert np.abs(coupled.result.flow_factor / expected - 1.0).max() < FLOW_FACTOR_RTOL


def test_warm_rubber_flows_faster_and_dissipates_less_per_cycle():
    """The direction of the shift: B/ω is multiplied by 1/a_T, and 1/a_T > 1 above T_ref (WLF written
    here: log10(1/a_T) = c1 (T − T_ref)/(c2 + T − T_ref)). For the paper's rubber (and the calibrated
    one) that faster flow means less loss per cycle: a material point under the cyclic shear
    e12 = γ_a/2 sin φ, marched three cycles (100 steps each), dissipates per cycle (∮ f̃ S^v:S^v dφ over the last)
    less at 40, 60 and 90 °C than at 25 °C. Both rubbers relax fast (a ≈ 2G* (B/ω) σ_v/ε0 > 1 per
    radian: examples/ex01_material_point.py), past the loss peak, where more flow is less loss;
    measured 3.9e-4 → 5.6e-5 MPa at γ_a = 0.01, 2.3e-3 → 2.9e-4 at 0.03 (paper), 1.4e-3 → 1.6e-4
    (calibrated, γ_a = 0.03). (At ε0 = 1, on the slow side of the peak, it would not hold.)
    Catches the flow factor taken as a_T instead of 1/a_T: hot rubber then flows slower and loses more.
    """
    coupling = Coupling.of(load_scene(overrides=MESH_24))
    th = coupling.scene["thermal"]
    T = np.array([25.0, 40.0, 60.0, 90.0])
    f = coupling.flow_factor_rows(T)
    d = T - th["reference_temperature"]
    assert f == pytest.approx(10.0 ** (th["wlf_c1"] * d / (th["wlf_c2"] + d)), rel=1e-12)
    assert f[0] == pytest.approx(1.0) and np.all(np.diff(f) > 0)
    n, cycles = 100, 3
    phi = np.linspace(0.0, 2.0 * np.pi * cycles, n * cycles + 1)[None, :]
    last = slice(-n - 1, None)
    for rubber, amplitudes in ((PAPER_RUBBER, (0.01, 0.03, 0.1)), (CALIBRATED_RUBBER, (0.03,))):
        for gamma in amplitudes:
            e = np.zeros((6, 1, phi.shape[1]))
            e[5, 0] = 0.5 * gamma * np.sin(phi[0])  # Voigt [11, 22, 33, 23, 13, 12]
            loss = []
            for factor in f:
                w = np.zeros(phi.shape)
                rows.march(e, phi, replace(rubber, b_over_omega=rubber.b_over_omega * factor), dissipation=w)
                loss.append(np.trapezoid(w[0, last], phi[0, last]))
            assert np.all(np.diff(loss) < 0), (rubber, gamma, loss)


def test_the_reported_temperature_is_a_fixed_point_of_a_fresh_rolling_solve(coupled):
    """Independently of the coupling's warm starts and inexact inner solves: a rolling solve from rest
    at the reported temperature, its source and its steady temperature give back T and F_R hot."""
    c = coupled.coupling
    fresh = c.solve(coupled.T)  # from rest, at the scene's rolling tolerance
    q, figures, _ = c.source(fresh)
    tolerance = c.scene["thermal"]["tolerance"]
    assert np.abs(c.conduction.steady(q) - coupled.T).max() < tolerance
    hot = coupled.thermal["rolling_resistance_hot_N"]
    assert fresh["rolling"]["rolling_resistance_N"] == pytest.approx(hot, rel=1e-3)


def test_the_frozen_source_model(coupled):
    """At the result's own flow factor the model is the result's heat; a point row's heat depends on
    its own flow factor only (what the model step's diagonal Jacobian assumes); hotter rubber, less heat."""
    c, result = coupled.coupling, coupled.result
    model = FrozenSource.of(c, result)
    f = result.flow_factor[c.disc.points.rows[:, 0]]
    W, w = model.row_power(f)
    assert W == pytest.approx(model.power, rel=1e-10)
    assert W.sum() == pytest.approx(coupled.thermal["power_W"], rel=1e-10)
    k = int(np.argmax(w))
    bumped = f.copy()
    bumped[k] *= 1.5
    _, w2 = model.row_power(bumped)
    others = np.arange(w.size) != k
    assert np.abs(w2[others] - w[others]).max() < 1e-12 * w.max() and w2[k] < w[k]


def test_without_a_shift_the_model_step_is_the_steady_temperature_of_the_source():
    scene = load_scene(overrides=MESH_24 + CALIBRATED + ["thermal.shift_law=none"])
    h = steady_heating(scene)
    c = h.coupling
    model = FrozenSource.of(c, h.cold)
    T_ambient = np.full(c.section.basis.N, c.ambient)
    T_next, iterations, _ = model_step(c, model, T_ambient)
    assert np.abs(T_next - c.conduction.steady(c.cells(model.power))).max() < 1e-9 and iterations <= 2


def test_a_coupling_that_does_not_settle_stops_with_a_clear_error():
    scene = load_scene(overrides=MESH_24 + CALIBRATED + ["thermal.max_iterations=2"])
    with pytest.raises(HeatingNotConverged, match="thermal.max_iterations = 2") as err:
        steady_heating(scene)
    assert len(err.value.history) == 2


@pytest.mark.slow
def test_cli_heat_steady_and_transient(tmp_path, capsys):
    base = [f"--set={o}" for o in MESH_24 + CALIBRATED]
    assert main(["heat", *base, "--set=thermal.shift_law=none", "--out", str(tmp_path / "s"), "--quiet"]) == 0
    data = json.loads((tmp_path / "s" / "results.json").read_text())
    assert data["thermal"]["coupling_iterations"] == 2 and (tmp_path / "s" / "thermal.vtu").is_file()
    assert main(["heat", *base, "--transient", "--minutes", "2", "--out", str(tmp_path / "t"), "--quiet"]) == 0
    rows = (tmp_path / "t" / "warmup.csv").read_text().splitlines()
    assert rows[0].startswith("time_s,peak_temperature_C") and len(rows) == 1 + 1 + 4
    assert main(["heat", *base, "--set=thermal.conductivity=-1", "--out", str(tmp_path / "b")]) == 2
    assert "thermal.conductivity" in capsys.readouterr().err


def test_warm_up_rises_monotonically_towards_the_steady_state(coupled):
    scene = load_scene(overrides=MESH_24 + CALIBRATED + ["thermal.shift_law=none", "thermal.time_step=600"])
    h = warm_up(scene, 600.0, cold=None)
    peaks = [row[1] for row in h.curve]
    assert np.all(np.diff(peaks) > 0)
    steady = steady_heating(scene, cold=h.cold)
    assert h.thermal["peak_temperature_C"] == pytest.approx(steady.thermal["peak_temperature_C"], abs=0.05)


@pytest.mark.slow
def test_the_hot_state_at_70_kmh_converges_on_the_default_mesh():
    """The paper figures' hottest fast point (11.5 kN, 70 km/h, peak ~99 degC): its stiff hot flow
    needs a march that is the same function of u at every call. A Newton start taken from the last
    march (tried: docs/numerics.md#cost-of-a-march) left noise of 1e-4 there, and the hot solve
    stalled for 80 iterations."""
    scene = load_scene(
        overrides=[
            "rubber.epsilon0=0.003221740075",
            "rubber.viscous_shear_modulus=4.849771667",
            "operation.load=11500",
            "operation.speed_kmh=70",
        ]
    )
    h = steady_heating(scene)
    assert h.result["converged"]
    assert h.thermal["peak_temperature_C"] > 90.0
    assert h.thermal["rolling_resistance_hot_N"] < 0.5 * h.thermal["rolling_resistance_cold_N"]

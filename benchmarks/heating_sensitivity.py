"""Self-heating's closing figures (docs/model.md §10.5): the hot state at 6, 8.5 and 11.5 kN, the
conduction's closed-form errors and observed orders, the energy figures, and what the hot state
depends on (h, k, the shift constants).

    python benchmarks/heating_sensitivity.py [--coarse] [--write]

Calibrated rubber of the paper figures (ε0 = 0.0032, G* = 4.85 MPa), 60 km/h, default [thermal],
default mesh (``--coarse``: 24×4×3).  The closed-form studies are the tests' own (tests/test_thermal.py).
Writes ``benchmarks/results/heating_sensitivity.md`` with ``--write``.
"""

import argparse
import logging
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tests"))

from test_thermal import HEIGHT, R0, RI, annulus_exact, annulus_problem  # noqa: E402

from skroll import load_scene  # noqa: E402
from skroll.model import resolve  # noqa: E402
from skroll.numerics.discretize import discretize  # noqa: E402
from skroll.thermal.conduction import Boundary, Conduction, annulus_section  # noqa: E402
from skroll.thermal.heating import steady_heating  # noqa: E402

log = logging.getLogger("heating_sensitivity")
CALIBRATED = ["rubber.epsilon0=0.0032", "rubber.viscous_shear_modulus=4.85"]
COARSE = ["mesh.n_fine=24", "mesh.n_radial=4", "mesh.n_axial=3"]
LOADS = [6000.0, 8500.0, 11500.0]
#: (label, overrides) at 11.5 kN: each constant by a factor each way, the rim and the shift law
VARIANTS = [
    ("h × 0.5", ["thermal.h_scale=0.5"]),
    ("h × 2", ["thermal.h_scale=2"]),
    ("h_rim × 0.5 (12.5 W/(m² K))", ["thermal.h_rim=12.5"]),
    ("h_rim × 2 (50 W/(m² K))", ["thermal.h_rim=50"]),
    ("rim fixed at 25 °C", ["thermal.rim=fixed"]),
    ("k × 0.8 (0.2 W/(m K))", ["thermal.conductivity=0.2"]),
    ("k × 1.2 (0.3 W/(m K))", ["thermal.conductivity=0.3"]),
    ("C1 × 0.5 (3.07)", ["thermal.wlf_c1=3.07"]),
    ("C1 × 1.5 (9.21)", ["thermal.wlf_c1=9.21"]),
    ("C2 × 0.5 (73.3 K)", ["thermal.wlf_c2=73.3"]),
    ("C2 × 2 (293.2 K)", ["thermal.wlf_c2=293.2"]),
    ("Arrhenius, E_a = 60 kJ/mol", ["thermal.shift_law=arrhenius"]),
    ("Arrhenius, E_a = 30 kJ/mol", ["thermal.shift_law=arrhenius", "thermal.activation_energy=30"]),
    ("no shift (a_T = 1)", ["thermal.shift_law=none"]),
]


def orders(errors):
    return [float(np.log2(a / b)) for a, b in zip(errors[:-1], errors[1:])]


def closed_forms():
    """(table lines) of the conduction's errors against the closed forms, as the tests compute them."""
    q = 2e5
    annulus = []
    for n in (4, 8, 16, 32):
        s, c = annulus_problem(n)
        annulus.append(
            float(
                np.abs(c.steady(np.full(s.mesh.nelements, q)) - annulus_exact(s.mesh.p[0], q, 60.0, 40.0, 25.0)).max()
            )
        )
    # the slab: convection on both faces, T(z) only
    qs, h1, h2, Ta, L, k = 1e5, 30.0, 90.0, 20.0, HEIGHT * 1e-3, 0.25
    a, b = np.linalg.solve(
        np.array([[k, -h1], [-k - h2 * L, -h2]]), np.array([-h1 * Ta, -qs * L + h2 * (-qs * L**2 / (2 * k) - Ta)])
    )
    slab = []
    for n in (4, 8, 16):
        s = annulus_section(RI, R0, HEIGHT, 2, n)
        c = Conduction(s, k, 2e6, Boundary({"symmetry": (h1, Ta), "side": (h2, Ta)}, {}))
        z = s.mesh.p[1]
        slab.append(float(np.abs(c.steady(np.full(s.mesh.nelements, qs)) - (-qs * z**2 / (2 * k) + a * z + b)).max()))
    # the transient: BDF1 / BDF2 against a fine BDF2 reference over 2000 s
    s, c = annulus_problem(6)
    qc = np.full(s.mesh.nelements, 2e5)
    T0 = np.full(s.basis.N, 25.0)

    def at(order, n):
        return c.transient(T0, lambda T, t: qc, 2000.0 / n, n, order=order)

    ref = at(2, 512)
    transient = {order: [float(np.abs(at(order, n) - ref).max()) for n in (8, 16, 32)] for order in (1, 2)}
    late = float(np.abs(c.transient(T0, lambda T, t: qc, 2000.0, 150) - c.steady(qc)).max())
    fmt = ", ".join
    return [
        "| study | max error (K) under refinement | observed orders |",
        "|---|---|---|",
        f"| annulus, uniform source, rim 40 °C, tread h = 60 (n_r = 4, 8, 16, 32) | "
        f"{fmt(f'{e:.2e}' for e in annulus)} | {fmt(f'{o:.2f}' for o in orders(annulus))} |",
        f"| slab, convection 30 / 90 W/(m² K) on both faces (n_z = 4, 8, 16) | "
        f"{fmt(f'{e:.1e}' for e in slab)} | none: round-off (1D linear elements are exact at the nodes) |",
        f"| transient, backward Euler (8, 16, 32 steps over 2000 s) | {fmt(f'{e:.2e}' for e in transient[1])} "
        f"| {fmt(f'{o:.2f}' for o in orders(transient[1]))} |",
        f"| transient, BDF2 (8, 16, 32 steps) | {fmt(f'{e:.2e}' for e in transient[2])} "
        f"| {fmt(f'{o:.2f}' for o in orders(transient[2]))} |",
        f"| transient after 10 diffusion times against the steady solution | {late:.1e} | |",
    ]


def hot(overrides, disc):
    t = time.perf_counter()
    h = steady_heating(load_scene(overrides=overrides), disc=disc)
    th = h.thermal
    log.info(
        "%s: peak %.1f degC, F_R hot %.2f N",
        " ".join(overrides[-2:]),
        th["peak_temperature_C"],
        th["rolling_resistance_hot_N"],
    )
    return th, time.perf_counter() - t


def load_table(base, disc):
    """(table lines, {load: hot state}) of the hot state at each of LOADS."""
    lines = [
        "| F1 (N) | F_R cold (N) | F_R hot (N) | peak T (°C) at (r, x3) mm | mean T (°C) | P hot (W) "
        "| ∫q̄ dV / P − 1 | heat out / P − 1 | heat out tread / side / rim (W) | coupling iterations | time (s) |",
        "|---:|---:|---:|---|---:|---:|---:|---:|---|---:|---:|",
    ]
    states = {}
    for load in LOADS:
        th, seconds = hot(base + [f"operation.load={load}"], disc)
        states[load] = th
        out = th["heat_out_W"]
        P = th["power_W"]
        lines.append(
            f"| {load:.0f} | {th['rolling_resistance_cold_N']:.1f} | {th['rolling_resistance_hot_N']:.2f} "
            f"| {th['peak_temperature_C']:.1f} at ({th['peak_r_mm']:.1f}, {th['peak_x3_mm']:.1f}) "
            f"| {th['mean_temperature_C']:.1f} | {P:.1f} | {th['source_integral_W'] / P - 1:.1e} "
            f"| {th['heat_out_total_W'] / P - 1:.1e} | {out['tread']:.0f} / {out['side']:.0f} / {out['rim']:.0f} "
            f"| {th['coupling_iterations']} | {seconds:.1f} |"
        )
    return lines, states


def sensitivity_table(base, disc, ref):
    """Table lines of the hot state at the largest load under each of VARIANTS, against ref."""
    lines = [
        "| change | peak T (°C) | Δ peak (K) | mean T (°C) | F_R hot (N) | Δ F_R hot | coupling iterations |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for label, extra in VARIANTS:
        th, _ = hot(base + [f"operation.load={LOADS[-1]}"] + extra, disc)
        lines.append(
            f"| {label} | {th['peak_temperature_C']:.1f} | {th['peak_temperature_C'] - ref['peak_temperature_C']:+.1f} "
            f"| {th['mean_temperature_C']:.1f} | {th['rolling_resistance_hot_N']:.2f} "
            f"| {100 * (th['rolling_resistance_hot_N'] / ref['rolling_resistance_hot_N'] - 1):+.0f} % "
            f"| {th['coupling_iterations']} |"
        )
    return lines


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--coarse", action="store_true", help="the 24×4×3 mesh")
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    log.setLevel(logging.INFO)
    base = CALIBRATED + (COARSE if args.coarse else [])
    command = "python benchmarks/heating_sensitivity.py" + (" --coarse" if args.coarse else "") + " --write"
    disc = discretize(resolve(load_scene(overrides=base)).geometry)
    loads, states = load_table(base, disc)
    ref = states[LOADS[-1]]
    lines = [
        "# Self-heating: the hot state, its accuracy and what it depends on",
        "",
        f"`{command}`: calibrated rubber (ε0 = 0.0032, G* = 4.85 MPa), 60 km/h, default `[thermal]` "
        f"(McAdams h = 64.6 W/(m² K), h_rim = 25 W/(m² K), k = 0.25 W/(m K), WLF C1 = 6.14, C2 = 146.6 K "
        f"about 25 °C), mesh {'24×4×3' if args.coarse else '48×8×6'} (half model); 2 cores shared with other jobs.",
        "",
        "## The hot state against the load",
        "",
        *loads,
        "",
        "## Closed forms (the tests' convergence studies)",
        "",
        *closed_forms(),
        "",
        f"## Sensitivity at {LOADS[-1]:.0f} N (reference: peak {ref['peak_temperature_C']:.1f} °C, "
        f"F_R hot {ref['rolling_resistance_hot_N']:.2f} N)",
        "",
        *sensitivity_table(base, disc, ref),
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write:
        (REPO / "benchmarks" / "results" / "heating_sensitivity.md").write_text(text)


if __name__ == "__main__":
    main()

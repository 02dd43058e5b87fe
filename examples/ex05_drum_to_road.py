r"""From the test drum to the road: rolling resistance against load and drum radius.

Rolling resistance of tires is measured on a chassis dynamometer: the tire
rolls on a drum of radius Rd, not on a flat road.  On a convex drum the
contact is shorter and the rubber is compressed harder for the same load, so
it dissipates more: the drum over-estimates the road value.  Standards
correct the measurement with a factor; the classical one (Clark, for
pneumatic tires) treats the tire–drum pair as two cylinders in contact,

.. math::

    \frac{F_{R\infty}}{F_R} \approx \sqrt{\frac{R_d}{R_d + R_0}},

where :math:`F_{R\infty}` is the resistance on the flat road (Rd = ∞) and
:math:`F_R` the one on the drum, at the same load.  Belkin & Semenov computed
this ratio for their solid tire and found about 0.75 for Rd = 1000 mm,
against Clark's 0.87: the solid tire is more sensitive to the drum's
curvature than the formula suggests.  The paper states no ε0; this example
uses skroll's default ε0 = 0.01 with the paper's G* = 3.2 MPa.  The ratio
hardly depends on that choice: on the default mesh it is 0.815 with it, 0.816
with the calibrated pair (fitted to the measured band 0.017–0.019), and
0.813–0.816 for G* = 3.2, 4 and 5 MPa each with the ε0 fitted to the paper's
*computed* band 0.015–0.018 — pairs that fit the computed band (G* = 4 and 5;
G* = 3.2 misses it at the light loads), not the measured one: G* = 5 lies
below the measured band at every load (``python benchmarks/ratio_study.py``,
benchmarks/results/ratio_study.md, at commit c346b27;
benchmarks/results/calibration_parameters.md).

What the example computes, with the paper's tire and rubber (example 4) on
the coarse 3D mesh:

* F_R against the load F1 (5 to 16 kN) on the 1000 mm drum and on
  the road: the paper reports F_R against F1 close to a straight line with
  F_R/F1 = 0.015–0.018 computed (0.017–0.019 measured).  A log–log slope
  is reported: on a Hertz-like contact the dissipation grows faster than
  the load (the contact grows with the load too), so the coefficient F_R/F1
  rises with the load.
* The correction F_R∞/F_R at 11.5 kN for Rd = 400 to 3000 mm, against
  Clark's formula.

On the coarse mesh: F_R ∝ F1^1.45 on the drum (1.43 on the road), F_R/F1
rising from 0.011 to 0.019 over 5–16 kN on the drum; F_R∞/F_R = 0.815 at
Rd = 1000 mm (the paper: 0.75; Clark: 0.873), nearly independent of the load
(0.81–0.83), and below Clark's factor at every drum radius.

Numerics.  Each point is one free-rolling solve (``solve_rolling``, load and
zero axle torque met exactly, about 1 s on the coarse mesh).  F_R is the
dissipation-based rolling resistance :math:`\int S^v:\dot e^v dV / V`; the
drum drag :math:`M_d/R_d` and the energy balance error are printed beside
it as the accuracy check of each solve.  The fine zone of the mesh,
±0.15 rad, covers the longest contact of the study (the road at 16 kN,
≈ ±0.11 rad).

Full run and ``--fast``: the numbers above are the full run's (5 loads, 5 drum radii). ``--fast``
solves 2 loads, 7 and 16 kN, and no other drum radius: its exponent comes from those 2 points, and
its reference load is the second, 16 kN, so the F_R∞/F_R it prints is at 16 kN on the 1000 mm drum,
not at 11.5 kN. It prints k = 1.39 on the drum and 1.37 on the road (from 7 and 16 kN) and F_R∞/F_R
= 0.813 at 16 kN. The tests (tests/test_examples.py) run ``--fast``; on the shared 2-core machine
``PYTHONPATH=. python examples/ex05_drum_to_road.py --fast`` took 3.4 s (measured once, 2026-12-22).
"""

import numpy as np

from skroll.numerics.linsolve import available_methods
from skroll.rolling import solve_rolling
from skroll.scene import load_scene

# The meshes of the examples are small (a few thousand dofs): there CHOLMOD's setup is
# the cheapest; solver.linear = "auto" prefers PARDISO, which wins on large 3D meshes.
SOLVER = 'solver.linear="cholmod"' if "cholmod" in available_methods() else 'solver.linear="auto"'
COARSE = [SOLVER, "mesh.n_fine=24", "mesh.n_radial=4", "mesh.n_axial=3", "mesh.fine_half_angle=0.15"]
R0 = load_scene()["tire"]["outer_radius"]


def rolling_resistance(drum_radius, load):
    """(F_R, drum drag, energy balance error, contact length) for one free-rolling solve."""
    r = solve_rolling(load_scene(overrides=COARSE + [f"drum.radius={drum_radius}", f"operation.load={load}"]))
    ro = r["rolling"]
    return {
        "drum_radius_mm": float(drum_radius),
        "load_N": load,
        "F_R_N": ro["rolling_resistance_N"],
        "drum_drag_N": ro["rolling_resistance_drum_N"],
        "energy_balance_error": float(ro["energy_balance_error"]),
        "coefficient": ro["coefficient"],
        "length_mm": r["contact"]["length_mm"],
    }


def clark(drum_radius, outer_radius=R0):
    """Clark's drum-to-road factor sqrt(Rd/(Rd + R0))."""
    return np.sqrt(drum_radius / (drum_radius + outer_radius))


#: the first line --fast prints
FAST_NOTE = (
    "--fast: loads 7 and 16 kN only, no other drum radius; the exponent is from 2 points and the "
    "correction is at 16 kN, not 11.5 kN: these differ from the docstring's numbers, which are the full "
    "run's."
)


def main(fast=False):
    """F_R against load on drum and road, and F_R∞/F_R against Rd; returns the key numbers as a dict."""
    loads = [7000.0, 16000.0] if fast else [5000.0, 8000.0, 11500.0, 14000.0, 16000.0]
    radii = [] if fast else [400.0, 700.0, 2000.0, 3000.0]
    drum = [rolling_resistance(1000.0, F) for F in loads]
    road = [rolling_resistance(np.inf, F) for F in loads]
    ratio_vs_load = [r["F_R_N"] / d["F_R_N"] for r, d in zip(road, drum)]
    exponent = {
        name: float(np.polyfit(np.log(loads), np.log([c["F_R_N"] for c in cases]), 1)[0])
        for name, cases in (("drum", drum), ("road", road))
    }

    # the correction against the drum radius at the reference load (the middle load)
    F_ref = loads[len(loads) // 2]
    road_ref = road[len(loads) // 2]["F_R_N"]
    on_radius = {1000.0: drum[len(loads) // 2]}
    on_radius.update({Rd: rolling_resistance(Rd, F_ref) for Rd in radii})
    correction = [
        {
            "drum_radius_mm": Rd,
            "F_R_N": c["F_R_N"],
            "ratio": road_ref / c["F_R_N"],
            "clark": float(clark(Rd)),
            "energy_balance_error": c["energy_balance_error"],
        }
        for Rd, c in sorted(on_radius.items())
    ]

    out = {
        "loads_N": loads,
        "drum_1000": drum,
        "road": road,
        "road_over_drum_by_load": ratio_vs_load,
        "load_exponent": exponent,
        "reference_load_N": F_ref,
        "correction": correction,
        "ratio_at_1000": road_ref / on_radius[1000.0]["F_R_N"],
        "clark_at_1000": float(clark(1000.0)),
    }
    if fast:
        print(FAST_NOTE)
    print("paper's tire on the coarse 3D mesh, 60 km/h")
    for name, cases in (("drum 1000 mm", drum), ("flat road", road)):
        for c in cases:
            print(
                f"  {name:12s} F1 = {c['load_N']:7.0f} N: F_R = {c['F_R_N']:7.2f} N "
                f"(F_R/F1 = {c['coefficient']:.4f}), drum drag {c['drum_drag_N']:7.2f} N, "
                f"energy balance error {100 * c['energy_balance_error']:4.2f} %, "
                f"contact length {c['length_mm']:5.1f} mm"
            )
    print(f"  F_R ~ F1^k: k = {exponent['drum']:.3f} on the drum, {exponent['road']:.3f} on the road")
    print("  road/drum at each load:", ", ".join(f"{q:.3f}" for q in ratio_vs_load))
    print(f"correction F_R_inf/F_R at F1 = {F_ref:.0f} N:")
    for c in correction:
        print(
            f"  Rd = {c['drum_radius_mm']:6.0f} mm: F_R = {c['F_R_N']:7.2f} N, ratio {c['ratio']:.3f}, "
            f"Clark {c['clark']:.3f}"
        )
    return out


if __name__ == "__main__":
    import argparse
    from pathlib import Path

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fast", action="store_true", help="the fast mode of the tests (coarser, fewer points)")
    args = parser.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = main(fast=args.fast)
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.6))
    loads = np.array(out["loads_N"]) / 1e3
    for key, label, style in (("drum_1000", "drum, $R_d$ = 1000 mm", "o-"), ("road", "flat road", "s-")):
        ax[0].plot(loads, [c["F_R_N"] for c in out[key]], style, label=label)
    for k in (0.015, 0.018):
        ax[0].plot(loads, k * loads * 1e3, ":", color="0.5", lw=0.8)
        ax[0].annotate(f"$F_R/F_1$ = {k}", (loads[-1], k * loads[-1] * 1e3), fontsize=8, ha="right", va="bottom")
    ax[0].set(xlabel="load $F_1$ (kN)", ylabel="rolling resistance $F_R$ (N)", title="rolling resistance against load")
    ax[0].legend()
    Rd = np.array([c["drum_radius_mm"] for c in out["correction"]])
    ax[1].semilogx(Rd, [c["ratio"] for c in out["correction"]], "o-", label=r"skroll, $F_{R\infty}/F_R$")
    r = np.logspace(2.3, 3.7, 100)
    ax[1].semilogx(r, clark(r), "k--", label=r"Clark, $\sqrt{R_d/(R_d + R_0)}$")
    ax[1].semilogx([1000.0], [0.75], "r*", ms=12, label="Belkin & Semenov (2016)")
    ticks = [200, 400, 700, 1000, 2000, 3000, 5000]
    ax[1].set_xticks(ticks, [str(t) for t in ticks])
    ax[1].minorticks_off()
    ax[1].set(
        ylim=(0.5, 1.0),
        xlabel="drum radius $R_d$ (mm)",
        ylabel="road / drum",
        title=f"drum-to-road correction, $F_1$ = {out['reference_load_N'] / 1e3:g} kN",
    )
    ax[1].legend()
    fig.tight_layout()
    fig.savefig(Path(__file__).with_suffix(".png"), dpi=120)

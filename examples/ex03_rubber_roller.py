r"""A rubber-covered roller rolling on a drum: the classic 2D steady rolling problem.

A rigid hub of radius Ri = 80 mm carries a bonded rubber layer 20 mm thick
(R0 = 100 mm, 100 mm wide) with the paper's rubber (docs/model.md §1); it is
pressed by 500 N on a rigid drum of radius 300 mm and rolls freely on it.  The
roller is long, so the problem is plane strain (``mesh.plane_strain = true``,
one element layer, forces for the whole width).  This is the problem studied
from Kalker's rolling-contact theory onward, and the one that explains why a
rolling viscoelastic body needs a torque (here: a drag on the drum) to keep
rolling.

Steady rolling.  In a frame fixed to the axle every field is stationary; the
rubber flows through it at angular speed ω, so the material rate of the
viscous strain is :math:`\omega\, \partial e^v/\partial\varphi` and the flow
law becomes an ODE along each circumferential row of material points,
integrated upwind from the sector inlet φ− to the outlet φ+ (docs/model.md §4).
The solver (``skroll.rolling.solve_rolling``) iterates displacement → viscous
strain → displacement, meeting the load :math:`F_1` and the free-rolling
condition (zero axle torque) exactly at each iteration, with full adhesion
(penalty) in the contact and the slip s = ωd Rd/ω − R0 as an unknown.

What the example shows.

* Static against rolling pressure.  The immovable roller, long held, is
  relaxed (shear modulus G); pressed on the same drum frictionlessly it has
  a symmetric, nearly Hertzian pressure.  Rolling, a material point crosses
  the contact in a fraction of the relaxation time, so the rubber responds
  nearly with its instantaneous modulus G + G*: the contact is shorter and
  the peak higher (compare with the instantaneous static footprint).  The
  relaxation that does happen during the crossing makes the material at the
  inlet (being compressed, stress rising) stiffer than at the outlet (being
  released): the pressure peak moves toward the inlet (negative x2 here), and
  the pressure centroid ahead of the axle is what produces the resisting
  moment.  The adhesion shear stress changes sign across the patch.
* Rolling resistance against the relaxation rate.  With B/ω → 0 the viscous
  branch never flows (elastic with G + G*); with B/ω → ∞ it is always relaxed
  (elastic with G): in both limits nothing is dissipated and
  :math:`F_R = \int S^v : \dot e^v\, dV / V_\text{drum} \to 0`.  In between,
  F_R has a maximum, where the relaxation takes about as long as the
  crossing of the deformed zone.  The two flanks have the exponents of the
  flow law with m = n = 1: on the slow side :math:`S^v \approx 2G^* e` and
  the dissipation :math:`\tilde f S^v:S^v \propto B/\omega`, exponent +1;
  on the fast side the viscous branch follows the strain quasi-statically,
  :math:`\tilde f S^v \approx \partial e/\partial\varphi` with
  :math:`\tilde f \propto (B/\omega)\,\sigma_v/\varepsilon_0`, so
  :math:`|S^v| \propto (B/\omega)^{-1/2}` and so is the dissipation,
  exponent −1/2 (a linear Maxwell element, m = 0, would give −1).

Numerics.  A fine zone of ±0.1 rad around the contact (a contact length of
about 8 mm is 0.08 rad), radial layers thinning toward the tread, and the
default implicit row integrator.  The sweep uses a coarser mesh (a solve
takes under a second); the energy balance
:math:`|F_R + E_\text{out} - F_{R,\text{drum}}|/F_R` (dissipation plus the
stored energy leaving the sector, against the drum's drag) is reported as the
error indicator.  At the extreme ends of the sweep it grows, because F_R
itself becomes small beside the discretisation error of the drum drag.

Full run and ``--fast``: the full run solves the footprints and the rolling case on the fine mesh
(80 × 12) and sweeps 17 values of B/ω (on the coarse mesh, 40 × 8); ``--fast`` solves everything on
the coarse mesh and sweeps 4 values of B/ω, so its lengths, peaks and flank exponents (from the end
pairs of 4 points) differ from the full run's. It prints flank exponents +0.96 (slow) and −0.49
(fast) from the end pairs of its 4 points. The tests (tests/test_examples.py) run ``--fast``; on the
shared 2-core machine ``PYTHONPATH=. python examples/ex03_rubber_roller.py --fast`` took 5.0 s
(measured once, 2026-12-22).
"""

import numpy as np

from skroll.numerics.linsolve import available_methods
from skroll.rolling import solve_rolling
from skroll.scene import load_scene
from skroll.static import solve_static

# The meshes of the examples are small (a few thousand dofs): there CHOLMOD's setup is
# the cheapest; solver.linear = "auto" prefers PARDISO, which wins on large 3D meshes.
SOLVER = 'solver.linear="cholmod"' if "cholmod" in available_methods() else 'solver.linear="auto"'
ROLLER = [
    SOLVER,
    "mesh.plane_strain=true",
    "mesh.half_model=false",
    "tire.outer_radius=100.0",
    "tire.inner_radius=80.0",
    "tire.tread_width=100.0",
    "tire.base_width=100.0",
    "drum.radius=300.0",
    "operation.load=500.0",
    "mesh.fine_half_angle=0.1",
]
FINE = ["mesh.n_fine=80", "mesh.n_radial=12", "mesh.growth=1.2", "mesh.radial_ratio=4.0"]
COARSE = ["mesh.n_fine=40", "mesh.n_radial=8", "mesh.growth=1.25", "mesh.radial_ratio=3.0"]


def centroid(result):
    """Pressure centroid of the central profile, x2 (mm); the inlet is at negative x2."""
    x, p = np.array(result["profile"]["x2_mm"]), np.array(result["profile"]["pressure_MPa"])
    return float((x * p).sum() / p.sum())


#: the first line --fast prints
FAST_NOTE = (
    "--fast: coarse mesh (40 x 8) for the footprints too, 4 values of B/omega (not 17): lengths, peaks "
    "and flank exponents below differ from the full run's."
)


def main(fast=False):
    """Static vs rolling footprint and F_R against B/ω; returns the key numbers as a dict."""
    mesh = COARSE if fast else FINE
    relaxed = solve_static(load_scene(overrides=ROLLER + mesh))
    instantaneous = solve_static(load_scene(overrides=ROLLER + mesh + ['static.modulus="instantaneous"']))
    rolling = solve_rolling(load_scene(overrides=ROLLER + mesh))

    b_over_omega = [1e-4, 1e-1, 1e1, 1e4] if fast else list(np.logspace(-4, 4, 17))
    sweep = [
        solve_rolling(load_scene(overrides=ROLLER + COARSE + [f"rubber.b_over_omega={b}"]))["rolling"]
        for b in b_over_omega
    ]
    F_R = np.array([s["rolling_resistance_N"] for s in sweep])
    k = int(np.argmax(F_R))
    slopes = (
        np.log(F_R[1] / F_R[0]) / np.log(b_over_omega[1] / b_over_omega[0]),
        np.log(F_R[-1] / F_R[-2]) / np.log(b_over_omega[-1] / b_over_omega[-2]),
    )

    ro = rolling["rolling"]
    out = {
        "static": {
            "length_mm": relaxed["contact"]["length_mm"],
            "peak_MPa": relaxed["contact"]["peak_pressure_MPa"],
            "centroid_mm": centroid(relaxed),
            "profile": relaxed["profile"],
        },
        "static_instantaneous": {
            "length_mm": instantaneous["contact"]["length_mm"],
            "peak_MPa": instantaneous["contact"]["peak_pressure_MPa"],
            "profile": instantaneous["profile"],
        },
        "rolling": {
            "length_mm": rolling["contact"]["length_mm"],
            "peak_MPa": rolling["contact"]["peak_pressure_MPa"],
            "peak_x2_mm": rolling["contact"]["peak_pressure_x2_mm"],
            "centroid_mm": centroid(rolling),
            "entry_x2_mm": rolling["contact"]["entry_x2_mm"],
            "exit_x2_mm": rolling["contact"]["exit_x2_mm"],
            "rolling_resistance_N": ro["rolling_resistance_N"],
            "rolling_resistance_drum_N": ro["rolling_resistance_drum_N"],
            "energy_balance_error": float(ro["energy_balance_error"]),
            "coefficient": ro["coefficient"],
            "slip_mm_per_rad": ro["slip_mm_per_rad"],
            "iterations": rolling["solver"]["iterations"],
            "profile": rolling["profile"],
        },
        "b_over_omega": b_over_omega,
        "rolling_resistance_N": F_R.tolist(),
        "energy_balance_error": [float(s["energy_balance_error"]) for s in sweep],
        "b_over_omega_of_max": b_over_omega[k],
        "max_inside": 0 < k < len(F_R) - 1,
        "flank_exponents": [float(s) for s in slopes],
    }
    report(out, fast)
    return out


def report(out, fast=False):
    """Print the numbers of :func:`main`'s dict (under --fast, say which differ from the docstring's)."""
    if fast:
        print(FAST_NOTE)
    s, si, r = out["static"], out["static_instantaneous"], out["rolling"]
    print("plane-strain roller R0 = 100, Ri = 80, width 100 mm, 500 N on a 300 mm drum, paper's rubber")
    print(
        f"  static, relaxed G:        length {s['length_mm']:6.2f} mm, peak {s['peak_MPa']:.4f} MPa, "
        f"centroid {s['centroid_mm']:+.3f} mm"
    )
    print(f"  static, instantaneous:    length {si['length_mm']:6.2f} mm, peak {si['peak_MPa']:.4f} MPa")
    print(
        f"  rolling (B/w = 0.147):    length {r['length_mm']:6.2f} mm (x2 from {r['entry_x2_mm']:.2f} to "
        f"{r['exit_x2_mm']:.2f}), peak {r['peak_MPa']:.4f} MPa at x2 = {r['peak_x2_mm']:+.2f} mm, "
        f"centroid {r['centroid_mm']:+.3f} mm"
    )
    print(
        f"  F_R = {r['rolling_resistance_N']:.4f} N (drum drag {r['rolling_resistance_drum_N']:.4f} N, energy "
        f"balance error {100 * r['energy_balance_error']:.2f} %), F_R/F1 = {r['coefficient']:.5f}, "
        f"slip {r['slip_mm_per_rad']:.4f} mm/rad, {r['iterations']} iterations"
    )
    print("rolling resistance against B/omega (coarse mesh):")
    F_R, b_over_omega, slopes = out["rolling_resistance_N"], out["b_over_omega"], out["flank_exponents"]
    k = int(np.argmax(F_R))
    for b, f, e in zip(b_over_omega, F_R, out["energy_balance_error"]):
        print(f"  B/w = {b:9.3g} MPa^-2: F_R = {f:9.5f} N  (energy balance error {100 * e:5.2f} %)")
    print(
        f"  maximum {F_R[k]:.4f} N at B/w = {b_over_omega[k]:.3g} (strictly inside: {out['max_inside']}); "
        f"flank exponents {slopes[0]:+.3f} (slow) and {slopes[1]:+.3f} (fast)"
    )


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
    fig, ax = plt.subplots(1, 2, figsize=(13, 4.8))
    for key, label, style in (
        ("static", "static, relaxed (G)", "k--"),
        ("static_instantaneous", "static, instantaneous (G + G*)", "k:"),
        ("rolling", "rolling, pressure", "C0.-"),
    ):
        p = out[key]["profile"]
        ax[0].plot(p["x2_mm"], p["pressure_MPa"], style, ms=4, label=label)
    p = out["rolling"]["profile"]
    ax[0].plot(p["x2_mm"], p["shear_MPa"], "C3.-", ms=4, label="rolling, adhesion shear $p_{t2}$")
    ax[0].axvline(out["rolling"]["centroid_mm"], color="C0", lw=0.8, label="rolling, pressure centroid")
    ax[0].annotate("inlet", (-6.5, 0.05)), ax[0].annotate("outlet", (5, 0.05))
    ax[0].set(
        xlim=(-8, 8),
        xlabel="$x_2$ (mm)  (material enters at negative $x_2$)",
        ylabel="stress (MPa)",
        title="contact stresses, 500 N on a 300 mm drum",
    )
    ax[0].legend(fontsize=8)
    b, f = np.array(out["b_over_omega"]), np.array(out["rolling_resistance_N"])
    ax[1].loglog(b, f, "o-", label="$F_R$ (dissipation)")
    for exponent, i in ((1.0, 0), (-0.5, -1)):
        ax[1].loglog(b, f[i] * (b / b[i]) ** exponent, "k:", lw=0.8)
    ax[1].annotate(r"$\propto B/\omega$", (1e-3, 8e-3)), ax[1].annotate(r"$\propto (B/\omega)^{-1/2}$", (3e2, 0.8))
    ax[1].axvline(0.147, color="0.6", ls="--", lw=0.8)
    ax[1].set(
        ylim=(f.min() / 3, 3 * f.max()),
        xlabel=r"$B/\omega$ (MPa$^{-2}$)",
        ylabel="rolling resistance $F_R$ (N)",
        title="rolling resistance against the relaxation rate",
    )
    fig.tight_layout()
    fig.savefig(Path(__file__).with_suffix(".png"), dpi=120)

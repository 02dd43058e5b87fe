r"""Penalty contact of an elastic cylinder on a flat plate, against Hertz.

Before the drum and the rubber's memory, check the contact itself on the one
problem with a closed-form answer: a long elastic cylinder of radius R pressed
on a rigid flat plate by a force P' per unit length.  Hertz's solution (plane
strain, parabolic gap :math:`x^2/2R`, frictionless, half-space) is

.. math::

    a = \sqrt{\frac{4 P' R}{\pi E^*}}, \qquad
    p_0 = \frac{2 P'}{\pi a}, \qquad
    p(x) = p_0 \sqrt{1 - x^2/a^2}, \qquad
    E^* = \frac{E}{1 - \nu^2},

with a the half-width of the contact strip and :math:`p_0` the peak pressure.
skroll's immovable-tire solve (``skroll.static.solve_static``) is exactly this
problem when the scene is set up as a thick plane-strain ring: outer radius
R0 = 100 mm on a small rigid hub Ri = 20 mm (so the hub is far from the
contact, a/(R0 − Ri) ≈ 0.06), a flat plate (``drum.radius = inf``), no viscous
branch, and a compressible rubber-like solid, G = 3.9 MPa and ν = 0.3
(K = 2G(1 + ν)/(3(1 − 2ν))).  The load is chosen so that a ≈ 5 mm = R/20.

Numerics.  The contact is a penalty: at each tread point the pressure is
:math:`p = k_n (g^\circ - u_n)` where the overlap is positive, with
:math:`g^\circ = u_0 - x_2^2/2R_0` and u0 the approach of the plate, which the
solver fixes so that the resultant equals the load (one extra right-hand side
per active-set iteration; the active set is iterated until it stops changing).
The penalty lets the bodies overlap by :math:`p/k_n`: a soft penalty makes the
contact too wide and the peak too low, by an amount set by the ratio of the
penetration :math:`p_0/k_n` to the gap scale :math:`a^2/2R`.  The mesh is
graded toward the contact: a uniformly fine zone of ±0.08 rad around φ = 0
(``mesh.fine_half_angle``), geometric growth 1.2 outside it, and radial layers
thinning 60-fold toward the tread (``mesh.radial_ratio``).

The study sweeps :math:`k_n` from 20 to 2·10⁵ MPa/mm.  With the default nodal
(lumped) contact quadrature the error falls like :math:`1/k_n` until it meets
the mesh error: from :math:`k_n` ≈ 2000 MPa/mm on, −0.3 % on a (located to
about a node spacing) and +0.15 % on p0.  With 2×2 Gauss points per facet
(``contact.quadrature = "gauss"``) a stiff penalty over-constrains the tread:
the contact comes out ≈ 1.4 % too narrow, after 12–16 active-set iterations
instead of 7.  For the cost, the study reports the condition number κ of the
stiffness-plus-penalty matrix (free dofs) and the iterations of CG
preconditioned by smoothed-aggregation AMG (``solver.linear = "amg"``), on a
coarser mesh.  κ grows in proportion to :math:`k_n` once the penalty
dominates the stiffness of the tread elements, as any penalty must (here from
:math:`k_n` ≈ 2000 on; below it κ ≈ 3·10⁵ is set by the graded mesh); yet the
AMG iteration count does not grow — it falls, from about 100 to 50 per solve
over the sweep.  The lumped penalty of a flat plate acts on single nodal
components only, which the block Gauss–Seidel smoother inverts exactly: a
stiff penalty behaves like a Dirichlet condition, not like an ill-conditioned
coupling.  On this problem the price of a large :math:`k_n` is paid by
neither solver; the caveats are the Gauss rule's over-constraint, and that an
unpreconditioned iterative solver would feel κ directly.

The errors are plotted with their sign (FE − Hertz)/Hertz on a symmetric-log
axis: on a plot of |error| every sign change looks like a dip toward zero, an
accuracy that no neighbouring k_n has.

Full run and ``--fast``: the numbers above are the full run's. ``--fast`` solves a mesh of 32 × 12
(not 64 × 24) at k_n = 20, 2000 and 2·10⁵ MPa/mm only (not 9 values) and skips the cost study (κ,
AMG-CG iterations): its errors are those of the coarser mesh and differ from the numbers above. It
prints, at k_n = 2000 MPa/mm, −0.30 % on a and +0.33 % on p0 with the nodal rule, −2.35 % on a with
the Gauss rule. The tests (tests/test_examples.py) run ``--fast``; on the shared 2-core machine
``PYTHONPATH=. python examples/ex02_hertz_contact.py --fast`` took 5.0 s (measured once,
2026-12-22).
"""

import numpy as np
import scipy.sparse.linalg as spla

from skroll.model import resolve
from skroll.numerics.contact import initial_penetration
from skroll.numerics.discretize import discretize
from skroll.numerics.linsolve import available_methods
from skroll.scene import load_scene
from skroll.static import solve_static

G, NU = 3.9, 0.3
E = 2 * G * (1 + NU)
K = E / (3 * (1 - 2 * NU))
R, WIDTH, LOAD = 100.0, 10.0, 22.0  # mm, mm (plane-strain slab), N on that width

# The meshes of the examples are small (a few thousand dofs): there CHOLMOD's setup is
# the cheapest; solver.linear = "auto" prefers PARDISO, which wins on large 3D meshes.
SOLVER = 'solver.linear="cholmod"' if "cholmod" in available_methods() else 'solver.linear="auto"'


def hertz(load_per_length=LOAD / WIDTH, radius=R, modulus=E, poisson=NU):
    """(a, p0): Hertz half-width (mm) and peak pressure (MPa) of a cylinder on a plane."""
    e_star = modulus / (1 - poisson**2)
    a = np.sqrt(4 * load_per_length * radius / (np.pi * e_star))
    return a, 2 * load_per_length / (np.pi * a)


def scene(kn, n_fine=64, n_radial=24, quadrature="nodal", linear=None):
    """The validated scene of the plane-strain cylinder on a flat plate."""
    return load_scene(
        overrides=[
            "mesh.plane_strain=true",
            "mesh.half_model=false",
            f"tire.outer_radius={R}",
            "tire.inner_radius=20.0",
            f"tire.tread_width={WIDTH}",
            f"tire.base_width={WIDTH}",
            f"rubber.bulk_modulus={K}",
            f"rubber.shear_modulus={G}",
            "rubber.viscous_shear_modulus=0.0",
            "drum.radius=inf",
            f"operation.load={LOAD}",
            f"contact.normal_penalty={kn}",
            f'contact.quadrature="{quadrature}"',
            SOLVER if linear is None else f'solver.linear="{linear}"',
            "mesh.fine_half_angle=0.08",
            f"mesh.n_fine={n_fine}",
            f"mesh.n_radial={n_radial}",
            "mesh.radial_ratio=60.0",
            "mesh.growth=1.2",
        ]
    )


def condition_number(sc, result):
    """κ = λmax/λmin of the matrix of the last active-set iteration, on the free dofs."""
    disc = discretize(resolve(sc).geometry)
    kn = sc["contact"]["normal_penalty"]
    u = result.point_data["displacement"].ravel()
    g = initial_penetration(disc.surface.x[1].ravel(), result["approach_mm"], R, np.inf)
    active = g - disc.normal @ u > 0
    C = disc.normal
    A = disc.stiffness(G, sc["rubber"]["bulk_modulus"]) + C.T @ (
        C.multiply((kn * disc.surface.weight.ravel() * active)[:, None])
    )
    free = np.flatnonzero(~disc.sector.fixed)
    A = A.tocsr()[free][:, free].tocsc()
    lmax = spla.eigsh(A, k=1, which="LA", return_eigenvectors=False, tol=1e-6)[0]
    lmin = spla.eigsh(A, k=1, sigma=0.0, which="LM", return_eigenvectors=False, tol=1e-6)[0]
    return float(lmax / lmin)


#: the first line --fast prints
FAST_NOTE = (
    "--fast: mesh 32 x 12 (not 64 x 24), kn = 20, 2e3, 2e5 only, no cost study: the errors below differ "
    "from the docstring's numbers, which are the full run's."
)


def main(fast=False):
    """Hertz against the penalty for a sweep of kn; returns the key numbers as a dict."""
    a, p0 = hertz()
    mesh = {"n_fine": 32, "n_radial": 12} if fast else {"n_fine": 64, "n_radial": 24}
    kns = [20.0, 2e3, 2e5] if fast else list(np.logspace(np.log10(20), np.log10(2e5), 9))
    sweep = {}
    for quadrature in ("nodal", "gauss"):
        rows = []
        for kn in kns:
            r = solve_static(scene(kn, quadrature=quadrature, **mesh))
            c = r["contact"]
            rows.append(
                {
                    "kn": kn,
                    "half_width_mm": c["length_mm"] / 2,
                    "peak_MPa": c["peak_pressure_MPa"],
                    "half_width_error": c["length_mm"] / 2 / a - 1,
                    "peak_error": c["peak_pressure_MPa"] / p0 - 1,
                    "penetration_mm": c["peak_pressure_MPa"] / kn,
                    "approach_mm": r["approach_mm"],
                    "active_set_iterations": r["solver"]["iterations"],
                    "x2_mm": r["profile"]["x2_mm"],
                    "pressure_MPa": r["profile"]["pressure_MPa"],
                }
            )
        sweep[quadrature] = rows

    # conditioning on a coarser mesh: AMG-preconditioned CG iterations and κ
    cost = []
    for kn in [] if fast else [20.0, 200.0, 2e3, 2e4, 2e5]:
        sc = scene(kn, n_fine=32, n_radial=12, linear="amg")
        r = solve_static(sc)
        its = r["solver"]["cg_iterations"]  # per active-set iteration, summed over its 2 right-hand sides
        cost.append(
            {
                "kn": kn,
                "cg_iterations_per_solve": float(np.sum(its) / (2 * len(its))),
                "condition_number": condition_number(sc, r),
            }
        )

    nodal = sweep["nodal"]
    best = nodal[-1]
    out = {
        "hertz_half_width_mm": float(a),
        "hertz_peak_MPa": float(p0),
        "peak_error": best["peak_error"],
        "half_width_error": best["half_width_error"],
        "sweep": sweep,
        "cost": cost,
    }
    report(out, fast)
    return out


def report(out, fast=False):
    """Print the numbers of :func:`main`'s dict (under --fast, say which differ from the docstring's)."""
    if fast:
        print(FAST_NOTE)
    gap = out["hertz_half_width_mm"] ** 2 / (2 * R)
    print(
        f"Hertz: a = {out['hertz_half_width_mm']:.4f} mm, p0 = {out['hertz_peak_MPa']:.4f} MPa, "
        f"gap scale a^2/2R = {gap:.4f} mm "
        f"(G = {G}, nu = {NU}, P' = {LOAD / WIDTH} N/mm, R = {R} mm)"
    )
    for quadrature, rows in out["sweep"].items():
        print(f"{quadrature} contact quadrature:")
        for s in rows:
            print(
                f"  kn = {s['kn']:9.4g} MPa/mm: a {s['half_width_mm']:.4f} mm "
                f"({100 * s['half_width_error']:+6.2f} %), "
                f"p0 {s['peak_MPa']:.4f} MPa ({100 * s['peak_error']:+6.2f} %), "
                f"penetration p0/kn {s['penetration_mm']:.2e} mm, active-set its {s['active_set_iterations']}"
            )
    for c in out["cost"]:
        print(
            f"  kn = {c['kn']:9.4g}: AMG-CG iterations per solve {c['cg_iterations_per_solve']:6.1f}, "
            f"condition number {c['condition_number']:.2e}"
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
    a, p0 = out["hertz_half_width_mm"], out["hertz_peak_MPa"]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.6))
    x = np.linspace(-a, a, 201)
    ax[0].plot(x, p0 * np.sqrt(1 - (x / a) ** 2), "k-", lw=2, label="Hertz")
    for s in out["sweep"]["nodal"][::2]:
        ax[0].plot(s["x2_mm"], s["pressure_MPa"], ".-", ms=4, lw=0.8, label=f"$k_n$ = {s['kn']:.3g} MPa/mm")
    ax[0].set(
        xlim=(-1.6 * a, 1.6 * a),
        xlabel="$x_2$ (mm)",
        ylabel="pressure (MPa)",
        title="pressure along the contact (nodal quadrature)",
    )
    ax[0].legend(fontsize=8)

    for quadrature, style in (("nodal", "-"), ("gauss", "--")):
        rows = out["sweep"][quadrature]
        kn = [s["kn"] for s in rows]
        # signed: a soft penalty errs low on p0 and high on a, a stiff one meets the mesh error of either sign
        ax[1].plot(kn, [s["peak_error"] for s in rows], "o" + style, color="C0", label=f"p0 error, {quadrature}")
        ax[1].plot(kn, [s["half_width_error"] for s in rows], "s" + style, color="C1", label=f"a error, {quadrature}")
    rows = out["sweep"]["nodal"]
    ax[1].plot(
        [s["kn"] for s in rows],
        [s["penetration_mm"] / (a * a / (2 * R)) for s in rows],
        "k:",
        label="penetration $p_0/k_n$ over $a^2/2R$",
    )
    ax[1].axhline(0.0, color="k", lw=0.5)
    ax[1].set_xscale("log")
    ax[1].set_yscale("symlog", linthresh=1e-3)  # linear within ±0.1 %, logarithmic beyond: signs stay visible
    ax[1].set(
        xlabel="$k_n$ (MPa/mm)",
        ylabel="signed relative error (1), symlog",
        title="accuracy against the penalty (FE − Hertz)/Hertz",
    )
    ax[1].legend(fontsize=8)

    if not out["cost"]:
        ax[2].text(0.5, 0.5, "cost study skipped in --fast", ha="center", va="center", transform=ax[2].transAxes)
    kn = [c["kn"] for c in out["cost"]]
    ax[2].loglog(kn, [c["condition_number"] for c in out["cost"]], "o-", label=r"condition number $\kappa$")
    ax[2].set(xlabel="$k_n$ (MPa/mm)", ylabel=r"$\kappa$ (free dofs)", title="cost against the penalty (coarser mesh)")
    twin = ax[2].twinx()
    twin.semilogx(kn, [c["cg_iterations_per_solve"] for c in out["cost"]], "s--", color="C3", label="AMG-CG iterations")
    twin.set(ylabel="AMG-CG iterations per solve", ylim=(0, None))
    ax[2].legend(loc="upper left", fontsize=8)
    twin.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(Path(__file__).with_suffix(".png"), dpi=120)

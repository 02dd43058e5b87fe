r"""One material point of the Bergström–Boyce rubber under a strain cycle.

Before any finite elements, look at what one point of the rubber does when a
tire rolls: every material point is carried once around the wheel, so its
strain is a cycle in the rotation angle :math:`\varphi`.  Here the cycle is a
prescribed simple shear

.. math::

    \gamma(\varphi) = \gamma_a \sin\varphi, \qquad
    e_{12} = \gamma / 2 \quad(\text{all other strain components zero}),

repeated for several periods.  The small-strain Bergström–Boyce law of skroll
(``skroll.numerics.material``, docs/model.md §3) splits the stress into an elastic
equilibrium branch and a viscous branch,

.. math::

    \sigma = K\Theta I + 2G e + S^v, \qquad S^v = 2G^*(e - e^v), \\
    \frac{de^v}{d\varphi} = \tilde f\, S^v, \qquad
    \tilde f = \frac{B}{\omega}\,
               \frac{\sigma_v^m}{(\lambda_{ch} - 1 + \varepsilon_0)^n},

with :math:`\sigma_v = \sqrt{3/2\, S^v : S^v}` and
:math:`\lambda_{ch} = \sqrt{1 + e^v : e^v/3}`.  In steady rolling the rate
is per radian (:math:`\dot e^v = \omega\, de^v/d\varphi`), so the
"time" of this example is the angle and :math:`B/\omega` is the paper's
0.147 MPa⁻².  For strains of a few per cent :math:`\lambda_{ch} - 1 \approx
e^v : e^v/6 \sim 10^{-4}` is far below :math:`\varepsilon_0`, so with
:math:`m = n = 1` the viscous branch relaxes at the rate
:math:`a \approx 2G^* (B/\omega)\,\sigma_v / \varepsilon_0` per radian:
:math:`\varepsilon_0` is a rate constant, not a small regulariser.

Energy.  The work done on the point over one period is the area of the
:math:`\sigma_{12}`–:math:`\gamma` loop,
:math:`W = \oint \sigma : d\varepsilon = \oint \sigma_{12}\, d\gamma`.  The
equilibrium branch is conservative; the viscous branch splits
:math:`S^v : de = S^v : de^v + d\big(S^v : S^v / 4G^*\big)`, so on a periodic
state

.. math::

    W = D = \oint \tilde f\, S^v : S^v \, d\varphi \;\ge 0,

the dissipation per unit volume and per cycle (MPa = N·mm/mm³).  This is the
quantity that, summed over the tire, becomes the rolling resistance.  The
example checks the identity over the last of several cycles (with the small
change of stored viscous energy over that cycle accounted for): it holds to
1.6·10⁻⁴ at 200 steps per cycle, an error of the march and the quadrature
that falls as h² (6.5·10⁻⁴, 1.6·10⁻⁴, 4.1·10⁻⁵ at 100, 200, 400 steps).
It then shows how the loss depends on :math:`\varepsilon_0`: it passes through
a maximum where the relaxation rate :math:`a` is about one per radian, like
the loss peak of a Maxwell element at :math:`\omega\tau = 1`; since
:math:`a` grows with the stress, the peak moves from
:math:`\varepsilon_0` ≈ 0.03 at :math:`\gamma_a` = 0.01 to ≈ 0.3 at
:math:`\gamma_a` = 0.1.  And on the amplitude: a linear material would lose
:math:`\propto \gamma_a^2`; here the exponent is 1.6 on the fast-relaxation
side (the paper's :math:`\varepsilon_0` = 0.01) and 2.9 on the slow side
(:math:`\varepsilon_0` = 1).

Numerics.  The march is ``skroll.numerics.rows.march`` on a single point row: the
strain is linear between the points and each step is one step of either the
paper's classical RK4 or the default L-stable ESDIRK4 ("implicit").  The flow
is stiff when :math:`\varepsilon_0` is small: at :math:`\varepsilon_0 = 10^{-4}`
the step stiffness :math:`h\lambda` (λ the relaxation eigenvalue of the flow,
``skroll.numerics.material.flow_stiffness``) exceeds RK4's real stability limit 2.785
at 100 steps per cycle.  There RK4 blows up.  At 200 steps per cycle the
exact path would reach :math:`h\lambda \approx 3.2`, but the explicit
overshoot lowers :math:`\sigma_v`, hence λ, so the RK4 path settles just
*under* the limit (max :math:`h\lambda \approx 2.77`) and does not blow up;
its loop area is 15 % low, and its dissipation, 27 % low, no longer equals its
loop area.  The march flags both cases (``rk4_stability_exceeded``: max
:math:`h\lambda` above 0.8 × 2.785, a margin set for exactly this reason), so
the 15 % error does not pass silently; the loop-area identity is a second,
independent check that catches it.  The implicit integrator is right at every
step size (the flag concerns RK4 only and is printed "n/a" for it).

Full run and ``--fast``: the numbers above are the full run's. ``--fast`` marches 4 cycles of 100
steps (not 6 of 200), 4 values of ε0 (not 19) and the stiff case at 200 steps per cycle only
(reference 800, not 1600): its loss-peak ε0 and amplitude exponents come from 4 points and differ
from the numbers above, and the h² study is not run. It prints the identity to 6.6·10⁻⁴ (100 steps
per cycle), the loss peak at ε0 = 0.1 for every amplitude (the coarse 4-point grid), exponents 1.58
and 2.90, and RK4 wrong by −15 % at 200 steps. The tests (tests/test_examples.py) run ``--fast``; on
the shared 2-core machine ``PYTHONPATH=. python examples/ex01_material_point.py --fast`` took 16 s
(measured once, 2026-12-22).
"""

from dataclasses import replace

import numpy as np

from skroll.model import resolve
from skroll.numerics import material, rows
from skroll.scene import load_scene

RUBBER = resolve(load_scene()).rubber  # the paper's rubber: K, G, G*, m = n = 1, B/omega = 0.147, eps0 = 0.01


def shear_cycles(
    amplitudes, epsilon0=RUBBER.epsilon0, steps_per_cycle=200, cycles=6, integrator="implicit", rubber=RUBBER
):
    """March e^v through ``cycles`` periods of γ = γa sin φ, one point row per amplitude.

    Returns a dict with, per amplitude, the loop area ``loop`` = ∮ σ12 dγ, the
    dissipation ``dissipation`` = ∮ f̃ S:S dφ and the change ``stored_change`` of
    the stored viscous energy S:S/(4G*), all over the last cycle (MPa); the
    arrays ``phi`` (n + 1,), ``gamma``, ``tau`` = σ12 and ``S12`` = S^v_12
    (n_amp, n + 1) over the last cycle including its starting point, n the
    steps per cycle; and the march's ``info`` dict.
    """
    rubber = replace(rubber, epsilon0=epsilon0)
    amplitudes = np.atleast_1d(np.asarray(amplitudes, dtype=float))
    n = steps_per_cycle
    phi = 2 * np.pi * np.arange(1, n * cycles + 1) / n  # the march starts from e = e^v = 0 at phi = 0
    e = np.zeros((6, amplitudes.size, phi.size))
    e[5] = 0.5 * amplitudes[:, None] * np.sin(phi)  # tensor component e12 = γ/2
    ev, info = rows.march(e, np.broadcast_to(phi, e.shape[1:]), rubber, integrator)
    S = material.viscous_stress(e, ev, rubber)
    tau = 2 * rubber.shear_modulus * e[5] + S[5]
    rate = material.dissipation_per_radian(e, ev, rubber)
    # the last cycle, points n*(cycles-1)+1 ... n*cycles: over a whole period the
    # rectangle rule is the trapezoid rule; dγ/dφ is taken exact
    last = slice(-n, None)
    h = 2 * np.pi / n
    dgamma = amplitudes[:, None] * np.cos(phi[last])
    loop = h * (tau[:, last] * dgamma).sum(-1)
    dissipation = h * rate[:, last].sum(-1)
    SS = material.double_dot(S, S) / (4 * rubber.viscous_shear_modulus)
    stored = SS[:, -1] - SS[:, -n - 1]
    closed = slice(-n - 1, None)  # the last cycle with its starting point, for plotting closed loops
    return {
        "phi": phi[closed],
        "gamma": 2 * e[5][:, closed],
        "tau": tau[:, closed],
        "S12": S[5][:, closed],
        "loop": loop,
        "dissipation": dissipation,
        "stored_change": stored,
        "info": info,
    }


#: the first line --fast prints
FAST_NOTE = (
    "--fast: 4 cycles of 100 steps, 4 values of eps0 (not 19), stiff case at 200 steps/cycle only: the "
    "peaks and exponents below differ from the docstring's numbers, which are the full run's."
)


def main(fast=False):
    """Loss per cycle: identity, against eps0, against amplitude, and the stiff case; returns a dict."""
    amplitudes = [0.01, 0.02, 0.05, 0.1]
    eps0s = np.logspace(-4, 0.5, 4 if fast else 19)
    # fast: fewer, coarser cycles where the flow is not stiff (the march is a Python loop over steps)
    march = {"cycles": 4, "steps_per_cycle": 100} if fast else {"cycles": 6, "steps_per_cycle": 200}

    # 1. the identity loop area = dissipation (+ change of stored energy) at the paper's eps0
    base = shear_cycles(amplitudes, **march)
    identity = np.abs(base["loop"] - base["dissipation"] - base["stored_change"]) / base["dissipation"]
    periodic = np.abs(base["loop"] - base["dissipation"]) / base["dissipation"]

    # 2. loss per cycle against eps0, one curve per amplitude (the amplitudes are rows of one march)
    loss = np.array([shear_cycles(amplitudes, epsilon0=e0, **march)["loop"] for e0 in eps0s])  # (n_eps0, n_amp)
    peak_eps0 = eps0s[np.argmax(loss, axis=0)]

    # 3. loss against amplitude: log-log slope, fast-relaxation (eps0 = 0.01) and slow (eps0 = 1) sides
    slope = {
        e0: np.polyfit(np.log(amplitudes), np.log(shear_cycles(amplitudes, e0, **march)["loop"]), 1)[0]
        for e0 in (0.01, 1.0)
    }

    # 4. a stiff case, eps0 = 1e-4: rk4 against implicit at several steps per cycle
    stiff_eps0, gamma_a = 1e-4, 0.05
    cycles = march["cycles"]
    reference = shear_cycles(gamma_a, stiff_eps0, steps_per_cycle=800 if fast else 1600, cycles=cycles)["loop"][0]
    stiff = []
    for n in (200,) if fast else (100, 200, 400, 800):
        for integrator in ("rk4", "implicit"):
            r = shear_cycles(gamma_a, stiff_eps0, steps_per_cycle=n, cycles=cycles, integrator=integrator)
            stiff.append(
                {
                    "steps_per_cycle": n,
                    "integrator": integrator,
                    "loop": float(r["loop"][0]),
                    "dissipation": float(r["dissipation"][0]),
                    "loss_error": float(r["loop"][0] / reference - 1),
                    "max_step_stiffness": r["info"]["max_step_stiffness"],
                    "rk4_stability_exceeded": r["info"]["rk4_stability_exceeded"],
                }
            )

    out = {
        "amplitudes": amplitudes,
        "loop_area_MPa": base["loop"].tolist(),
        "dissipation_MPa": base["dissipation"].tolist(),
        "identity_error": float(identity.max()),
        "loop_minus_dissipation": float(periodic.max()),
        "epsilon0": eps0s.tolist(),
        "loss_vs_epsilon0_MPa": loss.tolist(),
        "epsilon0_of_peak_loss": peak_eps0.tolist(),
        "amplitude_exponent": {str(k): float(v) for k, v in slope.items()},
        "stiff_reference_loop_MPa": float(reference),
        "stiff": stiff,
        "stiff_case": {"epsilon0": stiff_eps0, "gamma_a": gamma_a},
    }
    report(out, fast)
    return out


def report(out, fast=False):
    """Print the numbers of :func:`main`'s dict (under --fast, say which differ from the docstring's)."""
    if fast:
        print(FAST_NOTE)
    print(f"paper's rubber, eps0 = {RUBBER.epsilon0}: energy lost per cycle (MPa = N mm/mm^3)")
    for g, w, d in zip(out["amplitudes"], out["loop_area_MPa"], out["dissipation_MPa"]):
        print(f"  gamma_a = {g:5.3f}: loop area {w:.5e}, dissipation {d:.5e}, rel. diff {abs(w - d) / d:.1e}")
    print(f"  identity loop = dissipation + stored change: max rel. error {out['identity_error']:.1e}")
    peaks = zip(out["epsilon0_of_peak_loss"], out["amplitudes"])
    print("loss per cycle peaks at eps0 =", ", ".join(f"{e:.3g} (gamma_a {g})" for e, g in peaks))
    print("loss ~ gamma_a^k:", ", ".join(f"k = {v:.2f} at eps0 = {k}" for k, v in out["amplitude_exponent"].items()))
    case = out["stiff_case"]
    print(
        f"stiff case eps0 = {case['epsilon0']}, gamma_a = {case['gamma_a']}: reference loss "
        f"{out['stiff_reference_loop_MPa']:.5e} MPa"
    )
    for s in out["stiff"]:
        print(
            f"  {s['steps_per_cycle']:4d} steps/cycle {s['integrator']:8s}: loss {s['loop']:.4e} "
            f"(error {100 * s['loss_error']:+8.2f} %), dissipation {s['dissipation']:.4e}, "
            f"max h*lambda {s['max_step_stiffness']:6.2f}, rk4 flag: "
            + (str(s["rk4_stability_exceeded"]) if s["integrator"] == "rk4" else "n/a")
        )


if __name__ == "__main__":
    import argparse
    import logging
    from pathlib import Path

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fast", action="store_true", help="the fast mode of the tests (coarser, fewer points)")
    args = parser.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    logging.getLogger("skroll").setLevel(logging.ERROR)  # the rk4 march warns, as it should
    out = main(fast=args.fast)
    fig, ax = plt.subplots(2, 2, figsize=(11, 8.5))

    for e0 in (1e-3, 1e-2, 1e-1):
        r = shear_cycles([0.05], epsilon0=e0)
        ax[0, 0].plot(100 * r["gamma"][0], r["tau"][0], label=rf"$\varepsilon_0$ = {e0:g}")
    ax[0, 0].set(
        xlabel=r"shear strain $\gamma$ (%)",
        ylabel=r"shear stress $\sigma_{12}$ (MPa)",
        title=r"hysteresis loops, $\gamma_a$ = 0.05 (last of 6 cycles)",
    )
    ax[0, 0].legend()

    loss = np.array(out["loss_vs_epsilon0_MPa"])
    for k, g in enumerate(out["amplitudes"]):
        ax[0, 1].loglog(out["epsilon0"], loss[:, k], "o-", ms=3, label=rf"$\gamma_a$ = {g}")
    ax[0, 1].axvline(RUBBER.epsilon0, color="0.6", ls=":")
    ax[0, 1].set(
        xlabel=r"$\varepsilon_0$",
        ylabel="energy lost per cycle (MPa)",
        title=r"loss against $\varepsilon_0$ ($B/\omega$ = 0.147)",
    )
    ax[0, 1].legend()

    g = np.logspace(-2.3, -0.7, 12)
    for e0 in (0.01, 1.0):
        w = shear_cycles(g, epsilon0=e0)["loop"]
        slope = out["amplitude_exponent"][str(e0)]
        ax[1, 0].loglog(g, w, "o-", ms=3, label=rf"$\varepsilon_0$ = {e0:g}, slope {slope:.2f}")
    ax[1, 0].loglog(g, 0.5 * w[-1] * (g / g[-1]) ** 2, "k--", lw=0.8, label=r"$\propto\gamma_a^2$ (linear material)")
    ax[1, 0].set(xlabel=r"amplitude $\gamma_a$", ylabel="energy lost per cycle (MPa)", title="loss against amplitude")
    ax[1, 0].legend()

    for n, style in ((1600, "k-"), (200, "r--"), (100, "m:")):
        integ = "implicit" if n == 1600 else "rk4"
        r = shear_cycles([0.05], epsilon0=1e-4, steps_per_cycle=n, integrator=integ)
        if np.abs(r["S12"]).max() < 1.0:
            ax[1, 1].plot(
                100 * r["gamma"][0],
                r["S12"][0],
                style,
                label=f"{integ}, {n} steps/cycle, max $h\\lambda$ = {r['info']['max_step_stiffness']:.2f}",
            )
        else:
            ax[1, 1].plot([], [], style, label=f"{integ}, {n} steps/cycle: blows up (flagged)")
    r = shear_cycles([0.05], epsilon0=1e-4, steps_per_cycle=200)
    ax[1, 1].plot(100 * r["gamma"][0], r["S12"][0], "b-.", lw=0.8, label="implicit, 200 steps/cycle")
    ax[1, 1].set(
        xlabel=r"shear strain $\gamma$ (%)",
        ylabel=r"viscous-branch stress $S^v_{12}$ (MPa)",
        title=r"stiff flow, $\varepsilon_0 = 10^{-4}$: rk4 stays bounded (flagged), yet wrong",
    )
    ax[1, 1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(Path(__file__).with_suffix(".png"), dpi=120)

r"""Inside the steady-rolling solve: the kinematics, the closure unknowns and the fixed point.

Examples 3–5 call ``solve_rolling`` and read its answer; this one opens it.  In steady rolling
nothing depends on time in the frame of the axle: the mesh stands still and the rubber flows
through it, each material point entering the sector at φ− and leaving at φ+ in the direction of
rotation (docs/model.md §2).  The history of a point — its viscous strain e^v — is then a function
of the angle along its path, so it is marched along **point rows**: the quadrature points with the
same local coordinates in the elements of one (radial, axial) index pair, strung along φ like beads
(example 1's march, with the strain now coming from the finite-element displacement, example 4).

The contact.  Each circumferential line of tread points (one per axial node position, x3) meets
the drum at its **entry angle** φ0_l, where the overlap g° − u_n first becomes positive
(``skroll.numerics.closure.entry_points``, interpolated between two points).  Under full adhesion a tread
point does not slip on the drum after it enters, so its circumferential displacement grows from
its value at entry by the difference of the two surfaces' speeds:

.. math::

    u_2(\varphi) = c_l + s\,(\varphi - \varphi_{0,l}), \qquad u_3(\varphi) = d_l,

with one **slip** s (mm/rad, the creep of the tire against the drum) and per line two constants,
c_l = u2(φ0_l) and d_l = u3(φ0_l).  These, with the approach u0 of the drum, are the **closure
unknowns** z = (u0, s, c_l, d_l).  They are fixed by as many scalar conditions: the radial load F1,
a zero axle torque (free rolling), and c_l, d_l equal to the displacement the line really has at
its entry point.  For a given contact set and e^v the problem is linear in u and z, a bordered
system solved with one factorization (``skroll.numerics.closure.bordered_solve``).

The fixed point.  But e^v depends on u (through the strain along the rows), and the contact set
and the entry points depend on u too.  So the solve iterates: march e^v for the current u; find
the contact set and φ0_l; solve the linear bordered system for (u, z); accelerate (Anderson) and
repeat until the relative change of (u, z) is small.  Three things are visible in the plot of its
history: the change falls about geometrically once the contact set has settled (each change of the
set restarts the acceleration); F_R, the dissipation of the march, settles with it; and the first
iterations march with RK4, three times cheaper than the implicit ESDIRK4 while far from
convergence, and switch to the implicit march for the iterations that decide convergence
(``rolling.explicit_until``; once implicit, implicit it stays), so the converged answer is the
implicit one.

On the coarse mesh of examples 4–5 (24 × 4 × 3, paper's scene) the solve takes 12 iterations,
the marches of iterations 2–8 RK4 and the last four implicit; the contact set stops changing after
iteration 4, from where the change falls by a factor 3–5 per iteration.  u0 = 2.40 mm,
s = 5.74 mm/rad; the entry angles of the four tread lines lie within about one node spacing
(0.0125 rad) of each other, the outer lines entering later; c_l < 0 on every line (a point enters
displaced backwards against the flow) and d_l grows toward the tread edge (the compressed rubber
bulges outward), and each c_l equals the displacement u2 the solve gives at that line's entry.

Full run and ``--fast``: ``--fast`` changes nothing (the mesh is already the coarse one): the
numbers above are those of both modes. The tests (tests/test_examples.py) run ``--fast``; on the
shared 2-core machine ``PYTHONPATH=. python examples/ex06_rolling_solve.py --fast`` took 3.5 s
(measured once, 2026-12-22).

    python examples/ex06_rolling_solve.py [--fast]
"""

import logging

import numpy as np

from skroll.model import resolve
from skroll.numerics.closure import entry_points
from skroll.numerics.discretize import discretize
from skroll.numerics.linsolve import available_methods
from skroll.rolling import solve_rolling
from skroll.scene import load_scene

SOLVER = 'solver.linear="cholmod"' if "cholmod" in available_methods() else 'solver.linear="auto"'
COARSE = [SOLVER, "mesh.n_fine=24", "mesh.n_radial=4", "mesh.n_axial=3", "mesh.fine_half_angle=0.15"]


class _MarchLog(logging.Handler):
    """Collects the rolling solve's per-iteration log lines (which name an RK4 march)."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.lines = []

    def emit(self, record):
        message = record.getMessage()
        if message.startswith("rolling "):
            self.lines.append(message)


def solve(overrides=()):
    """The rolling solve of the coarse paper scene, with its per-iteration log; returns (scene, result, log lines)."""
    scene = load_scene(overrides=COARSE + list(overrides))
    logger = logging.getLogger("skroll.rolling")
    handler, level = _MarchLog(), logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    try:
        result = solve_rolling(scene)
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)
    return scene, result, handler.lines


def closure_unknowns(scene, result):
    """z = (u0, s, c_l, d_l) of the converged solve, the entry angles φ0_l, and the check c_l = u2(φ0_l).

    The unknowns follow the displacement in the solve's state (``result.start.x``, laid out
    (u, u0, s, c, d)); φ0_l is recomputed from the converged displacement with the solver's own
    ``entry_points``, and u2 at φ0_l interpolated with its rows E.
    """
    disc = discretize(resolve(scene).geometry)
    n = disc.n_dofs
    x = np.asarray(result.start.x)
    u, u0, s = x[:n], float(x[n]), float(x[n + 1])
    n_lines = disc.tread.phi.shape[0]
    c, d = x[n + 2 : n + 2 + n_lines], x[n + 2 + n_lines : n + 2 + 2 * n_lines]
    overlap = disc.tread.gap_shape + u0 - disc.normal @ u
    phi0, E = entry_points(overlap, disc.tread.phi)
    u2_entry = np.full(n_lines, np.nan)
    lines = np.flatnonzero(np.isfinite(phi0))
    u2_entry[lines] = (E @ (disc.tread.T2 @ u))[lines]
    return {
        "approach_mm": u0,
        "slip_mm_per_rad": s,
        "c_mm": c,
        "d_mm": d,
        "entry_angle_rad": phi0,
        "u2_at_entry_mm": u2_entry,
        "n_lines": n_lines,
    }


def main(fast=False):
    """Solve the coarse paper scene and return its kinematics, closure unknowns and iteration history.

    The coarse mesh is already fast (about 1 s), so ``fast`` changes nothing here.
    """
    scene, result, lines = solve()
    z = closure_unknowns(scene, result)
    history = result["solver"]["history"]
    rk4 = [("(rk4 march)" in line) for line in lines]
    out = {
        "iterations": len(history),
        "displacement_change": [h["displacement_change"] for h in history],
        "rolling_resistance_N": [h["rolling_resistance_N"] for h in history],
        "active_set_changes": [h["active_set_changes"] for h in history],
        "rk4_march": rk4,
        "explicit_marches": result["solver"]["explicit_marches"],
        "implicit_marches": result["solver"]["implicit_marches"],
        "F_R_N": float(result["rolling"]["rolling_resistance_N"]),
        "reported_approach_mm": float(result["approach_mm"]),
        "reported_slip_mm_per_rad": float(result["rolling"]["slip_mm_per_rad"]),
        "closure_check_mm": float(np.nanmax(np.abs(z["c_mm"] - z["u2_at_entry_mm"]))),
        **{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in z.items()},
        "result": result,
        "scene": scene,
    }
    print(f"coarse paper scene (24 x 4 x 3): {out['iterations']} iterations, F_R = {out['F_R_N']:.2f} N")
    print(f"  u0 = {z['approach_mm']:.4f} mm, s = {z['slip_mm_per_rad']:.4f} mm/rad")
    for k in range(z["n_lines"]):
        print(
            f"  line {k}: entry angle {z['entry_angle_rad'][k]:+.5f} rad, c = {z['c_mm'][k]:+.4f} mm "
            f"(u2 at entry {z['u2_at_entry_mm'][k]:+.4f} mm), d = {z['d_mm'][k]:+.4f} mm"
        )
    for it, (h, r) in enumerate(zip(history, rk4 + [False] * len(history)), start=1):
        print(
            f"  it {it:2d}: change {h['displacement_change']:.2e}, F_R {h['rolling_resistance_N']:8.3f} N, "
            f"contact-set changes {h['active_set_changes']:3d}{', rk4 march' if r else ''}"
        )
    return out


def _mesh_panel(ax, out):
    """(a) the mesh at the mid-plane, element rows coloured, in the axle frame."""
    sector = out["result"].sector
    # (a) the mesh at the mid-plane, element rows coloured, in the axle frame
    p = sector.mesh.p
    n_r, n_phi = len(sector.r), len(sector.phi)
    iz = 0
    ir, ip = np.meshgrid(np.arange(n_r), np.arange(n_phi), indexing="ij")
    nodes = sector.node(ir, ip, np.full_like(ir, iz))
    x2, x1 = p[1, nodes], p[0, nodes]
    for k in range(n_r - 1):  # element rows: the band between radial node lines k and k + 1
        ax.fill_between(x2[k], x1[k], x1[k + 1], color=f"C{k % 10}", alpha=0.35, lw=0)
    for k in range(n_r):
        ax.plot(x2[k], x1[k], "k-", lw=0.4)
    for j in range(0, n_phi):
        ax.plot(x2[:, j], x1[:, j], "k-", lw=0.3)
    scene = out["scene"]
    Rd, R0 = scene["drum"]["radius"], scene["tire"]["outer_radius"]
    t = np.linspace(-0.12, 0.12, 100)
    centre = R0 + Rd - out["approach_mm"]  # the drum's axis, approach u0 toward the tire's axle
    ax.plot(Rd * np.sin(t), centre - Rd * np.cos(t), "k-", lw=1.5, label=f"drum, $R_d$ = {Rd:g} mm")
    top = R0 + 22
    ax.annotate("", xy=(80, top), xytext=(-80, top), arrowprops={"arrowstyle": "->"})
    ax.text(0, top + 3, "material flows through the mesh (+φ)", ha="center", va="bottom", fontsize=8)
    ax.set(
        xlim=(-120, 120),
        ylim=(R0 - 75, top + 15),
        xlabel="$x_2$ (mm)",
        ylabel="$x_1$ (mm), from the axle",
        title=f"mid-plane mesh: {n_r - 1} element rows (colours)",
    )
    ax.legend(fontsize=8, loc="lower center")
    ax.set_aspect("equal")


def _footprint_panel(fig, ax, out):
    """(b) the footprint with the entry angle per tread line; returns the x3 of the lines."""
    result = out["result"]
    sector, p, R0 = result.sector, result.sector.mesh.p, out["scene"]["tire"]["outer_radius"]
    n_r, n_phi = len(sector.r), len(sector.phi)
    # (b) the footprint with the entry angle per tread line
    ir = n_r - 1
    izz, ipp = np.meshgrid(np.arange(len(sector.xi)), np.arange(n_phi), indexing="ij")
    tnodes = sector.node(np.full_like(izz, ir), ipp, izz)
    pressure = result.point_data["contact_pressure"][tnodes]
    im = ax.pcolormesh(p[1, tnodes], p[2, tnodes], pressure, shading="gouraud", cmap="viridis")
    phi0 = np.asarray(out["entry_angle_rad"])
    x3_lines = p[2, tnodes[:, 0]] if len(phi0) == tnodes.shape[0] else np.arange(len(phi0))
    ax.plot(R0 * np.sin(phi0), x3_lines, "r^", ms=8, label=r"entry $R_0 \sin\varphi_{0,l}$ per line")
    ax.set(
        xlim=(-60, 60),
        ylim=(-4, x3_lines.max() + 4),
        xlabel="$x_2$ (mm)  (inlet at negative $x_2$)",
        ylabel="$x_3$ (mm), half model",
        title="contact pressure and the entry of each tread line",
    )
    ax.legend(fontsize=8, loc="upper right")
    fig.colorbar(im, ax=ax, orientation="horizontal", label="contact pressure (MPa)", shrink=0.9)
    return x3_lines


def _closure_panel(ax, out, x3_lines):
    # (c) the closure unknowns per line
    c, d, u2e = (np.asarray(out[k]) for k in ("c_mm", "d_mm", "u2_at_entry_mm"))
    ax.plot(x3_lines, c, "o-", color="C0", label="$c_l$ (mm), circumferential")
    ax.plot(x3_lines, u2e, "x", color="k", ms=9, label="$u_2(\\varphi_{0,l})$ of the displacement (mm)")
    ax.plot(x3_lines, d, "s-", color="C1", label="$d_l$ (mm), axial")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set(
        xlabel="$x_3$ of the tread line (mm)",
        ylabel="closure unknown (mm)",
        title=f"closures: $u_0$ = {out['approach_mm']:.3f} mm, $s$ = {out['slip_mm_per_rad']:.3f} mm/rad",
    )
    ax.legend(fontsize=8)


def _history_panel(ax, out):
    """(d) the outer iteration's history; returns the changes and F_R per iteration."""
    # (d) the outer iteration's history
    its = np.arange(1, out["iterations"] + 1)
    change = np.asarray(out["displacement_change"])
    rk4 = np.asarray(out["rk4_march"] + [False] * (len(its) - len(out["rk4_march"])))[: len(its)]
    for k in np.flatnonzero(rk4):
        ax.axvspan(its[k] - 0.5, its[k] + 0.5, color="C1", alpha=0.15, lw=0)
    ax.semilogy(its, change, "o-", color="C0", label="relative change of (u, z) (1)")
    ax.set(xlabel="outer iteration", ylabel="relative change (1)", xticks=its)
    twin = ax.twinx()
    fr = np.asarray(out["rolling_resistance_N"])
    twin.plot(its[1:], fr[1:], "s--", color="C3", label="$F_R$ (N)")
    twin.set(ylim=(0.97 * fr[-1], 1.03 * fr[-1]), ylabel="rolling resistance $F_R$ (N), ±3 % of the final")
    for k in np.flatnonzero(np.abs(fr / fr[-1] - 1) > 0.03)[1:]:  # off the scale: say the value
        twin.annotate(f"{fr[k]:.0f} N ↑", (its[k], 1.025 * fr[-1]), fontsize=8, ha="center", color="C3")
    for k, n in enumerate(out["active_set_changes"]):
        if n:
            ax.annotate(f"{n}", (its[k], change[k]), textcoords="offset points", xytext=(0, -14), fontsize=8)
    ax.plot([], [], color="C1", alpha=0.3, lw=8, label="RK4 march (then implicit ESDIRK4)")
    ax.plot([], [], " ", label="numbers: contact-set changes")
    lines1, labels1 = ax.get_legend_handles_labels()
    lines2, labels2 = twin.get_legend_handles_labels()
    ax.legend(lines1 + lines2, labels1 + labels2, fontsize=8, loc="upper right")
    ax.set_title("the outer fixed point: march $e^v$, contact set and entries, bordered solve, Anderson", fontsize=10)
    return change, fr


def _settle_panel(ax, change, fr):
    # (e) F_R against the change: how the answer settles
    err = np.abs(fr[1:-1] / fr[-1] - 1)
    ax.loglog(change[1:-1], np.maximum(err, 1e-12), "o-", color="C3")
    ax.set(
        xlabel="relative change of (u, z) (1)",
        ylabel="|F_R / F_R,final − 1| (1)",
        title="F_R error against the iteration's change",
    )
    ax.grid(alpha=0.3, which="both")


def plot(out, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(14, 9.5))
    grid = fig.add_gridspec(2, 3)
    _mesh_panel(fig.add_subplot(grid[0, 0]), out)
    x3_lines = _footprint_panel(fig, fig.add_subplot(grid[0, 1]), out)
    _closure_panel(fig.add_subplot(grid[0, 2]), out, x3_lines)
    change, fr = _history_panel(fig.add_subplot(grid[1, :2]), out)
    _settle_panel(fig.add_subplot(grid[1, 2]), change, fr)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    import argparse
    from pathlib import Path

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fast", action="store_true", help="the fast mode of the tests (same coarse mesh)")
    args = parser.parse_args()
    plot(main(fast=args.fast), Path(__file__).with_suffix(".png"))

r"""The paper's solid tire on a coarse 3D mesh: footprint, rolling contact, viscous strain, heat.

The reference problem of skroll (docs/model.md §1): a 630 × 170 solid-rubber tire
(R0 = 312.8 mm, rim Ri = 272.8 mm, trapezoid cross-section 149 mm wide at the
tread and 162.6 mm at the rim) bonded to a rigid rim, loaded by 11.5 kN and
rolling freely at 60 km/h on a 1000 mm test drum, after Belkin & Semenov
(2016).  The rubber is the small-strain Bergström–Boyce law of example 1 with
the paper's constants (ε0 = 0.01, a model parameter the paper leaves open).

The 3D model.  A sector φ ∈ [−π/3, π/3] of the ring is meshed with 8-node
hexahedra swept along φ (a tensor grid in r, φ and the normalised width
coordinate ξ), symmetric about the mid-plane x3 = 0, so only the half
x3 ≥ 0 is modelled (``mesh.half_model``) and the integrals are doubled.  The
rim and the sector faces are fixed.  The elements of one (radial, axial)
index pair form an element row, and the quadrature points with the same local
coordinates along a row form a point row: the viscous strain is marched
along those rows from the inlet, as in example 1, but now the strain history
comes from the finite-element displacement, and the viscous stress feeds back
into equilibrium.  The mesh here is deliberately coarse (24 elements over
±0.15 rad, 4 through the rubber, 3 across the half width; about 1 s per
rolling solve): the numbers move by about a per cent on refinement (README
and ``benchmarks/``).

What the example shows.

* The static footprint: the immovable tire, relaxed (modulus G), pressed on a
  flat plate without friction, which is what the paper compared with a
  pressure-mat measurement; and the same tire pressed on the drum.
* The rolling contact on the drum: the pressure peak moves toward the inlet,
  the contact shortens (the rubber is stiffer in rolling, see example 3),
  and the circumferential adhesion shear changes sign along the patch.
* The viscous strain e^v along the point row nearest the tread centre
  (largest r, smallest x3), in cylindrical components, against the total
  deviatoric strain e that drives it: e^v lags e, and it is still non-zero
  at the outlet φ+ — with m = n = 1 the branch relaxes only algebraically,
  so some stored energy leaves the sector (``energy_out_N``).  The example
  recomputes the march from the converged displacement, which must
  reproduce the solver's element-mean ``viscous_strain`` exactly.
* The heat source S^v : ė^v (W/m³), the dissipation density that drives
  self-heating: its map over (φ, r) in the mid-plane shows where the rubber
  heats, under the contact and just below the tread, and its integral is
  the dissipated power F_R · V.

On this mesh: F_R = 194 N (F_R/F1 = 0.017, the paper computed 0.015–0.018),
the energy balance closes to 1.3 %, the centroid of the rolling pressure
along x3 = 0 sits 3.7 mm ahead of the axle (the static one on the axle), and
the tire dissipates 3.2 kW at 60 km/h.  The centroid is quoted, not the
peak: the peak's position is fixed only to a node spacing (3.9 mm here) and
moves with the mesh, while the centroid, an integral of the profile,
converges.

Full run and ``--fast``: ``--fast`` changes nothing (the mesh is already the coarse one): the
numbers above are those of both modes. The tests (tests/test_examples.py) run ``--fast``; on the
shared 2-core machine ``PYTHONPATH=. python examples/ex04_solid_tire.py --fast`` took 3.1 s
(measured once, 2026-12-22).
"""

import numpy as np

from skroll.model import resolve
from skroll.numerics.discretize import discretize
from skroll.numerics.linsolve import available_methods
from skroll.numerics.rows import march
from skroll.numerics.tensor import deviator, element_mean, to_cartesian, to_cylindrical
from skroll.rolling import solve_rolling
from skroll.scene import load_scene
from skroll.static import solve_static

# The meshes of the examples are small (a few thousand dofs): there CHOLMOD's setup is
# the cheapest; solver.linear = "auto" prefers PARDISO, which wins on large 3D meshes.
SOLVER = 'solver.linear="cholmod"' if "cholmod" in available_methods() else 'solver.linear="auto"'
COARSE = [SOLVER, "mesh.n_fine=24", "mesh.n_radial=4", "mesh.n_axial=3", "mesh.fine_half_angle=0.15"]
FOOTPRINT = ("length_mm", "width_mm", "area_mm2", "peak_pressure_MPa")
TENSOR_6 = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]  # skroll's component order 11, 22, 33, 23, 13, 12


def tread_map(result):
    """(x2, x3, p): nodal contact pressure on the tread surface, (n_axial + 1, n_phi + 1) arrays."""
    sector = result.sector
    ir = len(sector.r) - 1
    iz, iphi = np.meshgrid(np.arange(len(sector.xi)), np.arange(len(sector.phi)), indexing="ij")
    nodes = sector.node(ir, iphi, iz)
    p = sector.mesh.p
    return p[1, nodes], p[2, nodes], result.point_data["contact_pressure"][nodes]


def central_row(scene, result):
    """Recompute the march along the point row nearest the tread centre.

    Returns phi (n,), e and e^v (6, n) in cylindrical components (r, φ, 3),
    and the largest difference between the element means of the recomputed
    e^v and the solver's cell field ``viscous_strain`` on that element row.
    """
    disc = discretize(resolve(scene).geometry)
    sector = disc.sector
    u = result.point_data["displacement"].ravel()
    phi, rows = disc.points.phi, disc.points.rows
    e = to_cylindrical(deviator(disc.strain(u)), phi)
    nq = disc.basis.dx.shape[1]
    ev, info = march(e[:, rows], phi[rows], resolve(scene).rubber, scene["rolling"]["integrator"])
    # the element row under the tread at the mid-plane: radial index nr - 1, axial index 0
    n_radial = sector.shape[0]
    element_row = n_radial - 1
    first = sector.element_rows[element_row, 0]
    pts = first * nq + np.arange(nq)
    x = disc.basis.mapping.F(disc.basis.X).reshape(3, -1)
    radius, width = np.hypot(x[0, pts], x[1, pts]), np.abs(x[2, pts])
    q = int(np.lexsort((width, -radius))[0])  # outermost, then nearest x3 = 0
    k = element_row * nq + q
    # check: element means of the recomputed e^v (Cartesian) against the solver's field
    ev_all = np.empty_like(e)
    ev_all[:, rows] = ev
    mean = element_mean(to_cartesian(ev_all, phi).reshape(6, -1, nq), disc.basis.dx)
    elements = sector.element_rows[element_row]
    solver = result.cell_data["viscous_strain"].reshape(-1, 3, 3)[elements]
    diff = max(np.abs(mean[c, elements] - solver[:, i, j]).max() for c, (i, j) in enumerate(TENSOR_6))
    return phi[rows[k]], e[:, rows[k]], ev[:, k], float(diff)


def heat_map(result):
    """(phi nodes, r nodes, heat (n_radial, n_phi) W/m³) in the element layer at the mid-plane."""
    sector = result.sector
    n_radial, n_phi, _ = sector.shape
    heat = result.cell_data["heat_source_W_m3"][: n_radial * n_phi].reshape(n_radial, n_phi)
    return sector.phi, sector.r, heat


def solve():
    """The three solves of the example: static on a flat plate, static on the drum, rolling on the drum."""
    flat = load_scene(overrides=COARSE + ["drum.radius=inf"])
    drum = load_scene(overrides=COARSE)
    return {
        "scene": drum,
        "static_flat": solve_static(flat),
        "static_drum": solve_static(drum),
        "rolling": solve_rolling(drum),
    }


def pressure_centroid(result):
    """x2 of the centroid of the pressure along x3 = 0, ∫ p x2 dx2 / ∫ p dx2 (mm): an integral of the
    profile, it converges under refinement, while the peak's position is fixed only to a node spacing."""
    p = result["profile"]
    x, pn = np.asarray(p["x2_mm"], float), np.asarray(p["pressure_MPa"], float)
    return float(np.trapezoid(pn * x, x) / np.trapezoid(pn, x))


#: the first line --fast prints
FAST_NOTE = "--fast changes nothing here: the numbers below are the docstring's."


def main(fast=False, results=None):
    """Footprints, rolling contact, central-row strain and heat of the paper's tire; returns a dict.

    The coarse mesh is already fast (about 2 s in all), so ``fast`` changes
    nothing here; ``results`` may pass the output of :func:`solve`.
    """
    res = results or solve()
    drum, static_flat, static_drum, rolling = res["scene"], res["static_flat"], res["static_drum"], res["rolling"]
    phi, e, ev, diff = central_row(drum, rolling)
    # total heat: element heat (W/m³) × volume (mm³ → m³), both halves
    disc_dx = discretize(resolve(drum).geometry).basis.dx.sum(1)
    heat_W = 2.0 * float(rolling.cell_data["heat_source_W_m3"] @ disc_dx) * 1e-9
    ro = rolling["rolling"]
    out = {
        "static_flat": {k: static_flat["contact"][k] for k in FOOTPRINT}
        | {"approach_mm": static_flat["approach_mm"], "pressure_centroid_x2_mm": pressure_centroid(static_flat)},
        "static_drum": {k: static_drum["contact"][k] for k in FOOTPRINT} | {"approach_mm": static_drum["approach_mm"]},
        "rolling": {k: rolling["contact"][k] for k in FOOTPRINT + ("peak_pressure_x2_mm", "entry_x2_mm", "exit_x2_mm")}
        | {
            "approach_mm": rolling["approach_mm"],
            "pressure_centroid_x2_mm": pressure_centroid(rolling),
            "iterations": rolling["solver"]["iterations"],
            "wall_time_s": rolling["solver"]["wall_time_s"],
        }
        | {
            k: float(ro[k])
            for k in (
                "rolling_resistance_N",
                "rolling_resistance_drum_N",
                "energy_out_N",
                "energy_balance_error",
                "coefficient",
                "slip_mm_per_rad",
                "dissipated_power_W",
            )
        },
        "row_phi_rad": phi.tolist(),
        "row_max_viscous_strain": float(np.abs(ev).max()),
        "row_viscous_strain_at_outlet": float(np.sqrt((ev[:, -1] ** 2 * [1, 1, 1, 2, 2, 2]).sum())),
        "recomputed_viscous_strain_difference": diff,
        "heat_source_max_W_m3": float(rolling.cell_data["heat_source_W_m3"].max()),
        "heat_total_W": heat_W,
    }
    report(out, fast)
    res["row"] = (phi, e, ev)
    return out


def report(out, fast=False):
    """Print the numbers of :func:`main`'s dict (under --fast, say that nothing changes)."""
    if fast:
        print(FAST_NOTE)
    diff = out["recomputed_viscous_strain_difference"]
    print("paper's tire, 11.5 kN, 60 km/h, coarse 3D mesh (24 x 4 x 3 elements, half model)")
    for key, label in (
        ("static_flat", "static, flat plate"),
        ("static_drum", "static, 1000 mm drum"),
        ("rolling", "rolling, 1000 mm drum"),
    ):
        c = out[key]
        print(
            f"  {label:22s}: u0 {c['approach_mm']:.3f} mm, length {c['length_mm']:5.1f} mm, "
            f"width {c['width_mm']:5.1f} mm, "
            f"area {c['area_mm2']:7.0f} mm^2, peak {c['peak_pressure_MPa']:.3f} MPa"
        )
    r = out["rolling"]
    print(
        f"  rolling: pressure centroid at x2 = {r['pressure_centroid_x2_mm']:+.2f} mm (static, flat plate "
        f"{out['static_flat']['pressure_centroid_x2_mm']:+.2f} mm), peak at x2 = {r['peak_pressure_x2_mm']:+.1f} mm "
        f"(to a node spacing), contact from {r['entry_x2_mm']:.1f} to "
        f"{r['exit_x2_mm']:.1f} mm, {r['iterations']} iterations, {r['wall_time_s']:.2f} s"
    )
    print(
        f"  F_R = {r['rolling_resistance_N']:.2f} N (F_R/F1 = {r['coefficient']:.4f}), drum drag "
        f"{r['rolling_resistance_drum_N']:.2f} N, outflow {r['energy_out_N']:.3f} N, energy balance error "
        f"{100 * r['energy_balance_error']:.2f} %, slip {r['slip_mm_per_rad']:.3f} mm/rad"
    )
    print(
        f"  central point row: max |e^v| component {out['row_max_viscous_strain']:.4f}, |e^v| at the outlet "
        f"{out['row_viscous_strain_at_outlet']:.2e}; recomputed march vs solver field: {diff:.1e}"
    )
    print(
        f"  heat source: max {out['heat_source_max_W_m3'] / 1e3:.1f} kW/m^3, integral {out['heat_total_W']:.1f} W "
        f"(F_R V = {r['dissipated_power_W']:.1f} W)"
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

    res = solve()
    out = main(fast=args.fast, results=res)
    fig = plt.figure(figsize=(14, 9))
    grid = fig.add_gridspec(2, 3)
    vmax = max(res[k]["contact"]["peak_pressure_MPa"] for k in ("static_flat", "rolling"))
    for col, key, title in (
        (0, "static_flat", "static footprint, flat plate"),
        (1, "rolling", "rolling footprint, 1000 mm drum"),
    ):
        ax = fig.add_subplot(grid[0, col])
        x2, x3, p = tread_map(res[key])
        for sign in (1, -1):  # the half model, mirrored about x3 = 0
            im = ax.pcolormesh(x2, sign * x3, p, shading="gouraud", vmin=0, vmax=vmax, cmap="viridis")
        ax.set(xlim=(-60, 60), aspect="equal", xlabel="$x_2$ (mm)", ylabel="$x_3$ (mm)", title=title)
        fig.colorbar(im, ax=ax, orientation="horizontal", label="contact pressure (MPa)", shrink=0.9)

    ax = fig.add_subplot(grid[0, 2])
    for key, label, style in (
        ("static_flat", "static, flat plate", "k--"),
        ("static_drum", "static, drum", "k:"),
        ("rolling", "rolling, pressure", "C0o-"),
    ):
        p = res[key]["profile"]
        ax.plot(p["x2_mm"], p["pressure_MPa"], style, ms=3, label=label)
    ax.plot(p["x2_mm"], p["shear_MPa"], "C3s-", ms=3, label="rolling, adhesion shear")
    for key, name, color in (("rolling", "rolling", "C0"), ("static_flat", "static", "k")):  # the converging measure
        c = round(out[key]["pressure_centroid_x2_mm"], 1) + 0.0
        ax.axvline(c, color=color, ls=":", lw=1, label=f"{name} pressure centroid {c:+.1f} mm")
    ax.set(
        xlim=(-60, 60),
        xlabel="$x_2$ (mm)  (inlet at negative $x_2$)",
        ylabel="stress (MPa)",
        title="profiles along $x_3$ = 0",
    )
    ax.legend(fontsize=8)

    ax = fig.add_subplot(grid[1, :2])
    phi, e, ev = res["row"]
    names = {0: "rr", 1: r"\varphi\varphi", 5: r"r\varphi"}
    for c, name in names.items():
        (line,) = ax.plot(np.degrees(phi), 100 * ev[c], "-", label=f"$e^v_{{{name}}}$")
        ax.plot(np.degrees(phi), 100 * e[c], "--", color=line.get_color(), lw=0.8, label=f"$e_{{{name}}}$")
    ax.set(
        xlabel=r"$\varphi$ (degrees)  (material moves to the right)",
        ylabel="strain (%)",
        title="viscous (solid) and total deviatoric (dashed) strain along the point row under the tread centre",
    )
    ax.legend(ncol=3, fontsize=8)

    ax = fig.add_subplot(grid[1, 2])
    phi_n, r_n, heat = heat_map(res["rolling"])
    im = ax.pcolormesh(np.degrees(phi_n), r_n, heat / 1e3, cmap="inferno")
    ax.set(xlim=(-25, 25), xlabel=r"$\varphi$ (degrees)", ylabel="r (mm)", title="heat source at the mid-plane")
    fig.colorbar(im, ax=ax, label="S$^v$:$\\dot e^v$ (kW/m$^3$)")
    fig.tight_layout()
    fig.savefig(Path(__file__).with_suffix(".png"), dpi=110)

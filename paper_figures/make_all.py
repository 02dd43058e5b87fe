"""Regenerate every result of the paper (docs/model.md §7) with one command:

    python paper_figures/make_all.py            # full: default mesh, about 4 min on 2 cores
    python paper_figures/make_all.py --smoke    # coarse mesh, few points (what the tests run)

Steps: (1) ``skroll calibrate --fit epsilon0,viscous_shear_modulus`` of ε0 and G* against the
paper's measured coefficient band F_R/F1 = 0.017–0.019 at 6, 8.5 and 11.5 kN (ε0 alone cannot reach
it at the light loads, and the paper calls its material values approximate, to be refined when
tuning: benchmarks/results/calibration_parameters.md); (2) fig3, fig4, fig5 and drum_radius on the
calibrated scene (``--uncalibrated``: on the paper's scene as given, ε0 = 0.01, G* = 3.2 MPa);
(3) paper_figures/REPRODUCTION.md,
a table with one row per result of docs/model.md §7 whose numbers all come from this run, and
summary.json.  Outputs go to paper_figures/output/ (``--out DIR``); the per-point sweep
directories under OUT/runs/ make a rerun solve only what changed.
"""

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

try:
    from . import common, drum_radius, fig3, fig4, fig5
except ImportError:  # run as a script
    import common
    import drum_radius
    import fig3
    import fig4
    import fig5

from skroll.calibrate import calibrate, write_outputs  # noqa: E402  (common put the repo on sys.path)
from skroll.output import write_json, write_text_atomic  # noqa: E402

COMMAND = "python paper_figures/make_all.py"
CAL_LOADS = [6000.0, 8500.0, 11500.0]
SMOKE_CAL_LOADS = [11500.0]  # one load: the smoke run checks the plumbing, not the fit
CAL_FIT = ("epsilon0", "viscous_shear_modulus")


def main(
    smoke=False, out_dir=common.DEFAULT_OUT, scene=None, jobs=None, calibrated=True, quiet=False, reproduction=None
):
    """Run calibration and all figure scripts; write REPRODUCTION.md and summary.json; return the data.

    reproduction : path of REPRODUCTION.md (default: paper_figures/REPRODUCTION.md for a full run
        into the default output directory, else OUT/REPRODUCTION.md).
    """
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    base = common.base_scene(scene, smoke)
    data = {"command": COMMAND + (" --smoke" if smoke else ""), "smoke": smoke}
    if calibrated:
        loads = SMOKE_CAL_LOADS if smoke else CAL_LOADS
        cal_dir = out_dir / "calibration"
        report = calibrate(
            base,
            loads=loads,
            fit=CAL_FIT,
            jobs=jobs,
            work_dir=cal_dir,
            max_evaluations=3 if smoke else 20,
            progress=not quiet,
        )
        scene_file = write_outputs(report, cal_dir)
        data["calibration"] = {k: v for k, v in report.items() if k not in ("scene", "history")}
        data["calibration"]["history_coefficients"] = [
            [f / load for f, load in zip(h["F_R_N"], loads)] for h in report["history"]
        ]
        data["calibration"]["scene_file"] = str(scene_file)
        data["calibration"]["command"] = (
            "skroll calibrate --fit "
            + ",".join(CAL_FIT)
            + " --loads "
            + ",".join(f"{v:g}" for v in loads)
            + f" --out {_rel(cal_dir)}"
            + (_smoke_sets() if smoke else "")
        )
        base = report["scene"]
    timings = {}
    common.STATS.update(points=0, solved=0, rolling_solve_times_s=[])
    for name, module in (("fig3", fig3), ("fig4", fig4), ("fig5", fig5), ("drum_radius", drum_radius)):
        t = time.perf_counter()
        data[name] = module.main(smoke=smoke, out_dir=out_dir, scene=base, jobs=jobs, quiet=quiet)
        timings[name] = time.perf_counter() - t
    data["timings_s"] = timings
    data["points"] = {k: (list(v) if isinstance(v, list) else v) for k, v in common.STATS.items()}
    data["wall_time_s"] = time.perf_counter() - t0
    data["machine"] = {"cpus": os.cpu_count(), "python": platform.python_version()}
    if reproduction is None:
        default = (not smoke) and out_dir.resolve() == common.DEFAULT_OUT.resolve()
        reproduction = common.HERE / "REPRODUCTION.md" if default else out_dir / "REPRODUCTION.md"
    data["reproduction"] = str(reproduction)
    write_text_atomic(reproduction, reproduction_markdown(data, Path(reproduction).parent))
    slim = {k: v for k, v in data.items()}
    for name in ("fig3", "fig4", "fig5", "drum_radius"):
        slim[name] = {k: v for k, v in data[name].items() if k != "scene"}
    write_json(out_dir / "summary.json", slim, indent=1)
    return data


def _smoke_sets():
    return "".join(f" --set {k}={v}" for k, v in common.COARSE.items())


def _rel(path, start=None):
    start = Path(start) if start is not None else Path.cwd()
    try:
        return os.path.relpath(Path(path).resolve(), start.resolve())
    except ValueError:
        return str(path)


def _pct(x):
    return f"{100 * x:.1f} %"


def reproduction_markdown(data, where):
    """The REPRODUCTION.md text: one row per docs/model.md §7 result, every number taken from data."""
    smoke = data["smoke"]
    flag = " --smoke" if smoke else ""
    f3, f4, f5, fd = data["fig3"], data["fig4"], data["fig5"], data["drum_radius"]
    mesh = f3["mesh"]
    scene = f3["scene"]
    rows = []

    def row(result, paper, skroll, command, mesh_text, sentence):
        rows.append(f"| {result} | {paper} | {skroll} | `{command}` | {mesh_text} | {sentence} |")

    # 1. peak pressure toward the inlet
    r, s = f3["rolling"], f3["static"]
    moved = r["peak_pressure_x2_mm"] < s["peak_pressure_x2_mm"]
    row(
        "Rolling (60 km/h, 11.5 kN) moves the peak pressure toward the inlet, compared with the immovable tire "
        "on a flat plate (fig. 3)",
        "toward the inlet",
        f"peak {r['peak_pressure_MPa']:.3f} MPa at x2 = {r['peak_pressure_x2_mm']:.1f} mm rolling, "
        f"{s['peak_pressure_MPa']:.3f} MPa at x2 = {s['peak_pressure_x2_mm']:.1f} mm static; pressure centroid "
        f"{r['pressure_centroid_x2_mm']:.1f} mm vs {s['pressure_centroid_x2_mm']:.1f} mm",
        f"python paper_figures/fig3.py{flag}",
        mesh,
        (
            "Agrees: the viscous stress of the rubber entering the contact raises the inlet pressure (peak located "
            "to one node spacing)."
            if moved
            else "Disagrees: the rolling peak is not on the inlet side; on this mesh the peak is located only to one node "
            "spacing."
        ),
    )
    # 2. adhesion at inlet and outlet
    ri = r.get("inlet_max_shear_MPa", math.nan) / max(r.get("inlet_max_pressure_MPa", math.nan), 1e-300)
    ro = r.get("outlet_max_shear_MPa", math.nan) / max(r.get("outlet_max_pressure_MPa", math.nan), 1e-300)
    if min(ri, ro) >= 0.1:
        sentence = (
            "Agrees in order of magnitude at both ends; the exit value is a stick singularity of full "
            "adhesion that grows under mesh refinement, so it is no converged number."
        )
    elif ro >= 0.1:
        sentence = (
            f"Same order at the outlet ({ro:.2f}), an order smaller at the inlet ({ri:.2f}); the edge "
            "values of full adhesion depend on the mesh (the exit one is a stick singularity that grows "
            "under refinement), so neither is a converged number."
        )
    else:
        sentence = (
            "An order smaller than the pressure at both ends; the edge values of full adhesion depend on "
            "the mesh (stick singularity)."
        )
    row(
        "Circumferential adhesion stress at the inlet and outlet is of the same order as the pressure there (fig. 3)",
        "same order",
        f"max abs(p_t2)/max p_n in the inlet quarter of the patch {ri:.2f}, outlet quarter {ro:.2f} "
        f"(max abs(p_t2) {r.get('inlet_max_shear_MPa', math.nan):.3f} / {r.get('outlet_max_shear_MPa', math.nan):.3f} MPa)",
        f"python paper_figures/fig3.py{flag}",
        mesh,
        sentence,
    )
    # 3. static footprint vs pressure mat
    row(
        "The computed static footprint (immovable tire, flat plate, 11.5 kN) matched a pressure-mat measurement",
        "matched the measurement (no numbers given)",
        f"peak {s['peak_pressure_MPa']:.3f} MPa, contact length {s['contact_length_mm']:.1f} mm, width "
        f"{s['contact_width_mm']:.1f} mm, u0 = {s['approach_mm']:.3f} mm; central profile × width carries "
        f"{s['profile_load_estimate_N'] / s['load_N']:.3f} of the load",
        f"python paper_figures/fig3.py{flag}",
        mesh,
        "Not comparable: the paper gives no measured numbers and skroll has no mat data; the profile is smooth, "
        "symmetric and carries the load exactly (load control).",
    )
    # 4. speed
    rise = max(f4["speed_rise"].values())
    speeds = sorted({x["speed_kmh"] for x in f4["rows"]})
    loads4 = sorted({x["load_N"] for x in f4["rows"]})
    row(
        f"F_R almost independent of speed from {speeds[0]:g} to {speeds[-1]:g} km/h (fig. 4)",
        "measured rise < 10 %",
        f"rise {_pct(rise)} at every load ({', '.join(f'{v / 1000:g}' for v in loads4)} kN)",
        f"python paper_figures/fig4.py{flag}",
        mesh,
        "Consistent by construction: with B/ω held constant (B ∝ ω) the flow law is rate-independent and only "
        "ω and the power P = F_R·V scale with speed; the measured small rise cannot be reproduced without a "
        "rate-dependent B.",
    )
    # 5. straight line
    fit = f5["fits"].get("F_R_drum_N", {})
    loads5 = [x["load_N"] for x in f5["rows"]]
    straight = fit.get("r2", 0) > 0.99
    row(
        "F_R against F1 is close to a straight line (fig. 5)",
        "close to a straight line",
        f"linear fit on the drum: F_R = {fit.get('slope', math.nan):.5f}·F1 {fit.get('intercept_N', math.nan):+.1f} N, "
        f"R² = {fit.get('r2', math.nan):.4f} ({loads5[0] / 1000:g}–{loads5[-1] / 1000:g} kN)",
        f"python paper_figures/fig5.py{flag}",
        mesh,
        (
            "Agrees: nearly straight, but with a negative intercept, so F_R/F1 grows with the load rather than "
            "staying constant."
            if straight and fit.get("intercept_N", 0) < 0
            else "Agrees: nearly straight."
            if straight
            else "Curved: F_R grows faster than linearly with F1 over this range."
        ),
    )
    # 6. coefficient band
    coeffs = [x["coefficient_drum"] for x in f5["rows"]]
    lo, hi = common.PAPER["computed_band"]
    inside = sum(lo <= c <= hi for c in coeffs)
    row(
        "F_R/F1 on the 1000 mm drum (fig. 5)",
        "measured 0.017–0.019, computed 0.015–0.018",
        f"{min(coeffs):.4f}–{max(coeffs):.4f} over {loads5[0] / 1000:g}–{loads5[-1] / 1000:g} kN; "
        f"{inside} of {len(coeffs)} loads inside 0.015–0.018",
        f"python paper_figures/fig5.py{flag}",
        mesh,
        (
            "Inside the paper's computed band at every load."
            if inside == len(coeffs)
            else "Outside the band at some loads: the coefficient changes with the load more than the band allows "
            "(with the paper's G* it grows with the load and ε0 alone cannot lift the light loads, see the "
            "calibration row)."
        ),
    )
    # 7. flat road ratio
    ratios = [x["flat_over_drum"] for x in f5["rows"]]
    q = f5["flat_over_drum_at_max_load"]
    row(
        "Flat-road correction F_R∞/F_R at Rd = 1000 mm (fig. 5, drum_radius)",
        f"≈ {common.PAPER['flat_over_drum']} (Clark √(Rd/(Rd+R0)) = {f5['clark_ratio']:.3f})",
        f"{q:.3f} at {loads5[-1] / 1000:g} kN ({min(ratios):.3f}–{max(ratios):.3f} over the loads)",
        f"python paper_figures/fig5.py{flag}",
        mesh,
        (
            "Agrees with the paper within 0.03."
            if abs(q - 0.75) <= 0.03
            else f"Between the paper's 0.75 and Clark's {f5['clark_ratio']:.2f}: the drum's curvature (shorter patch, "
            "higher pressure) raises F_R more than Clark's geometric correction predicts but less than the paper "
            "reports; the cause of the gap is not identified (the paper's ε0 and mesh are not known)."
            if 0.75 < q < f5["clark_ratio"]
            else "Differs from both the paper and Clark's correction."
        ),
    )
    # 8. drum radius
    frs = [x["F_R_N"] for x in fd["rows"]]
    radii = [x["drum_radius_mm"] for x in fd["rows"]]
    falls = all(a > b for a, b in zip(frs, frs[1:]))
    row(
        "F_R decreases as the drum radius grows (drum_radius)",
        "decreases",
        "F_R = "
        + ", ".join(f"{f:.1f}" for f in frs)
        + " N at Rd = "
        + ", ".join("∞" if math.isinf(v) else f"{v:g}" for v in radii)
        + " mm",
        f"python paper_figures/drum_radius.py{flag}",
        fd["mesh"],
        (
            "Agrees: monotone; the drum effect is stronger than Clark's √(1 + R0/Rd) at every finite radius."
            if falls and all(x["flat_over_drum"] <= x["clark_ratio"] + 1e-9 for x in fd["rows"])
            else "Agrees: monotone."
            if falls
            else "Disagrees: not monotone on this mesh."
        ),
    )
    # 9. compression
    comp = f5["max_compression_fraction"]
    row(
        "Compression u0 at the largest load within 8 % of the rubber thickness",
        "≤ 8 %",
        f"{_pct(comp)} at {loads5[-1] / 1000:g} kN on the drum",
        f"python paper_figures/fig5.py{flag}",
        mesh,
        "Agrees: small strains, as the model assumes." if comp <= 0.08 else "Exceeds the paper's working range.",
    )
    # 10. calibration
    cal = data.get("calibration")
    if cal:
        symbol = {
            "rubber.epsilon0": "ε0",
            "rubber.viscous_shear_modulus": "G*",
            "rubber.b_over_omega": "B/ω",
            "rubber.shear_modulus": "G",
            "rubber.flow_exponent_m": "m",
            "rubber.flow_exponent_n": "n",
        }
        fitted = ", ".join(f"{symbol[k]} = {v:.4g} (start {cal['initial'][k]:.3g})" for k, v in cal["fitted"].items())
        band = cal["target"].get("band")
        goal = f"the measured band {band[0]:g}–{band[1]:g}" if band else "the measured coefficient"
        row(
            f"Calibration of {' and '.join(symbol[k] for k in cal['fitted'])} to {goal} (ε0 is not given by the "
            "paper; its material values are approximate, to be refined when tuning)",
            "ε0 not given; G* = 3.2 MPa approximate; measured F_R/F1 0.017–0.019",
            f"{fitted}; F_R/F1 = "
            + ", ".join(f"{x['coefficient']:.4f}" for x in cal["rows"])
            + " at "
            + ", ".join(f"{x['load_N'] / 1000:g}" for x in cal["rows"])
            + " kN; rms ln residual "
            f"{cal['residual_rms']:.3f}; "
            + ", ".join(f"d ln F_R/d ln {symbol[k]} = {v:+.3f}" for k, v in cal["sensitivity"].items())
            + (f"; Jacobian condition {cal['jacobian_condition']:.3g}" if len(cal["fitted"]) > 1 else ""),
            cal["command"],
            cal_mesh(cal),
            (
                "Met at every calibration load. With the paper's G* = 3.2 MPa ε0 alone cannot reach the light loads: "
                "F_R has a maximum over ε0 (the study `python benchmarks/calibration_parameters.py`); a larger G* "
                "lifts the level and, with ε0 on the fast-flow side of the peak, flattens the rise with the load. "
                "ε0 and B/ω enter nearly only as their ratio (sensitivities of opposite sign)."
                if cal["residual_max"] < 0.01
                else "Not met: the largest F_R/F1 met during the fit was "
                + ", ".join(f"{c:.4f}" for c in _best_coefficients(cal))
                + " at those loads."
            ),
        )
    # 11. accuracy and cost
    ebe = [x["energy_balance_error_drum"] for x in f5["rows"]] + [x["energy_balance_error_flat"] for x in f5["rows"]]
    times = data["points"]["rolling_solve_times_s"]
    row(
        "Mesh, sector ±π/3 and kn = kt = 2000 MPa/mm are the paper's choices, not requirements; what matters is "
        "the converged answer and its cost",
        "8-node hex, ±π/3, kn = kt = 2000 MPa/mm",
        f"energy-balance residual {_pct(min(ebe))}–{_pct(max(ebe))} over the fig. 5 points; {len(times)} rolling "
        f"solves for the figures, {np.mean(times):.1f} s each on average ({min(times):.1f}–{max(times):.1f} s, "
        "one process each)",
        data["command"],
        mesh,
        "The energy-balance residual is the solution's error indicator (docs/model.md §6) and falls under mesh refinement"
        + (
            ", so this coarse smoke mesh only checks the tooling."
            if smoke
            else f"; here it is at most {_pct(max(ebe))}, against a {_pct(abs(q / 0.75 - 1))} gap between skroll's and "
            "the paper's F_R∞/F_R"
            + ("." if inside == len(coeffs) else " and a coefficient outside the band at some loads.")
        ),
    )

    figs = "\n".join(f"- `{_rel(d['png'], where)}` (data `{_rel(d['csv'], where)}`)" for d in (f3, f4, f5, fd))
    cal_line = ""
    if cal:
        cal_line = (
            f"\nCalibrated scene: `{_rel(cal['scene_file'], where)}` (`skroll roll "
            f"{_rel(cal['scene_file'], where)}`); the figures use it.\n"
        )
    return f"""# Reproduction of Belkin & Semenov (2016) with skroll

Generated by `{data["command"]}` — do not edit: every number below comes from that run
({"SMOKE run on the coarse mesh: a check of the tooling, not a result" if smoke else "full run"};
{data["machine"]["cpus"]} cores, Python {data["machine"]["python"]}; this invocation took {data["wall_time_s"]:.0f} s and
solved {data["points"]["solved"]} of the figures' {data["points"]["points"]} sweep points, the others were read back from
earlier runs in `{_rel(Path(f3["csv"]).parent / "runs", where)}`).
Scene: the paper's (docs/model.md §1) with ε0 = {scene["rubber"]["epsilon0"]:.4g}, G* = {scene["rubber"]["viscous_shear_modulus"]:.4g} MPa, B/ω = {scene["rubber"]["b_over_omega"]:.4g},
{scene["operation"]["speed_kmh"]:g} km/h, drum {scene["drum"]["radius"]:g} mm unless stated; mesh {mesh}.
{cal_line}
Figures:

{figs}

| result (docs/model.md §7) | paper | skroll | command | mesh | agreement |
|---|---|---|---|---|---|
{chr(10).join(rows)}

Fig. 4 caption: {f4["caption"]}
"""


def _best_coefficients(cal):
    """Per load, the largest F_R/F1 over all evaluations of the calibration (from its history)."""
    loads = cal["loads_N"]
    best = [0.0] * len(loads)
    for h in cal.get("history_coefficients", []):
        best = [max(b, c) for b, c in zip(best, h)]
    return best


def cal_mesh(cal):
    m = cal["mesh"]
    return f"{m['n_fine']}×{m['n_radial']}×{m['n_axial']}"


def cli(argv=None):
    parser = argparse.ArgumentParser(description="Regenerate all paper figures, the calibration and REPRODUCTION.md.")
    parser.add_argument("--smoke", action="store_true", help="coarse mesh, few points (the test suite's mode)")
    parser.add_argument("--out", default=str(common.DEFAULT_OUT), help="output directory")
    parser.add_argument("--scene", default=None, help="base scene TOML (default: the paper's scene)")
    parser.add_argument("--jobs", type=int, default=None, help="worker processes (default: all cores)")
    parser.add_argument("--uncalibrated", action="store_true", help="skip the calibration: figures at the scene's ε0")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    args = parser.parse_args(argv)
    data = main(
        smoke=args.smoke,
        out_dir=args.out,
        scene=args.scene,
        jobs=args.jobs,
        calibrated=not args.uncalibrated,
        quiet=args.quiet,
    )
    for name in ("fig3", "fig4", "fig5", "drum_radius"):
        print(f"{name}: {data[name]['png']}")
    print(f"REPRODUCTION: {data['reproduction']} ({data['wall_time_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(cli())

"""The flat-road ratio F_R∞/F_R at Rd = 1000 mm (11.5 kN, 60 km/h): what could explain skroll's value
against the paper's 0.75, each candidate measured.

Every variant solves the same load on the 1000 mm drum and on the flat road and reports the ratio of
the dissipation-based F_R = P/(R0 + s) (P = ∫ S^v : ∂e^v/∂φ dV) and of the stress-power route
F_R,σ = ∫ σ : ∂ε/∂φ dV / (R0 + s) (the paper's formula, which in a sector also counts the stored
energy carried out through φ+).  Variants (the calibrated rubber of paper_figures unless stated):

- default: mesh 48×8×6, half model, B̄, implicit row integrator, sector ±π/3, full adhesion;
- next finer mesh 72×12×9 (the mesh error of the ratio);
- the paper's element: full 2×2×2 integration (``mesh.volumetric = "full"``);
- RK4 on a mesh as coarse as the paper could afford (24×4×3), beside the implicit march on it;
- the paper's whole set-up at once: 24×4×3, full integration, RK4, F_R,σ;
- the full ring (``mesh.full_revolution = true``) against the sector;
- Coulomb friction, μ = 1.0 and 0.8 (``contact.friction_coefficient``);
- ε0 and G* along the calibration's valley: the paper's G* = 3.2 MPa with ε0 = 0.01 (skroll's default
  scene) and with the ε0 that best fits the band (benchmarks/results/calibration_parameters.md),
  G* = 4 and 5 MPa with theirs, and the calibrated pair.

Writes benchmarks/results/ratio_study.json and ratio_study.md (paper_figures/make_all.py reads the
JSON for REPRODUCTION.md); ``--quick`` writes to out/ratio_study/ instead.

    python benchmarks/ratio_study.py [--jobs 2] [--quick]
"""

import argparse
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from skroll.output import write_json, write_text_atomic  # noqa: E402
from skroll.scene import as_scene  # noqa: E402
from skroll.studies.sweep import run_sweep  # noqa: E402

COMMAND = "python benchmarks/ratio_study.py"
LOAD = 11500.0
DRUM = 1000.0
#: the calibrated rubber of paper_figures (paper_figures/output/calibration/calibrated.toml, rounded)
CALIBRATED = {"rubber.epsilon0": 0.003222, "rubber.viscous_shear_modulus": 4.85}
#: the paper's G* with the ε0 of the widest band margin on the default mesh (calibration_parameters.md)
PAPER_G_BEST_EPS0 = {"rubber.epsilon0": 0.003578, "rubber.viscous_shear_modulus": 3.2}
COARSE = {"mesh.n_fine": 24, "mesh.n_radial": 4, "mesh.n_axial": 3}
FINER = {"mesh.n_fine": 72, "mesh.n_radial": 12, "mesh.n_axial": 9}

PAPER_RUBBER = {"rubber.epsilon0": 0.01, "rubber.viscous_shear_modulus": 3.2}

#: (key, label, overrides on the calibrated scene, the row it is compared with)
VARIANTS = [
    ("default", "default (48×8×6, B̄, implicit, sector ±π/3, adhesion)", {}, "default"),
    ("finer_mesh", "next finer mesh 72×12×9", FINER, "default"),
    ("full_integration", "full 2×2×2 integration (the paper's element)", {"mesh.volumetric": "full"}, "default"),
    ("full_ring", "full ring instead of the sector ±π/3", {"mesh.full_revolution": True}, "default"),
    ("coulomb_1.0", "Coulomb friction μ = 1.0", {"contact.friction_coefficient": 1.0}, "default"),
    ("coulomb_0.8", "Coulomb friction μ = 0.8", {"contact.friction_coefficient": 0.8}, "default"),
    ("coarse_implicit", "coarse mesh 24×4×3, implicit", COARSE, "default"),
    ("coarse_rk4", "coarse mesh 24×4×3, RK4", {**COARSE, "rolling.integrator": "rk4"}, "coarse_implicit"),
    ("paper_rubber", "paper's rubber as given: G* = 3.2 MPa, ε0 = 0.01", PAPER_RUBBER, "default"),
    ("paper_rubber_coarse", "paper's rubber, 24×4×3, implicit", {**PAPER_RUBBER, **COARSE}, "paper_rubber"),
    (
        "paper_rubber_coarse_rk4",
        "paper's rubber, 24×4×3, RK4 (the paper's integrator)",
        {**PAPER_RUBBER, **COARSE, "rolling.integrator": "rk4"},
        "paper_rubber_coarse",
    ),
    (
        "paper_setup",
        "paper's rubber, 24×4×3, full integration, RK4 (the paper's set-up)",
        {**PAPER_RUBBER, **COARSE, "mesh.volumetric": "full", "rolling.integrator": "rk4"},
        "paper_rubber",
    ),
    ("paper_G_best_eps0", "G* = 3.2 MPa, ε0 = 0.003578 (best band margin)", PAPER_G_BEST_EPS0, "default"),
    (
        "valley_G4",
        "G* = 4 MPa, ε0 = 0.003445 (best band margin)",
        {"rubber.epsilon0": 0.003445, "rubber.viscous_shear_modulus": 4.0},
        "default",
    ),
    (
        "valley_G5",
        "G* = 5 MPa, ε0 = 0.002468 (best band margin)",
        {"rubber.epsilon0": 0.002468, "rubber.viscous_shear_modulus": 5.0},
        "default",
    ),
]
QUICK = ("default", "coarse_implicit", "paper_rubber", "paper_rubber_coarse", "paper_rubber_coarse_rk4")


def _git_commit():
    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=REPO, capture_output=True, text=True)
        return out.stdout.strip() or None
    except OSError:
        return None


def _case(summary):
    r = summary["rolling"]
    x = np.asarray(summary["profile"]["x2_mm"], float)
    p = np.asarray(summary["profile"]["pressure_MPa"], float)
    return {
        "central_peak_pressure_MPa": float(p.max()),
        "central_pressure_centroid_x2_mm": float(np.trapezoid(p * x, x) / np.trapezoid(p, x)),
        "patch_peak_pressure_MPa": float(summary["contact"]["peak_pressure_MPa"]),
        "F_R_N": float(r["rolling_resistance_N"]),
        "F_R_stress_power_N": float(r["rolling_resistance_stress_power_N"]),
        "F_R_drum_N": float(r["rolling_resistance_drum_N"]),
        "energy_balance_error": float(r["energy_balance_error"]),
        "approach_mm": float(summary["approach_mm"]),
        "contact_length_mm": float(summary["contact"]["length_mm"]),
        "friction_sliding_fraction": (summary.get("traction") or {}).get("sliding_fraction"),
        "slip_zones": (summary.get("traction") or {}).get("slip_zones"),
        "wall_time_s": float(summary["solver"]["wall_time_s"]),
        "mesh": summary["mesh"],
    }


def run(variants=VARIANTS, jobs=None, progress=True):
    """Solve every variant on the drum and the flat road; returns the study dict (per variant both cases and ratios)."""
    base = as_scene(None, CALIBRATED)
    # every point names the same fields (the sweep's chaining compares points field by field)
    fields = sorted({f for _, _, over, _ in variants for f in over})
    given = {f: base[f.split(".")[0]][f.split(".")[1]] for f in fields}
    points = []
    for _, _, over, _ in variants:
        for rd in (DRUM, math.inf):
            points.append({**given, **over, "operation.load": LOAD, "drum.radius": rd})
    rows = run_sweep(base, points, jobs=jobs, out=None, keep_fields=False, progress=progress)
    study = []
    for k, (key, label, over, ref) in enumerate(variants):
        drum, flat = rows[2 * k], rows[2 * k + 1]
        entry = {"key": key, "label": label, "overrides": over, "compared_with": ref}
        if drum["status"] != "ok" or flat["status"] != "ok":
            entry["error"] = "; ".join(r["error"] for r in (drum, flat) if r["status"] != "ok")
            entry["diagnosis"] = entry["error"].split(": ", 2)[-1][:200]
            study.append(entry)
            continue
        d, f = _case(drum["summary"]), _case(flat["summary"])
        entry.update(
            drum=d,
            flat=f,
            ratio=f["F_R_N"] / d["F_R_N"],
            ratio_stress_power=f["F_R_stress_power_N"] / d["F_R_stress_power_N"],
        )
        study.append(entry)
    return study


def markdown(data):
    by = {v["key"]: v for v in data["variants"]}
    lines = [
        "# F_R∞/F_R at Rd = 1000 mm: the candidate explanations of the gap to the paper's 0.75",
        "",
        f"`{data['command']}` (commit {data['commit']}; {data['wall_time_s']:.0f} s on {data['cpus']} cores). "
        f"{LOAD / 1000:g} kN, 60 km/h, the calibrated rubber (ε0 = {CALIBRATED['rubber.epsilon0']}, "
        f"G* = {CALIBRATED['rubber.viscous_shear_modulus']} MPa) unless the row says otherwise. F_R = P/(R0 + s) "
        "from the dissipation ∫ S^v : ∂e^v/∂φ dV; F_R,σ from the stress power ∫ σ : ∂ε/∂φ dV (the paper's "
        'formula). Change: of F_R∞/F_R against the row named in the column "against".',
        "",
        "| variant | F_R drum (N) | F_R flat (N) | F_R∞/F_R | change | F_R,σ drum (N) | F_R,σ flat (N) | "
        "F_R,σ∞/F_R,σ | energy residual drum / flat | sliding fraction drum | solve (s) | against |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for v in data["variants"]:
        if "error" in v:
            lines.append(f"| {v['label']} | failed: {v['diagnosis']} | | | | | | | | | | |")
            continue
        d, f = v["drum"], v["flat"]
        sl = d["friction_sliding_fraction"]
        lines.append(
            f"| {v['label']} | {d['F_R_N']:.2f} | {f['F_R_N']:.2f} | {v['ratio']:.4f} | "
            f"{v['ratio'] - by[v['compared_with']].get('ratio', math.nan):+.4f} | "
            f"{d['F_R_stress_power_N']:.2f} | {f['F_R_stress_power_N']:.2f} | "
            f"{v['ratio_stress_power']:.4f} | {100 * d['energy_balance_error']:.2f} / "
            f"{100 * f['energy_balance_error']:.2f} % | {'—' if sl is None else f'{100 * sl:.1f} %'} | "
            f"{d['wall_time_s'] + f['wall_time_s']:.1f} | {by[v['compared_with']]['label'].split(' (')[0]} |"
        )
    ratios = [v["ratio"] for v in data["variants"] if "ratio" in v]
    lines += [
        "",
        f"Range of F_R∞/F_R over all variants: {min(ratios):.4f}–{max(ratios):.4f} (paper 0.75; Clark "
        f"√(Rd/(Rd+R0)) = {math.sqrt(DRUM / (DRUM + 312.8)):.4f}).",
        "",
    ]
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", type=int, default=None, help="worker processes (default: all cores)")
    parser.add_argument("--quick", action="store_true", help=f"only {', '.join(QUICK)}; not written to results/")
    parser.add_argument("--out", default=str(HERE / "results"), help="directory of ratio_study.json and .md")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    variants = [v for v in VARIANTS if not args.quick or v[0] in QUICK]
    study = run(variants, jobs=args.jobs)
    import os

    data = {
        "command": COMMAND + (" --quick" if args.quick else ""),
        "commit": _git_commit(),
        "cpus": os.cpu_count(),
        "load_N": LOAD,
        "drum_radius_mm": DRUM,
        "paper_ratio": 0.75,
        "wall_time_s": time.perf_counter() - t0,
        "variants": study,
    }
    out = Path(args.out) if not args.quick else Path("out/ratio_study")
    write_json(out / "ratio_study.json", data, indent=1)
    write_text_atomic(out / "ratio_study.md", markdown(data))
    print(markdown(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())

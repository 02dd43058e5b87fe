"""Outer iteration: what the scene's settings of the fixed point buy (issue 17, must-have 3).

    python benchmarks/outer_iteration.py [--rounds 2] [--kinds cold,warm,near] [--settings 0,5]
                                         [--name STEM] [--quick] [--write]

For the paper's scene and the two hard cases (ε0 = 10⁻⁴, drum radius 400 mm), every setting of
``rolling.anderson_depth`` and ``rolling.explicit_until`` below is solved cold, warm (from the
converged state at 10 kN, as a sweep's neighbour) and near (from the converged state at 0.98 ε0,
as a calibration's Jacobian column), each warm start's factorization dropped so that every solve
does its own symbolic analysis, in one process per scene, the settings alternated in ``--rounds`` rounds (the machine's
speed drifts); times are the medians of ``solver.wall_time_s``.  F_R is compared with the default
setting's and with a cold reference at ``rolling.tolerance`` = 10⁻¹⁰.  A setting wins if it needs
fewer iterations on every scene, cold and warm, with F_R within 10⁻⁶ of the default's.
``--quick``: mesh 16 × 3 × 2 and one round (a smoke run).  ``--write``:
``benchmarks/results/outer_iteration.md`` (``outer_iteration_quick.md`` with ``--quick``).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

SCENES = [
    ("paper", "paper (11.5 kN, Rd 1000 mm, ε0 0.01)", []),
    ("eps0_1e-4", "ε0 = 10⁻⁴", ["rubber.epsilon0=1e-4"]),
    ("Rd_400", "Rd = 400 mm", ["drum.radius=400"]),
]
#: (label, overrides); the first is the default
SETTINGS = [
    ("default (depth 6, rk4 until 1e-3)", []),
    ("anderson_depth = 0", ["rolling.anderson_depth=0"]),
    ("anderson_depth = 2", ["rolling.anderson_depth=2"]),
    ("anderson_depth = 4", ["rolling.anderson_depth=4"]),
    ("anderson_depth = 10", ["rolling.anderson_depth=10"]),
    ("explicit_until = 0", ["rolling.explicit_until=0"]),
    ("explicit_until = 1e-4", ["rolling.explicit_until=1e-4"]),
    ("explicit_until = 1e-2", ["rolling.explicit_until=1e-2"]),
]
QUICK_MESH = ["mesh.n_fine=16", "mesh.n_radial=3", "mesh.n_axial=2"]
WARM_FROM = 10000.0  # N: a neighbouring sweep point at the paper's 11.5 kN
#: cold: from rest; warm: from the state at WARM_FROM; near: from the state at 0.98 ε0 (a calibration's
#: Jacobian column)
KINDS = ("cold", "warm", "near")

_WORKER = r"""
import dataclasses, json, sys
from skroll.rolling import solve_rolling
from skroll.scene import load_scene

overrides, settings, rounds, warm_from, kinds = json.loads(sys.argv[1])

def run(extra, start=None):
    try:
        r = solve_rolling(load_scene(None, overrides + extra), start=start)
    except Exception as exc:  # a setting that fails is a result of its own
        return {"error": f"{type(exc).__name__}: {exc}"[:200]}
    s = r["solver"]
    return {"F_R": r["rolling"]["rolling_resistance_N"], "iterations": s["iterations"], "s": s["wall_time_s"],
            "explicit": s["explicit_marches"], "start": r.start}

reference = run(["rolling.tolerance=1e-10"])
eps0 = load_scene(None, overrides)["rubber"]["epsilon0"]
neighbours = {
    "warm": run([f"operation.load={warm_from}"])["start"] if "warm" in kinds else None,
    "near": run([f"rubber.epsilon0={eps0 * 0.98:.10g}"])["start"] if "near" in kinds else None,
}
out = {"reference": reference["F_R"], "reference_iterations": reference["iterations"], "runs": []}
for k in range(rounds):
    for label, extra in settings:
        for kind in kinds:
            start = dataclasses.replace(neighbours[kind], system={}) if kind != "cold" else None
            r = run(extra, start)
            r.pop("start", None)
            out["runs"].append({"label": label, "kind": kind, "round": k, **r})
print(json.dumps(out))
"""


def measure(overrides, rounds, settings=SETTINGS, kinds=KINDS):
    """The worker's numbers for one scene (a fresh process)."""
    arg = json.dumps([overrides, settings, rounds, WARM_FROM, kinds])
    proc = subprocess.run([sys.executable, "-c", _WORKER, arg], capture_output=True, text=True, timeout=7200)
    if proc.returncode:
        raise RuntimeError(proc.stderr[-2000:])
    return json.loads(proc.stdout.strip().splitlines()[-1])


def summarise(data, settings=SETTINGS):
    """Per (setting, kind): iterations, rk4 marches, F_R, relative differences, median time."""
    rows = {}
    for r in data["runs"]:
        rows.setdefault((r["label"], r["kind"]), []).append(r)
    base_label = settings[0][0]
    default = {kind: rows[(base_label, kind)][0] for label, kind in rows if label == base_label}
    out = []
    for (label, kind), runs in rows.items():
        first = runs[0]
        if "error" in first:
            out.append({"label": label, "kind": kind, "error": first["error"]})
            continue
        base = default[kind]
        t = statistics.median(r["s"] for r in runs)
        tb = statistics.median(r["s"] for r in rows[(base_label, kind)])
        out.append(
            {
                "label": label,
                "kind": kind,
                "iterations": first["iterations"],
                "explicit": first["explicit"],
                "F_R": first["F_R"],
                "vs_default": abs(first["F_R"] - base["F_R"]) / base["F_R"],
                "vs_reference": abs(first["F_R"] - data["reference"]) / data["reference"],
                "s": t,
                "time_ratio": t / tb,
            }
        )
    return out


def table(rows):
    lines = [
        "| setting | start | iterations | rk4 marches | F_R (N) | vs default | vs tol 1e-10 | time (s) "
        "| time / default |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['label']} | {r['kind']} | failed: {r['error']} | | | | | | |")
            continue
        lines.append(
            f"| {r['label']} | {r['kind']} | {r['iterations']} | {r['explicit']} | {r['F_R']:.6f} | "
            f"{r['vs_default']:.1e} | {r['vs_reference']:.1e} | {r['s']:.2f} | {r['time_ratio']:.2f} |"
        )
    return lines


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="coarse mesh 16 x 3 x 2, one round")
    parser.add_argument("--kinds", default=",".join(KINDS), help="starts to measure, of " + ", ".join(KINDS))
    parser.add_argument("--settings", default=None, help="comma-separated indices into SETTINGS (default: all)")
    parser.add_argument("--name", default="outer_iteration", help="results file stem (benchmarks/results/NAME.md)")
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    rounds = 1 if args.quick else args.rounds
    kinds = [k for k in args.kinds.split(",") if k]
    settings = SETTINGS if args.settings is None else [SETTINGS[int(i)] for i in args.settings.split(",")]
    mesh = QUICK_MESH if args.quick else []
    text = [
        "# Outer iteration: Anderson depth and the rk4 start",
        "",
        f"`python benchmarks/outer_iteration.py {' '.join(sys.argv[1:])}` ({os.cpu_count()} cores, "
        f"mesh {'16 × 3 × 2' if args.quick else 'default 48 × 8 × 6'}; cold: from rest; warm: from the "
        f"converged state at {WARM_FROM:.0f} N; near: from the converged state at 0.98 ε0; time: median of "
        f"{rounds} alternated rounds of "
        "`solver.wall_time_s`; vs default / vs tol 1e-10: |ΔF_R|/F_R against the default setting and "
        "against a cold solve to rolling.tolerance = 1e-10)",
        "",
    ]
    results = {}
    for name, title, overrides in SCENES:
        t0 = time.perf_counter()
        data = measure(mesh + overrides, rounds, settings, kinds)
        rows = summarise(data, settings)
        results[name] = {"reference_F_R": data["reference"], "rows": rows}
        text += [
            f"## {title}",
            "",
            f"reference F_R (tolerance 1e-10, {data['reference_iterations']} iterations): {data['reference']:.6f} N",
            "",
            *table(rows),
            "",
        ]
        print(f"[outer_iteration] {name}: {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    report = "\n".join(text)
    print(report)
    if args.write:
        stem = args.name + ("_quick" if args.quick else "")
        (HERE / "results" / f"{stem}.md").write_text(report + "\n")
        (HERE / "results" / f"{stem}.json").write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()

"""Throughput of skroll against the unit, before and after, measured side by side.

    python benchmarks/throughput.py [--before PATH] [--pairs 7] [--sweep-pairs 1] [--cal-pairs 3]
                                    [--only single|sweep|calibrate|calibrate2|make_all]

PATH is a checkout of the code to compare against (default: none, only this tree).  Every
measurement runs in fresh processes with ``PYTHONPATH`` set to the tree measured, alternating
the trees, because the machine's speed drifts by up to 1.5× within minutes:

* ``single``: the default rolling solve (paper's scene, default mesh) against the unit — one
  assembly + one factorization + one solve of a rolling-like matrix on the same mesh
  (``benchmarks/unit_cost.py``) — in ``--pairs`` alternating pairs of fresh processes; the ratio
  of the medians and of each pair;
* ``sweep``: the 7-load sweep 5–11.5 kN (one process, ``jobs = 1``) in ``--sweep-pairs`` alternated
  runs: median total, per point, per point over the unit (chained points, each warm-started from the
  one before or from the secant through the two before);
* ``calibrate``: ``skroll calibrate`` with its default fit, ``--cal-pairs`` alternated runs per tree:
  wall times, the fitted values and their largest relative difference from the first tree's;
* ``calibrate2``: ``skroll calibrate --fit epsilon0,viscous_shear_modulus`` (the paper figures'
  fit), one run per tree (not in the default set);
* ``make_all``: ``python paper_figures/make_all.py`` (full run) into a temporary directory, wall time.

Writes the tables to stdout and, with ``--write``, to ``benchmarks/results/throughput.md``.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
LOADS = [5000, 6000, 7000, 8000, 9000, 10000, 11500]

_SINGLE = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1] + "/benchmarks")
from skroll.scene import load_scene
scene = load_scene()
if sys.argv[2] == "unit":
    from unit_cost import unit_cost
    t = unit_cost(scene)
    print(json.dumps({"s": t["assembly_s"] + t["factorization_s"] + t["solve_s"]}))
else:
    from skroll.numerics.discretize import discretize
    from skroll.rolling import solve_rolling
    disc = discretize(resolve(scene).geometry)  # the unit has no mesh build either
    t0 = time.perf_counter(); r = solve_rolling(scene, disc=disc); s = time.perf_counter() - t0
    print(json.dumps({"s": s, "F_R": r["rolling"]["rolling_resistance_N"], "iterations": r["solver"]["iterations"]}))
"""

_SWEEP = r"""
import json, sys, time
from skroll.studies.sweep import run_sweep
from skroll.model import resolve
loads = json.loads(sys.argv[1])
t0 = time.perf_counter()
rows = run_sweep(None, {"operation.load": loads}, mode="roll", jobs=1, progress=False)
s = time.perf_counter() - t0
print(json.dumps({"s": s, "F_R": [r["F_R"] for r in rows], "iterations": [r["iterations"] for r in rows]}))
"""


def _run(tree, code, *args, timeout=3600):
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run(
        [sys.executable, "-c", code, *map(str, args)],
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=tree,
    )
    if out.returncode:
        raise RuntimeError(f"{tree}: {out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _wall(tree, command, timeout=7200):
    env = dict(os.environ, PYTHONPATH=str(tree))
    t0 = time.perf_counter()
    out = subprocess.run(command, env=env, capture_output=True, text=True, timeout=timeout, cwd=tree)
    if out.returncode not in (0, 3):  # calibrate: 3 = ran but missed its target
        raise RuntimeError(f"{tree}: {' '.join(map(str, command))}: {out.stderr[-2000:]}")
    return time.perf_counter() - t0


def single(trees, pairs):
    rows = {name: {"solve": [], "unit": [], "ratio": []} for name in trees}
    for _ in range(pairs):
        for name, tree in trees.items():
            solve = _run(tree, _SINGLE, tree, "solve")
            unit = _run(tree, _SINGLE, tree, "unit")
            rows[name]["solve"].append(solve["s"])
            rows[name]["unit"].append(unit["s"])
            rows[name]["ratio"].append(solve["s"] / unit["s"])
            rows[name]["F_R"], rows[name]["iterations"] = solve["F_R"], solve["iterations"]
    lines = [
        "| tree | rolling solve, median (s) | unit, median (s) | ratio of medians | pair ratios | F_R (N) "
        "| iterations |",
        "|---|---:|---:|---:|---|---:|---:|",
    ]
    for name, r in rows.items():
        ms, mu = statistics.median(r["solve"]), statistics.median(r["unit"])
        lines.append(
            f"| {name} | {ms:.3f} | {mu:.3f} | {ms / mu:.2f} | "
            f"{min(r['ratio']):.2f}–{max(r['ratio']):.2f} | {r['F_R']:.6f} | {r['iterations']} |"
        )
    return rows, lines


def sweep(trees, unit, pairs=1):
    """The 7-load sweep in ``pairs`` alternated runs per tree: the median wall time, per point and over the unit."""
    lines = [
        "| tree | 7-load sweep, median (s) | runs (s) | per point (s) | per point / unit | iterations "
        "| F_R at 11.5 kN (N) |",
        "|---|---:|---|---:|---:|---|---:|",
    ]
    out = {name: [] for name in trees}
    for _ in range(pairs):
        for name, tree in trees.items():
            out[name].append(_run(tree, _SWEEP, json.dumps(LOADS)))
    for name, runs in out.items():
        s, r = statistics.median(x["s"] for x in runs), runs[-1]
        per = s / len(LOADS)
        walls = ", ".join(f"{x['s']:.2f}" for x in runs)
        lines.append(
            f"| {name} | {s:.2f} | {walls} | {per:.2f} | {per / unit[name]:.2f} | "
            f"{', '.join(map(str, r['iterations']))} | {r['F_R'][-1]:.6f} |"
        )
    return out, lines


def _calibrate_command(tmp, extra=()):
    return [
        sys.executable,
        "-c",
        "import sys; from skroll.cli import main; sys.exit(main(sys.argv[1:]))",
        "calibrate",
        *extra,
        "--out",
        tmp,
        "--quiet",
    ]


def calibrations(trees, pairs, extra=()):
    """``skroll calibrate [extra]`` in ``pairs`` alternating runs per tree: wall times, fitted values, cost."""
    runs = {name: [] for name in trees}
    for _ in range(pairs):
        for name, tree in trees.items():
            with tempfile.TemporaryDirectory() as tmp:
                s = _wall(tree, _calibrate_command(tmp, extra))
                report = json.loads((Path(tmp) / "calibration.json").read_text())
            iterations = sum(sum(h.get("iterations") or [0]) for h in report["history"])
            runs[name].append(
                {"s": s, "fitted": report["fitted"], "solves": report["solves"], "iterations": iterations}
            )
    first = next(iter(runs.values()))[0]["fitted"]
    lines = [
        "| tree | wall, median (s) | runs (s) | fitted | largest relative difference from the first tree "
        "| evaluations' rolling solves | outer iterations |",
        "|---|---:|---|---|---:|---:|---:|",
    ]
    for name, r in runs.items():
        walls = [x["s"] for x in r]
        fitted = r[0]["fitted"]
        diff = max(abs(x["fitted"][k] / first[k] - 1) for x in r for k in first)
        lines.append(
            f"| {name} | {statistics.median(walls):.1f} | {', '.join(f'{w:.1f}' for w in walls)} | "
            + ", ".join(f"{k.split('.')[1]} = {v:.7g}" for k, v in fitted.items())
            + f" | {diff:.1e} | {r[0]['solves']} | {r[0]['iterations'] or 'not recorded'} |"
        )
    return runs, lines


def walls(trees, what):
    lines = [f"| tree | {what} wall (s) |", "|---|---:|"]
    out = {}
    for name, tree in trees.items():
        with tempfile.TemporaryDirectory() as tmp:
            command = [sys.executable, "paper_figures/make_all.py", "--out", tmp, "--quiet"]
            out[name] = _wall(tree, command)
        lines.append(f"| {name} | {out[name]:.0f} |")
    return out, lines


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default=None, help="a checkout of the code to compare against")
    parser.add_argument("--pairs", type=int, default=7)
    parser.add_argument("--sweep-pairs", type=int, default=1, help="alternated runs of the 7-load sweep per tree")
    parser.add_argument("--cal-pairs", type=int, default=3, help="alternated runs of the default calibration per tree")
    parser.add_argument("--only", action="append", choices=["single", "sweep", "calibrate", "calibrate2", "make_all"])
    parser.add_argument("--write", action="store_true", help="write benchmarks/results/throughput.md")
    args = parser.parse_args()
    trees = ({"before": Path(args.before).resolve()} if args.before else {}) | {"after": ROOT}
    only = args.only or ["single", "sweep", "calibrate", "make_all"]
    text = [
        f"# Throughput\n\n`python benchmarks/throughput.py {' '.join(sys.argv[1:])}` "
        f"({os.cpu_count()} cores; fresh processes, trees alternated)\n"
    ]
    unit = None
    if "single" in only or "sweep" in only:
        rows, lines = single(trees, args.pairs if "single" in only else 1)
        unit = {name: statistics.median(r["unit"]) for name, r in rows.items()}
        if "single" in only:
            text += ["## Default rolling solve against the unit\n", *lines, ""]
    if "sweep" in only:
        title = f"## The 7-load sweep 5–11.5 kN (jobs = 1, {args.sweep_pairs} alternated runs)\n"
        text += [title, *sweep(trees, unit, args.sweep_pairs)[1], ""]
    if "calibrate" in only:
        text += [
            "## calibrate (default fit: ε0 to the band 0.017–0.019 at 6, 8.5, 11.5 kN; "
            f"{args.cal_pairs} alternated runs)\n",
            *calibrations(trees, args.cal_pairs)[1],
            "",
        ]
    if "calibrate2" in only:
        text += [
            "## calibrate --fit epsilon0,viscous_shear_modulus (the paper figures' fit; one run per tree)\n",
            *calibrations(trees, 1, ["--fit", "epsilon0,viscous_shear_modulus"])[1],
            "",
        ]
    if "make_all" in only:
        text += ["## make_all\n", *walls(trees, "make_all")[1], ""]
    report = "\n".join(text)
    print(report)
    if args.write:
        (HERE / "results" / "throughput.md").write_text(report + "\n")


if __name__ == "__main__":
    main()

"""Wall time of an 11-point F2(κ) curve on the default mesh: cold points against warm chains.

    python benchmarks/curve_cost.py [--max 0.05] [--mu MU] [--points 11] [--repeats 3] [--write]

Three ways to solve the same curve (the paper's scene, default mesh, κ from −max to max,
μ = inf and the --mu given), each in a fresh process, alternated ``--repeats`` times because the
machine's speed drifts by 1.5× within minutes:

* ``cold``: every point a cold ``solve_rolling`` (one process, one after the other);
* ``warm chains, jobs 1``: ``skroll.studies.curves.run_curve`` in one process: the chains 0 → +max and
  0 → −max, each point started from the one before (the point 0 solved twice, once per chain);
* ``warm chains, jobs 2``: the same chains in two worker processes (the target: ≤ 30 s on 2 cores);
* ``warm chains of the finite μ alone, jobs 2``: the chains of the --mu curves only (``2f``).

Also the largest difference of F2 between the warm and the cold points (relative to max |F2|).
Writes the table to stdout and, with ``--write``, to ``benchmarks/results/curve_cost.md``.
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
ROOT = HERE.parent

_RUN = r"""
import json, sys, time
from skroll.studies.curves import plan, run_curve
how, kmax, points, mus = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), json.loads(sys.argv[4])
t0 = time.perf_counter()
tasks = plan(None, "longitudinal", kmax, points, mus)[0]
if how == "cold":
    from skroll.rolling import solve_rolling
    rows = []
    for mu, kappa, scene in tasks:
        r = solve_rolling(scene)
        rows.append({"mu": mu, "kappa": kappa, "F2_N": r["traction"]["longitudinal_force_N"],
                     "converged": int(r["converged"]), "iterations": r["solver"]["iterations"]})
elif how == "2f":  # the finite-μ curves alone, their chains on 2 workers
    import math
    from skroll.studies import curves
    tasks, chains, var = plan(None, "longitudinal", kmax, points, mus)
    chains = [c for c in chains if math.isfinite(tasks[c[0]][0])]
    out = {}
    curves._run_locally(chains, [[(tasks[i][2], "roll", None, False) for i in c] for c in chains],
                        lambda i, raw: out.setdefault(i, curves._row(var, *tasks[i][:2], raw)), 2, None)
    rows = [out[i] for i in sorted(out)]
else:
    rows = run_curve(None, "longitudinal", kmax, points, mus, jobs=int(how), progress=False)
s = time.perf_counter() - t0
keys = ("mu", "kappa", "F2_N", "converged", "iterations")
print(json.dumps({"s": s, "rows": [{k: r[k] for k in keys} for r in rows]}))
"""

MODES = {
    "cold": "cold",
    "1": "warm chains, jobs 1",
    "2": "warm chains, jobs 2",
    "2f": "warm chains of the finite μ alone, jobs 2",
}


def _run(how, kmax, points, mus):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run(
        [sys.executable, "-c", _RUN, how, str(kmax), str(points), json.dumps(mus)],
        env=env,
        capture_output=True,
        text=True,
        timeout=3600,
        cwd=ROOT,
    )
    if out.returncode:
        raise RuntimeError(out.stderr[-2000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--max", type=float, default=0.05, help="largest |kappa| (default 0.05)")
    parser.add_argument("--mu", type=float, action="append", default=[], help="finite mu besides inf (repeatable)")
    parser.add_argument("--points", type=int, default=11)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--modes", default=",".join(MODES), help=f"comma-separated, of {', '.join(MODES)}")
    parser.add_argument("--write", action="store_true", help="append the table to benchmarks/results/curve_cost.md")
    args = parser.parse_args(argv)
    modes = [m for m in args.modes.split(",") if m]
    if not modes or any(m not in MODES for m in modes):
        parser.error(f"--modes {args.modes!r}: comma-separated, of {', '.join(MODES)}")
    times = {m: [] for m in modes}
    last = {}
    for k in range(args.repeats):
        for how in modes:  # alternated: the machine drifts
            r = _run(how, args.max, args.points, args.mu)
            times[how].append(r["s"])
            last[how] = r["rows"]
            print(f"[curve_cost] repeat {k + 1}: {MODES[how]} {r['s']:.1f} s", file=sys.stderr, flush=True)
    cold = {(r["mu"], r["kappa"]): r for r in last.get("cold", [])}
    scale = max((abs(r["F2_N"]) for r in cold.values()), default=None)
    lines = [
        f"`python benchmarks/curve_cost.py --max {args.max:g}"
        + "".join(f" --mu {m:g}" for m in args.mu)
        + f" --points {args.points} --repeats {args.repeats} --modes {','.join(modes)}` "
        f"({os.cpu_count()} cores; {time.strftime('%Y-%m-%d %H:%M')} UTC)",
        "",
        "| how | wall, median (s) | all runs (s) | per point (s) | converged | max abs(F2 - F2 cold) / max abs(F2) | "
        "iterations |",
        "|---|---:|---|---:|---:|---:|---|",
    ]
    for how in modes:
        rows = last[how]
        diff = "not run (no cold reference)"
        if scale:
            diff = f"{max(abs(r['F2_N'] - cold[(r['mu'], r['kappa'])]['F2_N']) for r in rows) / scale:.1e}"
        median = statistics.median(times[how])
        lines.append(
            f"| {MODES[how]} | {median:.1f} | {', '.join(f'{t:.1f}' for t in times[how])} | {median / len(rows):.2f} | "
            f"{sum(r['converged'] for r in rows)}/{len(rows)} | {diff} | "
            f"{', '.join(str(r['iterations']) for r in rows)} |"
        )
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write:
        path = HERE / "results" / "curve_cost.md"
        head = "" if path.exists() else "# Cost of a characteristic curve\n\n"
        with open(path, "a", encoding="utf-8") as file:
            file.write(head + text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Scaling of the rolling solve: wall time and peak memory against DOFs, with fitted exponents.

    python benchmarks/scaling.py                 # full study (rungs from ~10k DOFs up, within the caps)
    python benchmarks/scaling.py --quick         # three coarse rungs, smoke test (written to the temp dir)
    python benchmarks/scaling.py --budget 900    # total time budget (s): the largest rungs are dropped first

Writes benchmarks/results/scaling.md and scaling.png (``--out DIR`` elsewhere).

Mesh rungs scale (n_fine, n_radial, n_axial) together, as multiples of (24, 4, 3), from about 10k
DOFs upward.  Each rung is one fresh subprocess, run one at a time, which does

1. the rolling solve of the paper's scene on that mesh (``solve_rolling``; its own wall time, its
   time split and the process's peak memory at its end), then
2. the linear baseline on the same mesh: ``discretize(resolve(scene).geometry).stiffness(G + G*)`` (one stiffness
   assembly), plus the contact penalty over the converged patch (normal and tangential, as the
   rolling matrix has), one ``linear_solver(A)`` (one factorization) and one solve.

Reported: the fitted exponent of time against DOFs (least squares on the logs, over all rungs and
over the top half), the same for the parts, and the ratio rolling solve / (assembly +
factorization + solve).  A rung runs only if its time predicted from the two rungs below (local
exponent) fits the per-run cap (10 min), the memory cap (24 GiB) and what is left of the budget;
the rungs that do not are listed as dropped, with the prediction.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from rolling_studies import emit, fmt, mesh_overrides, short_error, table  # noqa: E402
from speed_vs_error import git_head, machine_note  # noqa: E402

#: (n_fine, n_radial, n_axial) = factor × (24, 4, 3), rounded; DOFs of the half model in the comment
RUNGS = [
    (40, 7, 5),  # ×1.67, 10,224
    (48, 8, 6),  # ×2,    15,309 (the default mesh)
    (60, 10, 7),  # ×2.5,  25,080
    (72, 12, 9),  # ×3,    43,290
    (84, 14, 10),  # ×3.5,  61,875
    (96, 16, 12),  # ×4,    92,157
    (108, 18, 13),  # ×4.5, 120,498
    (120, 20, 15),  # ×5,   166,320
    (144, 24, 18),  # ×6,   272,175
    (156, 26, 20),  # ×6.5, 348,705
    (180, 30, 22),  # ×7.5, 494,109
]
QUICK_RUNGS = [(24, 4, 3), (36, 6, 4), (48, 8, 6)]
RUN_CAP_S = 600.0
MEMORY_CAP_MB = 24 * 1024.0
DEFAULT_BUDGET_S = 1500.0

# the workers import benchmarks/unit_cost.py
WORKER_ENV = {
    **os.environ,
    "PYTHONPATH": os.pathsep.join(
        [os.path.dirname(os.path.abspath(__file__))] + [p for p in [os.environ.get("PYTHONPATH")] if p]
    ),
}

_WORKER = r"""
import json, logging, sys, time
logging.getLogger("skroll").addHandler(logging.NullHandler())
logging.getLogger("skroll").propagate = False
overrides = sys.argv[1:]
from skroll.post import peak_memory_mb
from skroll.scene import load_scene
from skroll.model import resolve
out = {"ok": False}
try:
    scene = load_scene(overrides=overrides)
    from skroll.numerics.linsolve import available_methods
    available_methods()  # import the solver backends (pypardiso: ~0.14 s) before anything is timed
    from skroll.rolling import solve_rolling
    t = time.perf_counter()
    r = solve_rolling(scene)
    elapsed = time.perf_counter() - t
    s = dict(r["solver"]); s.pop("history", None); s.pop("cg_iterations", None)
    out = {"ok": True, "converged": r["converged"], "dofs": r["mesh"]["dofs"], "elements": r["mesh"]["elements"],
           "F_R": r["rolling"]["rolling_resistance_N"], "solver": s, "call_s": elapsed,
           "contact_length_mm": r["contact"].get("length_mm")}
except Exception as exc:
    out = {"ok": False, "error_type": type(exc).__name__, "error": str(exc)}
out["peak_memory_mb"] = peak_memory_mb()
print("ROLLING " + json.dumps(out, default=float), flush=True)
if not out["ok"]:
    sys.exit(0)
del r
try:
    from unit_cost import unit_cost
    base = unit_cost(scene)
except Exception as exc:
    base = {"ok": False, "error_type": type(exc).__name__, "error": str(exc)}
base["peak_memory_mb"] = peak_memory_mb()
print("BASE " + json.dumps(base, default=float), flush=True)
"""


def run_rung(mesh, extra, timeout):
    start = time.perf_counter()
    timed_out = False
    try:
        proc = subprocess.run(
            env=WORKER_ENV,
            args=[sys.executable, "-c", _WORKER, *mesh_overrides(mesh), *extra],
            capture_output=True,
            text=True,
            timeout=timeout,
        )
        stdout, stderr = proc.stdout, proc.stderr
    except subprocess.TimeoutExpired as exc:
        timed_out = True
        stdout = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        stderr = ""
    found = {}
    for line in stdout.splitlines():
        for tag in ("ROLLING", "BASE"):
            if line.startswith(tag + " "):
                found[tag] = json.loads(line[len(tag) + 1 :])
    elapsed = time.perf_counter() - start
    roll = found.get("ROLLING") or {
        "ok": False,
        "error_type": "Timeout" if timed_out else "no output",
        "error": f"killed after {timeout:.0f} s" if timed_out else (stderr.strip().splitlines() or ["?"])[-1],
    }
    base = found.get("BASE") or {
        "ok": False,
        "error_type": "Timeout" if timed_out else "no output",
        "error": "baseline not reached",
    }
    return {"mesh": mesh, "rolling": roll, "base": base, "process_s": elapsed}


def fit(x, y):
    """Least-squares slope and intercept of log y against log x."""
    lx, ly = [math.log(v) for v in x], [math.log(v) for v in y]
    n = len(lx)
    mx, my = sum(lx) / n, sum(ly) / n
    sxx = sum((a - mx) ** 2 for a in lx)
    if n < 2 or sxx == 0:
        return None, None
    slope = sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sxx
    return slope, my - slope * mx


def exponents(dofs, values):
    """(overall, top half) exponents; the top half is the ceil(n/2) largest rungs (at least 2)."""
    pts = [(d, v) for d, v in zip(dofs, values) if v and v > 0]
    if len(pts) < 2:
        return None, None
    overall = fit(*zip(*pts))[0]
    top = pts[-max(2, math.ceil(len(pts) / 2)) :]
    return overall, fit(*zip(*top))[0]


def dofs_of(mesh, extra):
    """DOFs of a rung without solving (mesh only; cheap)."""
    code = (
        "import sys; from skroll.scene import load_scene; from skroll.numerics.mesh import build_mesh; "
        "print(build_mesh(resolve(load_scene(overrides=sys.argv[1:])).geometry).fixed.size)"
    )
    proc = subprocess.run(
        env=WORKER_ENV, args=[sys.executable, "-c", code, *mesh_overrides(mesh), *extra], capture_output=True, text=True
    )
    try:
        return int(proc.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return None


def _log_log(ax, ylabel, title, legend_size):
    """Log-log axes against DOFs, with grid and legend."""
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("DOFs")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=legend_size)


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="three coarse rungs (smoke test)")
    parser.add_argument(
        "--budget",
        type=float,
        default=DEFAULT_BUDGET_S,
        help=f"total time budget in s (default {DEFAULT_BUDGET_S:.0f})",
    )
    parser.add_argument("--cap", type=float, default=RUN_CAP_S, help="per-run cap in s (default 600)")
    parser.add_argument("--set", dest="extra", action="append", default=[], metavar="SECTION.KEY=VALUE")
    parser.add_argument(
        "--out",
        default=None,
        help="directory of scaling.md and scaling.png (default "
        "benchmarks/results, or the temporary directory with --quick)",
    )
    return parser.parse_args()


def predicted_cost(done, nd):
    """(time, peak memory) of a rung of nd DOFs from the two rungs below (local exponent, at least 1)."""
    pred_t = pred_m = None
    if len(done) >= 2:
        (a, b) = done[-2:]
        da, db = a["rolling"]["dofs"], b["rolling"]["dofs"]
        for key in ("t", "m"):
            va = a["process_s"] if key == "t" else a["rolling"]["peak_memory_mb"]
            vb = b["process_s"] if key == "t" else b["rolling"]["peak_memory_mb"]
            k = math.log(vb / va) / math.log(db / da)
            val = vb * (nd / db) ** max(k, 1.0)
            if key == "t":
                pred_t = val
            else:
                pred_m = val
    return pred_t, pred_m


def drop_reason(pred_t, pred_m, left, args):
    """Why a rung predicted to take pred_t s and pred_m MB is not run, or None."""
    if pred_t is not None and pred_t > args.cap:
        return f"predicted {pred_t:.0f} s > the {args.cap:.0f} s cap"
    if pred_m is not None and pred_m > MEMORY_CAP_MB:
        return f"predicted {pred_m / 1024:.1f} GiB > 24 GiB"
    if pred_t is not None and pred_t > left:
        return f"predicted {pred_t:.0f} s > the {max(left, 0):.0f} s left of the {args.budget:.0f} s budget"
    return None


def run_rungs(args, rungs, started):
    """(results, dropped): the rungs run in turn until one is predicted too costly or fails."""
    results, dropped = [], []
    for i, mesh in enumerate(rungs):
        nd = dofs_of(mesh, args.extra)
        pred_t, pred_m = predicted_cost([r for r in results if r["rolling"]["ok"]], nd)
        left = args.budget - (time.perf_counter() - started)
        why = drop_reason(pred_t, pred_m, left, args)
        if why:
            dropped.extend(
                (m, dofs_of(m, args.extra) if m is not mesh else nd, why if m is mesh else "larger than a dropped rung")
                for m in rungs[i:]
            )
            print(f"  dropping {mesh} ({nd} DOFs) and larger: {why}", file=sys.stderr, flush=True)
            break
        print(
            f"  running {mesh} ({nd} DOFs)" + (f", predicted {pred_t:.0f} s, {pred_m:.0f} MB" if pred_t else ""),
            file=sys.stderr,
            flush=True,
        )
        res = run_rung(mesh, args.extra, min(args.cap, max(left, 60.0)))
        res["dofs_predicted"] = nd
        results.append(res)
        ro = res["rolling"]
        print(
            f"    {res['process_s']:.1f} s: "
            + (
                f"rolling {ro['solver']['wall_time_s']:.1f} s, {ro['peak_memory_mb']:.0f} MB"
                if ro["ok"]
                else short_error(ro)
            ),
            file=sys.stderr,
            flush=True,
        )
        if not ro["ok"]:
            rest = rungs[i + 1 :]
            dropped.extend((m, dofs_of(m, args.extra), f"not run: {mesh} failed ({ro['error_type']})") for m in rest)
            break
    return results, dropped


def main():
    args = parse_args()
    rungs = QUICK_RUNGS if args.quick else RUNGS
    started = time.perf_counter()
    machine_before = machine_note()
    results, dropped = run_rungs(args, rungs, started)
    report(args, results, dropped, started, machine_before)


def report_header(args, machine_before):
    return [
        f"# Scaling of the rolling solve{' (quick)' if args.quick else ''}\n",
        f"<!-- Output of `python benchmarks/scaling.py{' --quick' if args.quick else ''}"
        f"{''.join(' --set ' + e for e in args.extra)}` (budget {args.budget:.0f} s, cap {args.cap:.0f} s per run); "
        f"skroll at {git_head()} (the working tree may have differed: other engineers edit skroll/ "
        f"concurrently). Machine: {machine_before}. -->\n",
        "Paper's scene, default solver settings (`solver.linear = auto`), mesh (n_fine, n_radial, n_axial) "
        "scaled together. One fresh subprocess per rung, sequential: the rolling solve first, then on the "
        "same mesh one stiffness assembly K(G + G*) plus the contact penalty, one factorization and one solve "
        "(the *unit*). Rolling wall = the solve's `wall_time_s` (its discretization included); peak memory = "
        "ru_maxrss of the process at the end of the rolling solve.\n",
    ]


def rung_row(r):
    ro, b = r["rolling"], r["base"]
    label = " × ".join(map(str, r["mesh"]))
    if not ro["ok"]:
        return [label, fmt(r.get("dofs_predicted"), ",")] + ["—"] * 13 + [short_error(ro, 50)]
    s, t = ro["solver"], ro["solver"]["timing"]
    other = t["total_s"] - sum(t[k] for k in ("assembly_s", "operators_s", "setup_s", "solve_s", "row_integration_s"))
    unit = unit_s(b) if b["ok"] else None
    return [
        label,
        f"{ro['dofs']:,}",
        fmt(ro["F_R"], ".5g"),
        fmt(s["wall_time_s"], ".1f"),
        fmt(ro["peak_memory_mb"], ".0f"),
        f"{s['iterations']} / {s['factorizations']} / {s['linear_solves']}",
        fmt(t["assembly_s"] + t["operators_s"], ".2f"),
        fmt(t["setup_s"], ".2f"),
        fmt(t["solve_s"], ".2f"),
        fmt(t["row_integration_s"], ".2f"),
        fmt(other, ".2f"),
        b.get("method", "—"),
        fmt(b.get("assembly_s"), ".2f")
        + " + "
        + fmt(b.get("factorization_s"), ".2f")
        + " + "
        + fmt(b.get("solve_s"), ".3f")
        + " = "
        + fmt(unit, ".2f"),
        fmt(None if unit is None else s["wall_time_s"] / unit, ".1f"),
        fmt(None if unit is None else (s["wall_time_s"] - b["discretize_s"]) / unit, ".1f"),
        "converged" if ro["converged"] else "NOT converged",
    ]


def rungs_table(results):
    header = [
        "mesh",
        "DOFs",
        "F_R (N)",
        "rolling wall (s)",
        "peak mem (MB)",
        "iterations / factorizations / RHS",
        "assembly + strain op (s)",
        "factorizations (s)",
        "solves (s)",
        "row integration (s)",
        "other (s)",
        "linear solver",
        "unit: assembly + factorization + solve (s)",
        "rolling / unit",
        "(rolling − discretize) / unit",
        "status",
    ]
    return table(header, [rung_row(r) for r in results])


def unit_s(base):
    """One assembly + factorization + solve of the linear baseline (s)."""
    return base["assembly_s"] + base["factorization_s"] + base["solve_s"]


def exponent_series(ok):
    """(quantity, its value on each rung) whose exponent against DOFs is fitted."""
    tim = lambda key: [r["rolling"]["solver"]["timing"][key] for r in ok]  # noqa: E731
    return [
        ("rolling solve (wall)", [r["rolling"]["solver"]["wall_time_s"] for r in ok]),
        ("peak memory", [r["rolling"]["peak_memory_mb"] for r in ok]),
        ("  factorizations (setup)", tim("setup_s")),
        ("  linear solves (RHS)", tim("solve_s")),
        ("  row integration", tim("row_integration_s")),
        ("  assembly + rolling operators", [a + b for a, b in zip(tim("assembly_s"), tim("operators_s"))]),
        ("unit: assembly + factorization + solve", [unit_s(r["base"]) if r["base"]["ok"] else None for r in ok]),
        ("  one factorization", [r["base"].get("factorization_s") for r in ok]),
        ("  one assembly", [r["base"].get("assembly_s") for r in ok]),
    ]


def fitted_exponents(ok):
    """({quantity: (k overall, k top half)}, the report's lines of the exponents and the targets)."""
    dofs = [r["rolling"]["dofs"] for r in ok]
    fits, frows = {}, []
    for name, vals in exponent_series(ok):
        o, top = exponents(dofs, vals)
        fits[name.strip()] = (o, top)
        frows.append([name, fmt(o, ".2f"), fmt(top, ".2f")])
    ntop = max(2, math.ceil(len(ok) / 2))
    k_all, k_top = fits["rolling solve (wall)"]
    ratios = [r["rolling"]["solver"]["wall_time_s"] / unit_s(r["base"]) for r in ok if r["base"]["ok"]]
    lines = [
        f"\n### fitted exponents (value ∝ DOFs^k, least squares on logs; top half = the {ntop} largest rungs, "
        f"{ok[-ntop]['rolling']['dofs']:,}–{ok[-1]['rolling']['dofs']:,} DOFs)\n",
        table(["quantity", f"k, all {len(ok)} rungs", "k, top half"], frows),
        f"\nTargets: cost no faster than DOFs^1.3 — the rolling solve grows as DOFs^{k_all:.2f} overall and "
        f"DOFs^{k_top:.2f} over the top half: **{'met' if max(k_all, k_top) <= 1.3 else 'missed'}**. "
        f"Rolling solve ≤ 3× the unit — the ratio is {min(ratios):.1f}–{max(ratios):.1f}: "
        f"**{'met' if max(ratios) <= 3 else 'missed'}**."
        if ratios
        else "",
    ]
    return fits, lines


def time_split_line(big):
    """Where the time of the largest rung's rolling solve goes, largest part first."""
    t = big["rolling"]["solver"]["timing"]
    parts = {
        "factorizations": t["setup_s"],
        "linear solves": t["solve_s"],
        "row integration": t["row_integration_s"],
        "assembly + rolling operators": t["assembly_s"] + t["operators_s"],
    }
    parts["other"] = t["total_s"] - sum(parts.values())
    return (
        f"\nWhere the time goes on the largest rung ({big['rolling']['dofs']:,} DOFs, {t['total_s']:.1f} s): "
        + ", ".join(
            f"{k} {v:.1f} s ({100 * v / t['total_s']:.0f} %)" for k, v in sorted(parts.items(), key=lambda kv: -kv[1])
        )
        + "."
    )


def report(args, results, dropped, started, machine_before):
    ok = [r for r in results if r["rolling"]["ok"]]
    lines = report_header(args, machine_before) + [rungs_table(results)]
    if dropped:
        lines.append(
            "\nDropped rungs (largest first to go): "
            + "; ".join(f"{' × '.join(map(str, m))} ({fmt(d, ',')} DOFs): {why}" for m, d, why in dropped)
            + "."
        )
    for r in results:
        if not r["rolling"]["ok"]:
            lines.append(f"\nRung {r['mesh']} failed: {short_error(r['rolling'], 200)}.")
    fits = {}
    if len(ok) >= 2:
        fits, fit_lines = fitted_exponents(ok)
        lines += fit_lines + [time_split_line(ok[-1])]
    lines.append(
        f"\n_{len(results)} rungs run, {time.perf_counter() - started:.0f} s in all. "
        f"Machine at the end: {machine_note()}._"
    )
    for text in lines:
        emit(text)
    outdir = Path(args.out or (Path(tempfile.gettempdir()) / "skroll-benchmarks" if args.quick else HERE / "results"))
    outdir.mkdir(parents=True, exist_ok=True)
    stem = "scaling_quick" if args.quick else "scaling"
    (outdir / f"{stem}.md").write_text("\n".join(lines) + f"\n\n![time and memory against DOFs]({stem}.png)\n")
    if len(ok) >= 2:
        plot(ok, fits, outdir / f"{stem}.png")
    print(f"wrote {outdir / (stem + '.md')}" + (f" and {stem}.png" if len(ok) >= 2 else ""), file=sys.stderr)


def plot(ok, fits, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dofs = [r["rolling"]["dofs"] for r in ok]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 5.2))
    t = lambda key: [r["rolling"]["solver"]["timing"][key] for r in ok]  # noqa: E731
    total = [r["rolling"]["solver"]["wall_time_s"] for r in ok]
    unit = [
        r["base"]["assembly_s"] + r["base"]["factorization_s"] + r["base"]["solve_s"]
        if r["base"]["ok"]
        else float("nan")
        for r in ok
    ]
    k = fits["rolling solve (wall)"][0]
    ax.plot(dofs, total, "o-", lw=2, label=f"rolling solve (k = {k:.2f})")
    ax.plot(dofs, t("setup_s"), "s--", label=f"  factorizations (k = {fits['factorizations (setup)'][0]:.2f})")
    ax.plot(dofs, t("solve_s"), "^--", label=f"  linear solves (k = {fits['linear solves (RHS)'][0]:.2f})")
    ax.plot(dofs, t("row_integration_s"), "v--", label=f"  row integration (k = {fits['row integration'][0]:.2f})")
    ax.plot(
        dofs,
        [a + b for a, b in zip(t("assembly_s"), t("operators_s"))],
        "d--",
        label=f"  assembly + rolling operators (k = {fits['assembly + rolling operators'][0]:.2f})",
    )
    ax.plot(
        dofs,
        unit,
        "kx-",
        label=f"unit: assembly + factorization + solve (k = {fits['unit: assembly + factorization + solve'][0]:.2f})",
    )
    ref = [total[0] * (d / dofs[0]) ** 1.3 for d in dofs]
    ax.plot(dofs, ref, "k:", lw=1, label="DOFs^1.3 (target) from the first rung")
    _log_log(ax, "time (s)", "wall time of the rolling solve and its parts", 7)
    mem = [r["rolling"]["peak_memory_mb"] for r in ok]
    bx.plot(dofs, mem, "o-", label=f"peak memory (k = {fits['peak memory'][0]:.2f})")
    _log_log(bx, "peak resident memory (MB)", "peak memory of the rolling-solve process", 8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()

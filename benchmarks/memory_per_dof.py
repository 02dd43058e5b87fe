"""Peak memory of a static and a rolling solve against DOFs, per linear-solver path: the size guard's fit.

    python benchmarks/memory_per_dof.py             # measure the ladder (~15 min), fit, write the table
    python benchmarks/memory_per_dof.py --fit-only  # refit / re-table from benchmarks/results/memory_per_dof.json
    python benchmarks/memory_per_dof.py --quick     # three small runs, smoke test (written to the temp dir)

Each run is one fresh subprocess, one at a time, that loads the scene (paper's scene, the mesh and
``solver.linear`` of the run), calls ``solve_static`` or ``solve_rolling`` and reports the process's
peak resident memory (``ru_maxrss``, imports included: what the machine must hold). The meshes scale
(n_fine, n_radial, n_axial) together, as multiples of (24, 4, 3); per path the ladder stops where a
run would take too long (AMG and SuperLU are slow, see docs/numerics.md#linear-solver).

The fit, per (mode, method): peak = a + b · DOFs^k (least squares on the relative error), and for
``mesh.quadrature = 3`` an extra c per additional volume quadrature point (from the q = 3 runs).
The coefficients go into ``skroll/checks/size.py`` (``MEMORY_FIT``) by hand; the table then compares
``skroll.checks.size.estimate`` with every measurement, including the shape checks that are not fitted
(full model, plane strain, full revolution, an elongated mesh, Gauss contact points).

Writes benchmarks/results/memory_per_dof.json (raw) and memory_per_dof.md.
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"

SCALED = [(24, 4, 3), (36, 6, 4), (48, 8, 6), (72, 12, 9), (96, 16, 12), (120, 20, 15), (144, 24, 18)]
#: (mode, method) -> the largest rung (index into SCALED) that is still quick on 2 cores
LADDER = {
    ("static", "pardiso"): 6,
    ("roll", "pardiso"): 6,
    ("static", "cholmod"): 3,
    ("roll", "cholmod"): 2,
    ("static", "amg"): 3,
    ("roll", "amg"): 2,
    ("static", "superlu"): 2,
    ("roll", "superlu"): 2,
}
#: (mode, method, mesh, extra overrides): the q = 3 runs (fitted) and the shape checks (not fitted)
EXTRA = [
    ("static", "pardiso", (72, 12, 9), ["mesh.quadrature=3"]),
    ("roll", "pardiso", (72, 12, 9), ["mesh.quadrature=3"]),
    ("roll", "pardiso", (48, 8, 6), ["mesh.half_model=false"]),
    ("roll", "pardiso", (48, 8, 6), ["mesh.half_model=false", "mesh.plane_strain=true"]),
    ("roll", "pardiso", (48, 8, 6), ["mesh.full_revolution=true"]),
    ("roll", "pardiso", (48, 8, 6), ["contact.quadrature=gauss"]),
    ("roll", "pardiso", (240, 8, 6), ["mesh.fine_half_angle=0.9", "mesh.growth=1.02"]),
    ("roll", "pardiso", (48, 24, 18), []),
    ("roll", "auto", (24, 4, 3), []),
]
QUICK = [("static", "pardiso", (24, 4, 3), []), ("roll", "pardiso", (24, 4, 3), []), ("roll", "amg", (24, 4, 3), [])]
TIMEOUT_S = 300.0

_WORKER = r"""
import json, logging, resource, sys, time
logging.getLogger("skroll").addHandler(logging.NullHandler())
logging.getLogger("skroll").propagate = False
mode, overrides = sys.argv[1], sys.argv[2:]
from skroll.scene import load_scene
out = {"ok": False}
try:
    scene = load_scene(overrides=overrides)
    t = time.perf_counter()
    if mode == "roll":
        from skroll.rolling import solve_rolling as solve
    else:
        from skroll.static import solve_static as solve
    r = solve(scene)
    out = {"ok": True, "converged": r["converged"], "dofs": r["mesh"]["dofs"], "elements": r["mesh"]["elements"],
           "linear_method": r["solver"].get("linear_method"), "wall_s": time.perf_counter() - t}
except Exception as exc:
    out = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
out["peak_rss_bytes"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print("RESULT " + json.dumps(out, default=str), flush=True)
"""


def overrides(method, mesh, extra):
    n_fine, n_radial, n_axial = mesh
    return [
        f"mesh.n_fine={n_fine}",
        f"mesh.n_radial={n_radial}",
        f"mesh.n_axial={n_axial}",
        f"solver.linear={method}",
        *extra,
    ]


def measure(mode, method, mesh, extra, timeout=TIMEOUT_S):
    """One fresh process: the solve's DOFs, wall time and the process's peak RSS (bytes)."""
    args = [sys.executable, "-c", _WORKER, mode, *overrides(method, mesh, extra)]
    start = time.perf_counter()
    try:
        proc = subprocess.run(args, capture_output=True, text=True, timeout=timeout)
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
        out = json.loads(lines[-1][7:]) if lines else {"ok": False, "error": proc.stderr.strip()[-300:]}
    except subprocess.TimeoutExpired:
        out = {"ok": False, "error": f"killed after {timeout:.0f} s"}
    out.update(mode=mode, method=method, mesh=list(mesh), extra=list(extra), process_s=time.perf_counter() - start)
    return out


def plan(quick):
    if quick:
        return QUICK
    runs = [(mode, method, SCALED[i], []) for (mode, method), top in LADDER.items() for i in range(top + 1)]
    return runs + EXTRA


def fit_path(dofs, peak):
    """(a, b, k) of peak = a + b · dofs^k, least squares on the relative error; k ≥ 1, a ≥ 0."""
    from scipy.optimize import least_squares

    dofs, peak = np.asarray(dofs, float), np.asarray(peak, float)

    def res(p):
        a, b, k = p
        return (a + b * dofs**k) / peak - 1.0

    best = None
    for k0 in (1.0, 1.1, 1.3):
        sol = least_squares(
            res, [0.8 * peak.min(), peak.max() / dofs.max() ** k0, k0], bounds=([0, 0, 1], [1e11, 1e9, 2])
        )
        if best is None or sol.cost < best.cost:
            best = sol
    return [float(v) for v in best.x]


def fit_all(rows):
    """MEMORY_FIT-shaped dict from the fitted runs (scaled ladder, q = 2) and the per-point term (q = 3)."""
    fits = {}
    for mode, method in LADDER:
        pts = [r for r in rows if r["ok"] and r["mode"] == mode and r["method"] == method and not r["extra"]]
        pts = [r for r in pts if tuple(r["mesh"]) in SCALED]
        if len(pts) >= 3:
            a, b, k = fit_path([r["dofs"] for r in pts], [r["peak_rss_bytes"] for r in pts])
            fits[f"{mode}/{method}"] = {"a": a, "b": b, "k": k, "fitted_up_to_dofs": max(r["dofs"] for r in pts)}
    for mode in ("static", "roll"):
        key = f"{mode}/pardiso"
        q3 = [r for r in rows if r["ok"] and r["mode"] == mode and r["extra"] == ["mesh.quadrature=3"]]
        if key not in fits or not q3:
            continue
        f = fits[key]
        extra_points = [r["elements"] * (27 - 8) for r in q3]
        excess = [r["peak_rss_bytes"] - (f["a"] + f["b"] * r["dofs"] ** f["k"]) for r in q3]
        fits[key]["c_point"] = float(np.dot(extra_points, excess) / np.dot(extra_points, extra_points))
    return fits


def table(rows):
    """The measured-vs-estimated Markdown table, the estimates from skroll.checks.size as it now stands."""
    from skroll.checks.size import estimate
    from skroll.scene import load_scene

    lines = [
        "| mode | solver | mesh | extra | DOFs | wall (s) | measured peak (MB) | estimated (MB) | est / meas "
        "| fitted |",
        "|---|---|---|---|---:|---:|---:|---:|---:|---|",
    ]
    worst = {}
    for r in rows:
        mesh = " × ".join(map(str, r["mesh"]))
        extra = ", ".join(r["extra"]) or "–"
        if not r["ok"]:
            lines.append(f"| {r['mode']} | {r['method']} | {mesh} | {extra} | – | – | {r['error'][:60]} | – | – | – |")
            continue
        scene = load_scene(overrides=overrides(r["method"], r["mesh"], r["extra"]))
        est = estimate(scene, mode=r["mode"])
        assert est.dofs == r["dofs"], (est.dofs, r["dofs"])
        ratio = est.peak_memory_bytes / r["peak_rss_bytes"]
        fitted = tuple(r["mesh"]) in SCALED and (not r["extra"] or r["extra"] == ["mesh.quadrature=3"])
        if fitted and r["method"] != "auto":
            w = worst.setdefault(est.path, [1.0, 1.0])
            w[0], w[1] = min(w[0], ratio), max(w[1], ratio)
        lines.append(
            f"| {r['mode']} | {r['method']} ({est.path}) | {mesh} | {extra} | {r['dofs']:,} | {r['wall_s']:.1f} | "
            f"{r['peak_rss_bytes'] / 1e6:,.0f} | {est.peak_memory_bytes / 1e6:,.0f} | {ratio:.2f} | "
            f"{'yes' if fitted else 'no'} |"
        )
    return lines, worst


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fit-only", action="store_true", help="reuse the raw JSON, do not measure")
    ap.add_argument("--quick", action="store_true", help="three small runs, into the temp dir")
    ap.add_argument("--append", action="store_true", help="keep the runs in the raw JSON, measure only the others")
    args = ap.parse_args()
    out_dir = Path(tempfile.gettempdir()) if args.quick else RESULTS
    raw = out_dir / "memory_per_dof.json"
    if args.fit_only:
        rows = json.loads(raw.read_text())
    else:
        rows = json.loads(raw.read_text()) if args.append and raw.exists() else []
        done = {(r["mode"], r["method"], tuple(r["mesh"]), tuple(r["extra"])) for r in rows}
        for mode, method, mesh, extra in plan(args.quick):
            if (mode, method, mesh, tuple(extra)) in done:
                continue
            r = measure(mode, method, mesh, extra)
            rows.append(r)
            peak = r["peak_rss_bytes"] / 1e6 if r.get("peak_rss_bytes") else float("nan")
            print(
                f"{mode:6} {method:8} {mesh} {extra}: {r.get('dofs')} DOFs, {peak:.0f} MB, "
                f"{r['process_s']:.1f} s {'' if r['ok'] else r['error']}",
                flush=True,
            )
            raw.write_text(json.dumps(rows, indent=1))
    fits = fit_all(rows)
    print("MEMORY_FIT = " + json.dumps(fits, indent=4))
    lines, worst = table(rows)
    md = [
        "# Peak memory per DOF (the size guard's fit)",
        "",
        "<!-- Output of `python benchmarks/memory_per_dof.py`; fresh process per run, one at a time, on a "
        "2-core VM shared with other jobs. Peak = ru_maxrss of the process (imports included). -->",
        "",
        "Fit per path, peak = a + b · DOFs^k (+ c per extra volume point with mesh.quadrature = 3):",
        "",
        "| path | a (MB) | b (bytes) | k | bytes per DOF at 15k / 100k / 300k DOFs | fitted up to DOFs "
        "| c (bytes/point) |",
        "|---|---:|---:|---:|---|---:|---:|",
    ]
    for key, f in fits.items():
        per = " / ".join(f"{(f['a'] + f['b'] * n ** f['k']) / n:,.0f}" for n in (15e3, 1e5, 3e5))
        c = f"{f['c_point']:,.0f}" if "c_point" in f else "–"
        md.append(
            f"| {key} | {f['a'] / 1e6:.0f} | {f['b']:.4g} | {f['k']:.3f} | {per} | {f['fitted_up_to_dofs']:,} | {c} |"
        )
    md += ["", "Measured against `skroll.checks.size.estimate` (the fitted coefficients as committed):", "", *lines, ""]
    md.append(
        "Range of estimated / measured over the fitted runs, per path: "
        + "; ".join(f"{k} {lo:.2f}–{hi:.2f}" for k, (lo, hi) in sorted(worst.items()))
        + "."
    )
    (out_dir / "memory_per_dof.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()

"""Studies of the steady rolling solve: mesh ladder, ε0, hard cases, integrators, timing.

Prints Markdown tables.  Every solve runs in a fresh subprocess, so the peak
memory reported (ru_maxrss) is that run's alone; the runs are sequential.

    python benchmarks/rolling_studies.py                      # all studies
    python benchmarks/rolling_studies.py --only ladder        # one study (repeatable)
    python benchmarks/rolling_studies.py --quick              # coarse variants (a few minutes)
    python benchmarks/rolling_studies.py --set rubber.epsilon0=0.02   # extra overrides for every run

Studies: ladder, epsilon0, hard, integrators, timing (see the docstrings of
the ``study_*`` functions).  The output of a full run is kept in
benchmarks/results/rolling_studies.md.
"""

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time

from skroll.studies.accuracy import richardson as _richardson

DEFAULT_MESH = (48, 8, 6)
COARSE_MESH = (24, 4, 3)
LADDER = [(24, 4, 3), (36, 6, 4), (48, 8, 6), (72, 12, 9), (96, 16, 12)]
LADDER_TIME_LIMIT_S = 600.0  # a rung that takes longer is reported as skipped
TIMING_REPEATS = 7

HARD_CASES = [
    ("ε0 = 1e-3", ["rubber.epsilon0=1e-3"]),
    ("ε0 = 1e-4", ["rubber.epsilon0=1e-4"]),
    ("m = n = 2", ["rubber.flow_exponent_m=2", "rubber.flow_exponent_n=2"]),
    ("φ mesh 4× coarser", "PHI_COARSE"),  # n_fine / 4 of the study's mesh
    ("load 2× (23 kN)", ["operation.load=23000"]),
    ("kn = kt = 2e4", ["contact.normal_penalty=2e4", "contact.tangential_penalty=2e4"]),
    ("flat road (Rd = inf)", ["drum.radius=inf"]),
    ("Rd = 400 mm", ["drum.radius=400"]),
]

EPSILON0 = [0.1, 0.03, 0.01, 0.003, 0.001]

# ---------------------------------------------------------------------------
# worker: one solve in this (fresh) process, a JSON line on stdout
# ---------------------------------------------------------------------------

# the workers import benchmarks/unit_cost.py
WORKER_ENV = {
    **os.environ,
    "PYTHONPATH": os.pathsep.join(
        [os.path.dirname(os.path.abspath(__file__))] + [p for p in [os.environ.get("PYTHONPATH")] if p]
    ),
}

_WORKER = r"""
import json, logging, math, sys, time
logging.getLogger("skroll").addHandler(logging.NullHandler())  # the caller reads flags, not warnings
logging.getLogger("skroll").propagate = False
mode, overrides = sys.argv[1], sys.argv[2:]
t0 = time.perf_counter()
out = {"ok": False}
try:
    from skroll.scene import load_scene
    from skroll.numerics.linsolve import available_methods
    available_methods()  # import the solver backends (pypardiso: ~0.14 s) before anything is timed
    scene = load_scene(overrides=overrides)
    if mode == "roll":
        from skroll.rolling import solve_rolling
        r = solve_rolling(scene)
        s = dict(r["solver"])
        s.pop("history", None)
        s.pop("cg_iterations", None)
        out = {"ok": True, "converged": r["converged"], "mesh": r["mesh"], "approach_mm": r["approach_mm"],
               "load_N": r["load_N"], "rolling": r["rolling"], "solver": s}
    else:  # "base": one assembly + one factorization + one solve of the rolling matrix
        from unit_cost import unit_cost
        out = unit_cost(scene)
except Exception as exc:
    out = {"ok": False, "error_type": type(exc).__name__, "error": str(exc),
           "history_tail": [h for h in getattr(exc, "history", [])[-3:]]}
out["elapsed_s"] = time.perf_counter() - t0
from skroll.post import peak_memory_mb
out["peak_memory_mb"] = peak_memory_mb()
print("RESULT " + json.dumps(out, default=float))
"""


def run(overrides, mode="roll", timeout=None):
    """One solve in a fresh interpreter; returns the worker's dict (never raises)."""
    start = time.perf_counter()
    try:
        proc = subprocess.run(
            env=WORKER_ENV,
            args=[sys.executable, "-c", _WORKER, mode, *overrides],
            capture_output=True,
            text=True,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        return {
            "ok": False,
            "error_type": "Timeout",
            "error": f"killed after {timeout:.0f} s",
            "elapsed_s": time.perf_counter() - start,
        }
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    if not lines:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        return {
            "ok": False,
            "error_type": f"exit {proc.returncode}",
            "error": tail,
            "elapsed_s": time.perf_counter() - start,
        }
    res = json.loads(lines[-1][len("RESULT ") :])
    res["process_s"] = time.perf_counter() - start
    return res


def mesh_overrides(mesh):
    n_fine, n_radial, n_axial = mesh
    return [f"mesh.n_fine={n_fine}", f"mesh.n_radial={n_radial}", f"mesh.n_axial={n_axial}"]


def fmt(v, spec=".4g"):
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return format(v, spec)


def short_error(res, width=90):
    text = f"{res['error_type']}: {res['error']}"
    return (text[: width - 1] + "…" if len(text) > width else text).replace("|", "/")


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def emit(text=""):
    print(text, flush=True)


# ---------------------------------------------------------------------------
# studies
# ---------------------------------------------------------------------------


# the observed order and extrapolated value of three (h, f): one implementation, skroll's (accuracy.py)
richardson = _richardson


def ladder_row(mesh, r, finest):
    label = " × ".join(map(str, mesh))
    if not r["ok"]:
        return [label] + ["—"] * 13 + [short_error(r, 60)]
    ro, s = r["rolling"], r["solver"]
    return [
        label,
        r["mesh"]["dofs"],
        fmt(ro["rolling_resistance_N"], ".5g"),
        fmt(ro["rolling_resistance_drum_N"], ".5g"),
        fmt(ro["energy_out_N"], ".3g"),
        fmt(
            100
            * (ro["rolling_resistance_N"] + ro["energy_out_N"] - ro["rolling_resistance_drum_N"])
            / ro["rolling_resistance_N"],
            "+.3f",
        ),
        fmt(r["approach_mm"], ".5f"),
        s["iterations"],
        s["linear_solves"],
        s["factorizations"],
        fmt(s["wall_time_s"], ".1f"),
        fmt(s["peak_memory_mb"], ".0f"),
        fmt(100 * (ro["rolling_resistance_N"] / finest - 1), "+.3f"),
        fmt(ro["slip_mm_per_rad"], ".5g"),
        "converged" if r["converged"] else "NOT converged",
    ]


LADDER_HEADER = [
    "n_fine × n_radial × n_axial",
    "dofs",
    "F_R (N)",
    "F_R,drum (N)",
    "E_out (N)",
    "energy residual (F_R + E_out − F_R,drum)/F_R (%)",
    "u0 (mm)",
    "iterations",
    "linear solves",
    "factorizations",
    "wall (s)",
    "peak mem (MB)",
    "F_R − finest (%)",
    "slip (mm/rad)",
    "status",
]


def ladder_extrapolation(good):
    """Richardson of F_R and of F_R,drum through the three finest good rungs, and the residual's order."""
    (m1, r1), (m2, r2), (m3, r3) = good[-3:]
    h = [1.0 / m[0] for m in (m1, m2, m3)]
    f = [r["rolling"]["rolling_resistance_N"] for r in (r1, r2, r3)]
    p, f_inf = richardson(h, f)
    names = ", ".join(str(m[0]) for m in (m1, m2, m3))
    if p is None:
        emit(
            f"\nRichardson from n_fine = {names}: F_R = {f[0]:.5g}, {f[1]:.5g}, {f[2]:.5g} N does not "
            "converge monotonically; no extrapolation."
        )
    else:
        emit(f"\nRichardson from n_fine = {names} (h ∝ 1/n_fine): observed order p = {p:.2f}, F_R,∞ = {f_inf:.5g} N.")
        emit(
            "\n"
            + table(
                ["mesh", "F_R − F_R,∞ (%)"],
                [
                    [" × ".join(map(str, m)), fmt(100 * (r["rolling"]["rolling_resistance_N"] / f_inf - 1), "+.3f")]
                    for m, r in good
                ],
            )
        )
    fd = [r["rolling"]["rolling_resistance_drum_N"] for r in (r1, r2, r3)]
    pd, fd_inf = richardson(h, fd)
    if pd is None:
        emit(f"\nF_R,drum = {fd[0]:.5g}, {fd[1]:.5g}, {fd[2]:.5g} N on the same meshes: not monotone.")
    else:
        emit(
            f"\nF_R,drum on the same meshes: observed order {pd:.2f}, F_R,drum,∞ = {fd_inf:.5g} N; "
            f"extrapolated balance (F_R,∞ + E_out − F_R,drum,∞)/F_R,∞ = "
            f"{100 * ((f_inf if p is not None else f[2]) + r3['rolling']['energy_out_N'] - fd_inf) / f[2]:+.3f} %"
            f"{'' if p is not None else ' (F_R of the finest mesh)'}."
        )
    eb = [r["rolling"]["energy_balance_error"] for r in (r1, r2, r3)]
    if all(e > 0 for e in eb) and eb[0] > eb[1] > eb[2]:
        pe = math.log(eb[1] / eb[2]) / math.log(h[1] / h[2])
        emit(f"\nEnergy-balance residual between the two finest meshes falls at order {pe:.2f} in h.")


def study_ladder(quick, extra):
    """Mesh ladder of the default scene (the 96 rung only if it finishes within 10 min)."""
    rungs = LADDER[:3] if quick else LADDER
    rows = []
    for mesh in rungs:
        limit = LADDER_TIME_LIMIT_S if mesh == LADDER[-1] else None
        rows.append((mesh, run(mesh_overrides(mesh) + extra, timeout=limit)))
    good = [(m, r) for m, r in rows if r["ok"]]
    finest = good[-1][1]["rolling"]["rolling_resistance_N"] if good else float("nan")
    emit("### ladder: mesh ladder of the default scene\n")
    emit(table(LADDER_HEADER, [ladder_row(mesh, r, finest) for mesh, r in rows]))
    if len(good) >= 3:
        ladder_extrapolation(good)
    skipped = [m for m, r in rows if not r["ok"] and r.get("error_type") == "Timeout"]
    if skipped:
        emit(f"\nSkipped (over {LADDER_TIME_LIMIT_S:.0f} s): {skipped}")


def study_epsilon0(quick, extra):
    """F_R against the flow law's ε0 on the default mesh."""
    mesh = COARSE_MESH if quick else DEFAULT_MESH
    out = []
    for eps in EPSILON0:
        r = run(mesh_overrides(mesh) + extra + [f"rubber.epsilon0={eps}"])
        if not r["ok"]:
            out.append([eps, short_error(r), "—", "—", "—", "—", fmt(r["elapsed_s"], ".1f")])
            continue
        ro, s = r["rolling"], r["solver"]
        out.append(
            [
                eps,
                fmt(ro["coefficient"], ".5f"),
                fmt(ro["rolling_resistance_N"], ".5g"),
                s["iterations"],
                fmt(ro["max_step_stiffness"], ".3g"),
                fmt(100 * ro["energy_balance_error"], ".3f"),
                fmt(s["wall_time_s"], ".1f"),
            ]
        )
    emit(f"### epsilon0: rubber.epsilon0 on mesh {mesh}\n")
    emit(table(["ε0", "F_R/F1", "F_R (N)", "iterations", "max h·λ", "energy residual (%)", "wall (s)"], out))


def _case_overrides(ov, mesh):
    if ov == "PHI_COARSE":
        return mesh_overrides((max(1, mesh[0] // 4),) + mesh[1:])
    return mesh_overrides(mesh) + ov


def study_hard(quick, extra):
    """The hard cases on the default mesh; exceptions are caught per case."""
    mesh = COARSE_MESH if quick else DEFAULT_MESH
    out = []
    for name, ov in HARD_CASES:
        r = run(_case_overrides(ov, mesh) + extra)
        if not r["ok"]:
            out.append([name, short_error(r), "—", "—", "—", "—", "—", fmt(r["elapsed_s"], ".1f")])
            continue
        ro, s = r["rolling"], r["solver"]
        status = "converged" if r["converged"] else "NOT converged"
        out.append(
            [
                name,
                status,
                s["iterations"],
                fmt(ro["rolling_resistance_N"], ".5g"),
                fmt(ro["coefficient"], ".5f"),
                fmt(100 * ro["energy_balance_error"], ".3f"),
                fmt(ro["max_step_stiffness"], ".3g"),
                fmt(s["wall_time_s"], ".1f"),
            ]
        )
    emit(f"### hard: hard cases on mesh {mesh} (implicit integrator)\n")
    emit(
        table(["case", "status", "iterations", "F_R (N)", "F_R/F1", "energy residual (%)", "max h·λ", "wall (s)"], out)
    )


def study_integrators(quick, extra):
    """rk4 (the paper's) against the implicit ESDIRK4 default."""
    cases = [
        ("default", DEFAULT_MESH, []),
        ("coarse", COARSE_MESH, []),
        ("default, ε0 = 1e-3", DEFAULT_MESH, ["rubber.epsilon0=1e-3"]),
    ]
    if quick:
        cases = [("coarse", COARSE_MESH, []), ("coarse, ε0 = 1e-3", COARSE_MESH, ["rubber.epsilon0=1e-3"])]
    out = []
    for name, mesh, ov in cases:
        ref = None
        for integ in ("implicit", "rk4"):
            r = run(mesh_overrides(mesh) + ov + extra + [f"rolling.integrator={integ}"])
            label = f"{name} {mesh}"
            if not r["ok"]:
                out.append([label, integ, short_error(r, 70), "—", "—", "—", "—", "—", fmt(r["elapsed_s"], ".1f")])
                continue
            ro, s = r["rolling"], r["solver"]
            f = ro["rolling_resistance_N"]
            if integ == "implicit":
                ref = f
            dev = fmt(100 * (f / ref - 1), "+.3f") if ref else "—"
            out.append(
                [
                    label,
                    integ,
                    "converged" if r["converged"] else "NOT converged",
                    fmt(f, ".5g"),
                    dev,
                    fmt(ro["rk4_stability_exceeded"]),
                    fmt(ro["max_step_stiffness"], ".3g"),
                    fmt(s["timing"]["row_integration_s"], ".2f"),
                    fmt(s["wall_time_s"], ".1f"),
                ]
            )
    emit("### integrators: rk4 against implicit (ESDIRK4)\n")
    emit(
        table(
            [
                "case",
                "integrator",
                "status",
                "F_R (N)",
                "vs implicit (%)",
                "rk4 stability exceeded",
                "max h·λ",
                "row integration (s)",
                "total (s)",
            ],
            out,
        )
    )
    emit(
        "\n(rk4 stability exceeded is max h·λ > 2.785 on the final iterate; the implicit integrator "
        "reports it too, as what an rk4 march on the same steps would meet.)"
    )


def timing_spread(rs, bs):
    """The spread of the rolling and baseline times over the alternating pairs, and of their ratio."""
    totals = sorted(x["solver"]["timing"]["total_s"] for x in rs if x["ok"])
    units = sorted(x["assembly_s"] + x["factorization_s"] + x["solve_s"] for x in bs if x["ok"])
    pairs = [
        x["solver"]["timing"]["total_s"] / (y["assembly_s"] + y["factorization_s"] + y["solve_s"])
        for x, y in zip(rs, bs)
        if x["ok"] and y["ok"]
    ]
    emit(
        f"\nOver the {len(pairs)} alternating pairs: rolling {fmt(totals[0], '.3f')}–{fmt(totals[-1], '.3f')} s "
        f"(median {fmt(statistics.median(totals), '.3f')}), baseline {fmt(units[0], '.3f')}–{fmt(units[-1], '.3f')} s "
        f"(median {fmt(statistics.median(units), '.3f')}); ratio of medians "
        f"{statistics.median(totals) / statistics.median(units):.2f}, per pair {min(pairs):.2f}–{max(pairs):.2f}."
    )


def study_timing(quick, extra):
    """Split of the default solve and its cost in units of one assembly + factorization + solve."""
    mesh = COARSE_MESH if quick else DEFAULT_MESH
    # fresh processes, the rolling solve and its baseline alternating: single runs vary by up to
    # 1.5x over minutes on this (shared, virtual) machine, and alternating exposes both to the same
    rs, bs = [], []
    for _ in range(TIMING_REPEATS):
        rs.append(run(mesh_overrides(mesh) + extra))
        bs.append(run(mesh_overrides(mesh) + extra, mode="base"))
    r = min(rs, key=lambda x: x["solver"]["timing"]["total_s"] if x["ok"] else math.inf)
    b = min(bs, key=lambda x: x["assembly_s"] + x["factorization_s"] + x["solve_s"] if x["ok"] else math.inf)
    emit(f"### timing: the rolling solve on mesh {mesh} (fastest of {TIMING_REPEATS} runs each)\n")
    if not (r["ok"] and b["ok"]):
        emit(f"failed: {short_error(r) if not r['ok'] else short_error(b)}")
        return
    t, s = r["solver"]["timing"], r["solver"]
    parts = [
        ("stiffness assembly", t["assembly_s"]),
        ("rolling operators (gradients, contact pattern)", t["operators_s"]),
        ("factorizations (setup)", t["setup_s"]),
        ("linear solves", t["solve_s"]),
        ("row integration", t["row_integration_s"]),
    ]
    other = t["total_s"] - sum(v for _, v in parts)
    parts.append(("other (mesh, contact, Anderson, diagnostics)", other))
    rows = [[k, fmt(v, ".3f"), fmt(100 * v / t["total_s"], ".1f")] for k, v in parts]
    rows.append(["**total**", fmt(t["total_s"], ".3f"), "100"])
    emit(table(["part", "time (s)", "share (%)"], rows))
    unit = b["assembly_s"] + b["factorization_s"] + b["solve_s"]
    emit(
        f"\n{s['iterations']} iterations, {s['factorizations']} factorizations, {s['linear_solves']} linear "
        f"solves (right-hand sides), {r['mesh']['dofs']} dofs."
    )
    emit(
        "\n"
        + table(
            ["linear baseline (same mesh, fresh process)", "time (s)"],
            [
                ["discretize (mesh, bases, contact operators)", fmt(b["discretize_s"], ".3f")],
                ["one stiffness assembly", fmt(b["assembly_s"], ".3f")],
                [f"one factorization ({b['method']})", fmt(b["factorization_s"], ".3f")],
                ["one solve (1 right-hand side)", fmt(b["solve_s"], ".3f")],
                ["assembly + factorization + solve", fmt(unit, ".3f")],
            ],
        )
    )
    emit(
        f"\nRatio rolling solve / (assembly + factorization + solve) = {t['total_s'] / unit:.2f}"
        f" (the rolling total includes its own discretization; without it: "
        f"{(t['total_s'] - b['discretize_s']) / unit:.2f})."
    )
    timing_spread(rs, bs)


STUDIES = {
    "ladder": study_ladder,
    "epsilon0": study_epsilon0,
    "hard": study_hard,
    "integrators": study_integrators,
    "timing": study_timing,
}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", action="append", choices=list(STUDIES), help="run only this study (repeatable)")
    parser.add_argument("--quick", action="store_true", help="coarse variants")
    parser.add_argument("--set", dest="extra", action="append", default=[], metavar="SECTION.KEY=VALUE")
    args = parser.parse_args()
    names = args.only or list(STUDIES)
    start = time.perf_counter()
    emit(f"# rolling studies{' (quick)' if args.quick else ''}\n")
    if args.extra:
        emit(f"extra overrides: {args.extra}\n")
    for name in names:
        t = time.perf_counter()
        STUDIES[name](args.quick, args.extra)
        emit(f"\n_{name}: {time.perf_counter() - t:.0f} s_\n")
    emit(f"_all: {time.perf_counter() - start:.0f} s_")


if __name__ == "__main__":
    main()

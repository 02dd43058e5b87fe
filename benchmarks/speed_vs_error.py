"""Speed against error of the rolling solve: wall time against the relative error of F_R.

    python benchmarks/speed_vs_error.py            # full study (about 10-15 min on 2 cores)
    python benchmarks/speed_vs_error.py --quick    # coarse smoke version (under a minute)

Writes benchmarks/results/speed_vs_error.md and speed_vs_error.png (``--out DIR`` elsewhere;
``--quick`` writes speed_vs_error_quick.* into the temporary directory unless ``--out`` is given,
so that it never overwrites the full study).

Reference.  F_R,∞ is the Richardson extrapolation of F_R from the three finest meshes of the
ladder (n_fine, n_radial, n_axial) = (24,4,3) … (96,16,12), h ∝ 1/n_fine, with the observed order
printed.  If that order is erratic (no monotone convergence, or p outside [0.5, 4], far from what a
trilinear element gives), the study says so, and every run's error is also given against the
finest mesh.

Series (each on the default mesh 48 × 8 × 6 unless stated): the mesh ladder; rolling.integrator
implicit against rk4; mesh.quadrature 2 against 3; solver.linear pardiso, cholmod, amg (amg capped
at 5 min); sector half-angle ±π/4, ±π/3, ±π/2, ±2π/3 (and, if the scene schema has
mesh.full_revolution, the whole periodic ring as the sector reference); half against full model;
plane strain against 3D (a different problem: no lateral bulging, so compared through F_R/F1,
not as an error estimate).  Every row also shows the energy-balance residual
(F_R + E_out − F_R,drum)/F_R, to see whether it tracks the true error.

Every solve runs in a fresh subprocess (the worker of benchmarks/rolling_studies.py), one at a
time, so the peak memory is that run's alone.
"""

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from rolling_studies import emit, fmt, mesh_overrides, richardson, run, short_error, table  # noqa: E402

LADDER = [(24, 4, 3), (36, 6, 4), (48, 8, 6), (72, 12, 9), (96, 16, 12)]
DEFAULT_MESH = (48, 8, 6)
COARSE_MESH = (24, 4, 3)
RUN_CAP_S = 600.0  # any run
AMG_CAP_S = 300.0  # AMG-CG runs
SECTORS = [("±π/4", math.pi / 4), ("±π/3", math.pi / 3), ("±π/2", math.pi / 2), ("±2π/3", 2 * math.pi / 3)]
DEFAULT_HALF_ANGLE = math.pi / 3


def sector_overrides(half_angle):
    return [f"mesh.phi_minus={-half_angle!r}", f"mesh.phi_plus={half_angle!r}"]


def has_full_revolution():
    """Whether the scene schema (as installed now) has mesh.full_revolution; checked at run time."""
    import importlib

    import skroll.scene

    importlib.reload(skroll.scene)  # another engineer may add the field while the study runs
    return "full_revolution" in skroll.scene.SCHEMA["mesh"]


def machine_note():
    threads = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    load = os.getloadavg() if hasattr(os, "getloadavg") else ("?",) * 3
    return (
        f"{platform.node()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"thread variables {threads}, load average {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f}"
    )


def git_head():
    """The checked-out commit, read from .git (no git command); the working tree may differ."""
    git = HERE.parent / ".git"
    try:
        head = (git / "HEAD").read_text().strip()
        if not head.startswith("ref: "):
            return head[:12]
        ref = head[5:]
        if (git / ref).exists():
            return (git / ref).read_text().strip()[:12]
        for line in (git / "packed-refs").read_text().splitlines():
            if line.endswith(" " + ref):
                return line.split()[0][:12]
    except OSError:
        pass
    return "unknown"


class Study:
    """Runs, remembered by a key so that the default run serves every series it belongs to."""

    def __init__(self, extra):
        self.extra = extra
        self.runs = {}
        self.rows = []  # (series, setting, key)

    def solve(self, key, overrides, timeout=RUN_CAP_S):
        if key not in self.runs:
            t = time.perf_counter()
            res = run(overrides + self.extra, timeout=timeout)
            res["overrides"] = overrides
            self.runs[key] = res
            status = (
                f"F_R = {res['rolling']['rolling_resistance_N']:.5g} N, {res['solver']['wall_time_s']:.1f} s"
                if res["ok"]
                else short_error(res, 100)
            )
            print(f"  [{time.perf_counter() - t:6.1f} s] {key}: {status}", file=sys.stderr, flush=True)
        return self.runs[key]

    def add(self, series, setting, key, overrides, timeout=RUN_CAP_S, mesh=None):
        self.solve(key, overrides, timeout)
        self.rows.append((series, setting, key, mesh))


def relerr(f, ref):
    return None if f is None or ref is None else f / ref - 1.0


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick",
        action="store_true",
        help="coarse smoke version: ladder up to 48 × 8 × 6, series on 24 × 4 × 3, no AMG cap beyond 60 s",
    )
    parser.add_argument(
        "--set",
        dest="extra",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="extra override for every run",
    )
    parser.add_argument(
        "--out",
        default=None,
        help="directory of the .md and .png (default benchmarks/results, or the temporary directory with --quick)",
    )
    return parser.parse_args()


def run_series(st, ladder, base_mesh, amg_cap):
    """Solve every series into st; (key of the default run, whether the full revolution was run)."""
    base = mesh_overrides(base_mesh)
    for mesh in ladder:
        st.add("mesh ladder", " × ".join(map(str, mesh)), ("mesh", mesh), mesh_overrides(mesh), mesh=mesh)
    dkey = ("mesh", base_mesh)
    if dkey not in st.runs:
        st.solve(dkey, base)
    st.add("timing noise", "default scene, run again", ("repeat", base_mesh), base + [])

    st.rows.append(("integrator", "implicit (ESDIRK4, default)", dkey, None))
    st.add("integrator", "rk4 (paper)", ("rk4",), base + ["rolling.integrator=rk4"])

    st.rows.append(("quadrature", "2×2×2 (default)", dkey, None))
    st.add("quadrature", "3×3×3", ("q3",), base + ["mesh.quadrature=3"])

    for method in ("pardiso", "cholmod", "amg"):
        st.add(
            "linear solver",
            method,
            ("linear", method),
            base + [f"solver.linear={method}"],
            timeout=amg_cap if method == "amg" else RUN_CAP_S,
        )

    for name, a in SECTORS:
        if a == DEFAULT_HALF_ANGLE:
            st.rows.append(("sector", f"{name} (default)", dkey, None))
        else:
            st.add("sector", name, ("sector", name), base + sector_overrides(a))
    full_rev = has_full_revolution()
    if full_rev:
        st.add("sector", "full revolution (periodic)", ("full_revolution",), base + ["mesh.full_revolution=true"])

    st.rows.append(("half/full model", "half model (default)", dkey, None))
    st.add("half/full model", "full model", ("full",), base + ["mesh.half_model=false"])

    st.rows.append(("plane strain", "3D (default)", dkey, None))
    st.add("plane strain", "plane strain", ("plane",), base + ["mesh.plane_strain=true", "mesh.half_model=false"])
    return dkey, full_rev


def mesh_reference(st, ladder):
    """The ladder's converged runs, their F_R, the Richardson order and F_R,∞, and the finest mesh."""
    good = [(m, st.runs[("mesh", m)]) for m in ladder if st.runs[("mesh", m)]["ok"]]
    F = {m: r["rolling"]["rolling_resistance_N"] for m, r in good}
    p = f_inf = None
    names = ""
    if len(good) >= 3:
        ms = [m for m, _ in good[-3:]]
        names = ", ".join(str(m[0]) for m in ms)
        p, f_inf = richardson([1.0 / m[0] for m in ms], [F[m] for m in ms])
    finest_mesh = good[-1][0] if good else None
    return dict(
        good=good,
        F=F,
        p=p,
        f_inf=f_inf,
        names=names,
        finest_mesh=finest_mesh,
        f_finest=F.get(finest_mesh),
        erratic=p is None or not (0.5 <= p <= 4.0),
    )


def energy_residual(ro):
    """(F_R + E_out − F_R,drum)/F_R, signed."""
    f = ro["rolling_resistance_N"]
    return (f + ro["energy_out_N"] - ro["rolling_resistance_drum_N"]) / f


def reference_paragraphs(ref):
    p, f_inf, f_finest, finest_mesh = ref["p"], ref["f_inf"], ref["f_finest"], ref["finest_mesh"]
    if p is not None:
        lines = [
            f"**Reference.** Richardson extrapolation from n_fine = {ref['names']} (h ∝ 1/n_fine): observed order "
            f"**p = {p:.2f}**, F_R,∞ = {f_inf:.5g} N."
        ]
    else:
        lines = [
            f"**Reference.** F_R on n_fine = {ref['names'] or '(too few meshes)'} does not converge monotonically: "
            f"no Richardson extrapolation; errors are against the finest mesh only."
        ]
    if ref["erratic"]:
        fin = " × ".join(map(str, finest_mesh)) if finest_mesh else "—"
        if p is None:
            lines.append(
                f"\nThe convergence is **erratic, not asymptotic** (no monotone convergence), so every row "
                f"is compared with the finest mesh {fin} (F_R = {fmt(f_finest, '.5g')} N)."
            )
        else:
            lines.append(
                f"\nThe order is **erratic, not asymptotic** (p = {p:.2f}; trilinear elements would give "
                f"about 1–2): the extrapolation is not trustworthy beyond the size of the last difference, "
                f"so every row also shows the error against the finest mesh {fin} "
                f"(F_R = {fmt(f_finest, '.5g')} N). The two references differ by "
                f"{100 * (f_finest / f_inf - 1):+.3f} %."
            )
    return lines


def series_row(series, setting, r, is_plane, ref, default_run):
    """(row of the main table, (e_ref, e_fin, resid)) of one run; plane strain is compared through F_R/F1."""
    ro, s = r["rolling"], r["solver"]
    f = ro["rolling_resistance_N"]
    resid = energy_residual(ro)
    e_ref = None if is_plane else relerr(f, ref["f_inf"])
    e_fin = None if is_plane else relerr(f, ref["f_finest"])
    f_default, coef_default = default_run
    d_def = relerr(ro["coefficient"], coef_default) if is_plane else relerr(f, f_default)
    row = [
        series,
        setting,
        r["mesh"]["dofs"],
        fmt(f, ".5g"),
        fmt(ro["coefficient"], ".5f"),
        fmt(None if e_ref is None else 100 * e_ref, "+.3f"),
        fmt(None if e_fin is None else 100 * e_fin, "+.3f"),
        fmt(None if d_def is None else 100 * d_def, "+.3f") + (" (F_R/F1)" if is_plane else ""),
        fmt(100 * resid, "+.3f"),
        fmt(s["wall_time_s"], ".1f"),
        fmt(s["peak_memory_mb"], ".0f"),
        f"{s['iterations']} / {s['factorizations']}",
        "converged" if r["converged"] else "NOT converged",
    ]
    return row, (e_ref, e_fin, resid)


def main_table(st, dkey, ref, default_run, base_mesh):
    """(lines of the main table and its note, the plot's points)."""
    header = [
        "series",
        "setting",
        "DOFs",
        "F_R (N)",
        "F_R/F1",
        "error vs F_R,∞ (%)",
        "error vs finest (%)",
        "Δ vs default run (%)",
        "energy residual (%)",
        "wall (s)",
        "peak mem (MB)",
        "iterations / factorizations",
        "status",
    ]
    rows, points = [], []
    for series, setting, key, _ in st.rows:
        r = st.runs[key]
        if not r["ok"]:
            rows.append([series, setting] + ["—"] * 8 + [fmt(r.get("elapsed_s"), ".0f"), "—", short_error(r, 70)])
            continue
        is_plane = series == "plane strain" and key != dkey
        row, (e_ref, e_fin, resid) = series_row(series, setting, r, is_plane, ref, default_run)
        rows.append(row)
        if not is_plane and series != "timing noise" and (key != dkey or series == "mesh ladder"):
            points.append((series, setting, r["solver"]["wall_time_s"], e_ref, e_fin, resid))
    lines = [
        table(header, rows),
        "\nΔ vs default run: against the default scene on the same mesh "
        f"({' × '.join(map(str, base_mesh))}), i.e. what the setting itself changes. Energy residual: "
        "(F_R + E_out − F_R,drum)/F_R, signed (skroll's `energy_balance_error` is its absolute value).",
    ]
    return lines, points


def sector_row(setting, r, sref_f):
    if not r["ok"]:
        return [setting] + ["—"] * 6 + [short_error(r, 60)]
    ro = r["rolling"]
    f = ro["rolling_resistance_N"]
    return [
        setting,
        r["mesh"]["dofs"],
        fmt(f, ".5g"),
        fmt(ro["energy_out_N"], ".3g"),
        fmt(f + ro["energy_out_N"], ".5g"),
        fmt(ro["rolling_resistance_drum_N"], ".5g"),
        fmt(None if sref_f is None else 100 * (f / sref_f - 1), "+.3f"),
        fmt(r["solver"]["wall_time_s"], ".1f"),
    ]


def sector_section(st, full_rev):
    """Truncation of each sector against the full revolution (or, without it, the widest sector)."""
    sector_keys = [(setting, key) for series, setting, key, _ in st.rows if series == "sector"]
    sref_key = ("full_revolution",) if full_rev else ("sector", SECTORS[-1][0])
    sref = st.runs.get(sref_key)
    sref_f = sref["rolling"]["rolling_resistance_N"] if sref and sref["ok"] else None
    header = [
        "sector",
        "DOFs",
        "F_R (N)",
        "E_out (N)",
        "F_R + E_out (N)",
        "F_R,drum (N)",
        f"F_R vs {'full revolution' if full_rev else '±2π/3'} (%)",
        "wall (s)",
    ]
    lines = [
        f"\n### sector: truncation against the {'full revolution' if full_rev else 'widest sector (±2π/3)'}\n",
        table(header, [sector_row(setting, st.runs[key], sref_f) for setting, key in sector_keys]),
    ]
    sec_ok = [(setting, st.runs[key]) for setting, key in sector_keys if key != sref_key and st.runs[key]["ok"]]
    if sref_f and sec_ok:
        errs = [
            (
                setting,
                r["rolling"]["rolling_resistance_N"] / sref_f - 1,
                (r["rolling"]["rolling_resistance_N"] + r["rolling"]["energy_out_N"]) / sref_f - 1,
            )
            for setting, r in sec_ok
        ]
        worst = max(errs, key=lambda e: abs(e[1]))
        lines.append(
            f"\nEvery sector is within {100 * abs(worst[1]):.3f} % of the "
            f"{'full revolution' if full_rev else 'widest sector'} in F_R (worst {worst[0]}); F_R + E_out is off by "
            + ", ".join(f"{100 * e[2]:+.3f} % ({e[0].split(' (')[0]})" for e in errs)
            + ". The sectors' meshes differ outside the fine zone (elements grow by mesh.growth toward the sector "
            "ends, so a wider sector has more DOFs): differences this small mix truncation with that mesh change "
            "and need not be monotone in the half-angle."
        )
    if not full_rev:
        lines.append(
            "\n`mesh.full_revolution` is not in skroll.scene.SCHEMA at the time of this run: no periodic "
            "360° reference; the widest sector stands in for it."
        )
    return lines


def plane_strain_note(st, coef_default):
    pr = st.runs[("plane",)]
    if not (pr["ok"] and coef_default):
        return []
    return [
        f"\n**Plane strain** (one element layer, u3 = 0, full width): F_R/F1 = {pr['rolling']['coefficient']:.5f} "
        f"against {coef_default:.5f} in 3D ({100 * (pr['rolling']['coefficient'] / coef_default - 1):+.1f} %). "
        "This is a different problem (no lateral bulging of the rubber, a stiffer section), not an "
        "estimate of the 3D model's error, so it is left out of the error columns and the plot."
    ]


def residual_ladder_table(ref):
    f_inf, f_finest = ref["f_inf"], ref["f_finest"]
    rows = []
    for m, r in ref["good"]:
        f = r["rolling"]["rolling_resistance_N"]
        resid = energy_residual(r["rolling"])
        rows.append(
            [
                " × ".join(map(str, m)),
                fmt(100 * resid, "+.3f"),
                fmt(None if f_inf is None else 100 * relerr(f, f_inf), "+.3f"),
                fmt(100 * relerr(f, f_finest), "+.3f"),
                fmt(None if f_inf is None or f == f_inf else abs(resid) / abs(relerr(f, f_inf)), ".3g"),
            ]
        )
    header = [
        "mesh",
        "energy residual (%)",
        "error vs F_R,∞ (%)",
        "error vs finest (%)",
        "abs(residual) / abs(error vs F_R,∞)",
    ]
    return table(header, rows)


def residual_ladder_note(ref):
    """Whether residual and error fall together on the ladder; None with fewer than two rungs."""
    good = ref["good"]
    if len(good) < 2:
        return None
    res = [abs(energy_residual(r["rolling"])) for _, r in good]
    f_ref = ref["f_inf"] if ref["f_inf"] is not None else ref["f_finest"]
    errs = [abs(relerr(ref["F"][m], f_ref)) for m, _ in good]
    mono_res = all(a > b for a, b in zip(res, res[1:]))
    mono_err = all(a > b for a, b in zip(errs, errs[1:]))
    return (
        f"On the ladder the absolute residual {'falls' if mono_res else 'does not fall'} monotonically "
        f"({', '.join(f'{100 * v:.2f}' for v in res)} %); the absolute error "
        f"{'does' if mono_err else 'does not'} "
        f"({', '.join(f'{100 * v:.3f}' for v in errs)} %); the residual is "
        f"{min(res[i] / errs[i] for i in range(len(res)) if errs[i] > 0):.2g}–"
        f"{max(res[i] / errs[i] for i in range(len(res)) if errs[i] > 0):.2g}× the error where both are "
        "non-zero."
    )


def residual_spread(st, dkey, f_default):
    """On the default mesh: what each setting changes in the residual against what it changes in F_R."""
    dres = st.runs[dkey]
    if not dres["ok"]:
        return []
    d_resid = energy_residual(dres["rolling"])
    spread = []
    for series, setting, key, _ in st.rows:
        r = st.runs[key]
        if key == dkey or not r["ok"] or series in ("mesh ladder", "plane strain", "timing noise"):
            continue
        resid = energy_residual(r["rolling"])
        spread.append(
            (
                f"{series}: {setting}",
                100 * (resid - d_resid),
                100 * relerr(r["rolling"]["rolling_resistance_N"], f_default),
            )
        )
    if not spread:
        return []
    return [
        "\nOn the default mesh, change of the residual against the change of F_R that each setting makes:\n",
        table(
            ["setting", "Δ residual (points of %)", "Δ F_R (%)"], [[n, f"{a:+.3f}", f"{b:+.3f}"] for n, a, b in spread]
        ),
    ]


def residual_section(st, dkey, ref, f_default):
    lines = ["\n### does the energy-balance residual track the true error?\n", residual_ladder_table(ref)]
    note = residual_ladder_note(ref)
    lines += residual_spread(st, dkey, f_default)
    if note is not None:
        lines.append("\n" + note)
    lines.append(
        "\nThe residual compares F_R (dissipation) with F_R,drum (the traction power at the drum); F_R,drum "
        "converges only at first order (adhesion stress singular at the contact exit), so the residual "
        "measures mostly F_R,drum's error, not F_R's."
    )
    return lines


def main():
    args = parse_args()
    quick = args.quick
    ladder = LADDER[:3] if quick else LADDER
    base_mesh = COARSE_MESH if quick else DEFAULT_MESH
    started = time.perf_counter()
    machine_before = machine_note()
    st = Study(args.extra)
    dkey, full_rev = run_series(st, ladder, base_mesh, 60.0 if quick else AMG_CAP_S)
    ref = mesh_reference(st, ladder)
    dres = st.runs[dkey]
    f_default = dres["rolling"]["rolling_resistance_N"] if dres["ok"] else None
    coef_default = dres["rolling"]["coefficient"] if dres["ok"] else None

    lines = [
        f"# Speed against error of the rolling solve{' (quick)' if quick else ''}\n",
        f"<!-- Output of `python benchmarks/speed_vs_error.py{' --quick' if quick else ''}"
        f"{''.join(' --set ' + e for e in args.extra)}`; skroll at {git_head()} (the working tree may "
        f"have differed: other engineers edit skroll/ concurrently). Machine: {machine_before}. -->\n",
        "Paper's scene (11.5 kN, 60 km/h, Rd = 1000 mm, ε0 = 0.01). One solve per fresh subprocess, "
        "sequential. Wall = the solve's own `wall_time_s` (discretization included, imports and result "
        "post-processing excluded).\n",
        *reference_paragraphs(ref),
        "",
    ]
    table_lines, points = main_table(st, dkey, ref, (f_default, coef_default), base_mesh)
    lines += table_lines
    lines += sector_section(st, full_rev)
    lines += plane_strain_note(st, coef_default)
    lines += residual_section(st, dkey, ref, f_default)
    elapsed = time.perf_counter() - started
    lines.append(f"\n_{len(st.runs)} solves, {elapsed:.0f} s in all. Machine at the end: {machine_note()}._")
    for text in lines:
        emit(text)

    import tempfile

    outdir = Path(args.out or (Path(tempfile.gettempdir()) / "skroll-benchmarks" if quick else HERE / "results"))
    outdir.mkdir(parents=True, exist_ok=True)
    stem = "speed_vs_error_quick" if quick else "speed_vs_error"
    (outdir / f"{stem}.md").write_text("\n".join(lines) + "\n\n![wall time against error](" + stem + ".png)\n")
    plot(points, outdir / f"{stem}.png", ref["p"], ref["f_inf"] is not None, ref["erratic"], ref["finest_mesh"])
    print(f"wrote {outdir / (stem + '.md')} and {stem}.png", file=sys.stderr)


def plot_error_panel(ax, idx, title, points, styles, erratic):
    """Wall time against |error| for each series; idx 1: error vs F_R,∞, 2: vs the finest mesh."""
    import matplotlib.ticker

    for s, (marker, color) in styles.items():
        pts = [(pt[2 + idx], pt[2], pt[1]) for pt in points if pt[0] == s and pt[2 + idx] not in (None, 0.0)]
        if not pts:
            continue
        xs = [abs(e) * 100 for e, _, _ in pts]
        ys = [t for _, t, _ in pts]
        ax.plot(
            xs,
            ys,
            marker=marker,
            color=color,
            ls="-" if s == "mesh ladder" else "none",
            label=s,
            ms=7,
            alpha=0.85,
        )
        for x, y, (_, _, lab) in zip(xs, ys, pts):
            ax.annotate(lab.split(" (")[0], (x, y), textcoords="offset points", xytext=(4, 3), fontsize=7, color=color)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("|relative error of F_R| (%)")
    ax.set_ylabel("wall time of the rolling solve (s)")
    ax.set_title(title + (" — order erratic" if erratic and idx == 1 else ""), fontsize=10)
    ax.grid(True, which="both", alpha=0.3)


def plot_residual_panel(ax, points, styles, have_ref):
    """|energy residual| against |error| for each series, with the line residual = error."""
    col = 3 if have_ref else 4
    for s, (marker, color) in styles.items():
        pts = [(abs(pt[col]) * 100, abs(pt[5]) * 100) for pt in points if pt[0] == s and pt[col] not in (None, 0.0)]
        if pts:
            ax.plot(*zip(*pts), marker=marker, color=color, ls="none", label=s, ms=7, alpha=0.85)
    lim = [1e-3, 20]
    ax.plot(lim, lim, "k:", lw=1, label="residual = error")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("|relative error of F_R| (%) vs " + ("F_R,∞" if have_ref else "the finest mesh"))
    ax.set_ylabel("|energy-balance residual| (%)")
    ax.set_title("does the energy residual track the true error?", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)


def plot(points, path, p, have_ref, erratic, finest_mesh):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = list(dict.fromkeys(s for s, *_ in points))
    markers = dict(zip(series, "os^Dvph*<>"))
    colors = dict(zip(series, plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    styles = {s: (markers[s], colors[s]) for s in series}
    fig, axes = plt.subplots(1, 3, figsize=(17, 5.6))
    panels = [
        (1, f"error vs Richardson F_R,∞ (p = {p:.2f})" if have_ref else "error vs Richardson (none)"),
        (2, "error vs finest mesh " + (" × ".join(map(str, finest_mesh)) if finest_mesh else "")),
    ]
    for ax, (idx, title) in zip(axes[:2], panels):
        plot_error_panel(ax, idx, title, points, styles, erratic)
    axes[1].legend(fontsize=8)
    plot_residual_panel(axes[2], points, styles, have_ref)
    fig.suptitle(
        "skroll rolling solve: wall time against the error of F_R (zero errors not drawn; the default "
        "scene is the ladder's default-mesh point, the other series show their non-default settings)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()

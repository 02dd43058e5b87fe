"""Regenerate every result of the paper (docs/model.md §7) with one command:

    python paper_figures/make_all.py            # full: default mesh, 3–4 min on the shared 2 cores
    python paper_figures/make_all.py --smoke    # coarse mesh, few points (what the tests run)

Steps: (1) ``skroll calibrate --fit epsilon0,viscous_shear_modulus``: ε0 and G* fitted so that the
drum's F_R/F1 at 6, 8.5 and 11.5 kN lies in the paper's measured band 0.017–0.019 (ε0 alone cannot
reach it at the light loads, and the paper calls its material values approximate, to be refined
when tuning: benchmarks/results/calibration_parameters.md); (2) fig3, fig4, fig5 and drum_radius on
the calibrated scene; fig. 5 also on the computed-band fit (the paper's G* = 3.2 MPa with the ε0
fitted to the paper's computed band 0.015–0.018: ``UNCALIBRATED``, tuned too, to the paper's
computation) and on the shipped rubber (the paper's G* with skroll's default ε0 = 0.01), fig. 3's
rolling case also on the computed-band fit (quoted, not drawn); ``--uncalibrated`` skips the
calibration and runs the figures on the scene as given; (3) paper_figures/REPRODUCTION.md, a table with one row per
result of docs/model.md §7 whose numbers come from this run, except the F_R∞/F_R candidates, read from
the committed benchmarks/results/ratio_study.json (``python benchmarks/ratio_study.py``; the page
names its commit and date), and summary.json.  Every solve's quality gate is in the CSVs (``trusted``)
and the figures (open markers); the page counts the untrusted ones.  Outputs go to paper_figures/output/ (``--out DIR``); the per-point sweep directories
under OUT/runs/ make a rerun solve only what changed.  Every step runs on one pool of worker
processes, the figure steps overlapped (each queues its solves while the ones before still solve),
and a scene two figures share is solved once (``common.SOLVED``): benchmarks/results/make_all_time.md.
"""

import argparse
import concurrent.futures as cf
import json
import math
import os
import platform
import re
import subprocess
import sys
import threading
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

from skroll.output import write_json, write_text_atomic  # noqa: E402
from skroll.scene import as_scene  # noqa: E402
from skroll.studies.calibrate import calibrate, write_outputs  # noqa: E402  (common put the repo on sys.path)
from skroll.studies.processes import process_pool  # noqa: E402

COMMAND = "python paper_figures/make_all.py"
CAL_LOADS = [6000.0, 8500.0, 11500.0]
SMOKE_CAL_LOADS = [11500.0]  # one load: the smoke run checks the plumbing, not the fit
CAL_FIT = ("epsilon0", "viscous_shear_modulus")
#: the "uncalibrated" rubber, tuned too: the paper's G* with the ε0 of the widest margin inside the paper's
#: *computed* band 0.015–0.018 (named "computed-band fit" on the page and in the figures)
UNCALIBRATED = {"rubber.epsilon0": 0.003578, "rubber.viscous_shear_modulus": 3.2}
UNCALIBRATED_SOURCE = (
    "benchmarks/results/calibration_parameters.md, default mesh: with G* = 3.2 MPa the ε0 of the widest margin "
    "inside 0.015–0.018 at 5–11.5 kN"
)
#: the name of UNCALIBRATED on the page
REF = "computed-band fit"
RATIO_STUDY = common.REPO / "benchmarks" / "results" / "ratio_study.json"
CAL_PARAMETERS = common.REPO / "benchmarks" / "results" / "calibration_parameters.md"


def main(
    smoke=False, out_dir=common.DEFAULT_OUT, scene=None, jobs=None, calibrated=True, quiet=False, reproduction=None
):
    """Run calibration and all figure scripts; write REPRODUCTION.md and summary.json; return the data.

    Every step runs on one pool of worker processes (``jobs``, default one per calibration load and
    at least one per core), started once, and a scene that two figures share is solved once
    (``common.SOLVED``).  jobs = 1 solves everything in this process.

    reproduction : path of REPRODUCTION.md (default: paper_figures/REPRODUCTION.md for a full run
        into the default output directory, else OUT/REPRODUCTION.md).
    """
    workers = jobs or max(os.cpu_count() or 1, len(CAL_LOADS))
    common.SOLVED.clear()  # a second run in this process solves again (or reads its output back)
    if workers == 1:
        return _run(smoke, out_dir, scene, jobs, calibrated, quiet, reproduction)
    with process_pool(workers) as pool:
        common.EXECUTOR = pool
        try:
            return _run(smoke, out_dir, scene, jobs, calibrated, quiet, reproduction, pool)
        finally:
            common.EXECUTOR = None


def _run(smoke, out_dir, scene, jobs, calibrated, quiet, reproduction, executor=None):
    """The body of :func:`main`, the solves on executor (None: each step its own pool or this process)."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    base = common.base_scene(scene, smoke)
    data = {"command": COMMAND + (" --smoke" if smoke else ""), "smoke": smoke}
    reference = shipped = None
    if calibrated:
        reference, shipped = as_scene(base, UNCALIBRATED), base
        data["uncalibrated"] = {"overrides": UNCALIBRATED, "source": UNCALIBRATED_SOURCE}
        base = _calibrate_step(base, data, smoke, out_dir, jobs, quiet, executor)
        key = (round(base["rubber"]["epsilon0"], 6), round(base["rubber"]["viscous_shear_modulus"], 6))
        common.RUBBER_NAMES.setdefault(key, "calibrated to the measured band (make_all)")
    common.STATS.update(points=0, solved=0, shared=0, rolling_solve_times_s=[])
    steps = {
        name: (module.main, {"smoke": smoke, "out_dir": out_dir, "scene": base, "jobs": jobs, "quiet": quiet})
        for name, module in (("fig3", fig3), ("fig4", fig4), ("fig5", fig5), ("drum_radius", drum_radius))
    }
    for name in ("fig3", "fig5"):
        steps[name][1]["reference"] = reference
    steps["fig5"][1]["shipped"] = shipped
    results, timings = _overlapped(steps) if executor is not None else _in_turn(steps)
    data.update(results)
    if RATIO_STUDY.is_file():
        data["ratio_study"] = json.loads(RATIO_STUDY.read_text())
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


def _calibrate_step(base, data, smoke, out_dir, jobs, quiet, executor):
    """Step 1: fit ε0 and G* (``CAL_FIT``) at ``CAL_LOADS``; puts its report in data["calibration"] and
    returns the calibrated scene."""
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
        executor=executor,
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
    return report["scene"]


def _in_turn(steps):
    """({name: main(**kwargs)}, {name: seconds}) of the steps {name: (main, kwargs)}, one after another."""
    results, timings = {}, {}
    for name, (main, kwargs) in steps.items():
        t = time.perf_counter()
        results[name] = main(**kwargs)
        timings[name] = time.perf_counter() - t
    return results, timings


def _overlapped(steps):
    """As :func:`_in_turn`, but each step in its own thread, so that its solves queue on the pool while
    the steps before still solve (a step's last chains share the cores with the next step's first);
    a step starts once the one before has claimed its scenes (``common.run_step``), so the same step
    solves a shared scene every run.  The timings are each step's span, start to end: they overlap."""
    lock, started, futures = threading.Lock(), {}, {}
    with cf.ThreadPoolExecutor(len(steps)) as threads:
        for name, (main, kwargs) in steps.items():
            claimed = threading.Event()
            started[name] = time.perf_counter()
            futures[name] = threads.submit(_timed, common.run_step, lock, claimed, main, **kwargs)
            claimed.wait()
        done = {name: f.result() for name, f in futures.items()}
    results = {name: r for name, (r, _) in done.items()}
    return results, {name: end - started[name] for name, (_, end) in done.items()}


def _timed(fn, *args, **kwargs):
    return fn(*args, **kwargs), time.perf_counter()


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


def _pct_signed(x):
    return f"{100 * x:+.2f} %"


def _both(cal, uncal, fmt):
    """'calibrated X; computed-band fit Y' (or the one value without a reference run)."""
    if uncal is None:
        return fmt(cal)
    return f"calibrated {fmt(cal)}; {REF} {fmt(uncal)}"


def _three(f5, fmt, part=lambda x: x):
    """_both, and '; shipped ε0 = 0.01 Z' when fig. 5 ran the shipped rubber too (part: what fmt gets)."""
    u5, sh = f5.get("reference"), f5.get("shipped")
    text = _both(part(f5), part(u5) if u5 else None, fmt)
    return text + (f"; shipped ε0 = {sh['rubber']['epsilon0']:g} {fmt(part(sh))}" if sh else "")


def _edge(points):
    return ", ".join(f"{r:.2f} at {x:+.1f} mm" for x, r in points)


def _zones(zones):
    """Where a Coulomb solve slides: the lines with a transition and the x2 range, from the slip zones."""
    sliding = [z for z in zones or [] if z.get("transition_x2_mm") is not None]
    if not sliding:
        return "no point slides"
    lo = min(z["transition_x2_mm"] for z in sliding)
    hi = max(z["exit_x2_mm"] for z in sliding)
    return (
        f"{len(sliding)} of {len(zones)} tread lines slide, each only at its outlet end, from x2 = {lo:.1f} mm "
        f"to the exit at {hi:.1f} mm"
    )


def _git(*args):
    """The stripped output of ``git args`` in the repository (raises OSError / SubprocessError)."""
    out = subprocess.run(["git", *args], cwd=common.REPO, capture_output=True, text=True, check=True, timeout=10)
    return out.stdout.strip()


def _provenance(study):
    """'commit X of DATE, N commits before this tree; not rerun by make_all' (git permitting)."""
    commit = study["commit"]
    try:
        date, behind = _git("log", "-1", "--format=%cs", commit), _git("rev-list", "--count", f"{commit}..HEAD")
    except (OSError, subprocess.SubprocessError):
        return f"commit {commit}, not rerun by make_all"
    return f"commit {commit} of {date}, {behind} commits before this tree; not rerun by make_all"


def _file_provenance(path, script):
    """'written by `script`, committed at X on DATE, not rerun by make_all' of a committed result file."""
    try:
        commit, date = _git("log", "-1", "--format=%h %cs", "--", str(path)).split()
    except (OSError, subprocess.SubprocessError, ValueError):
        return f"written by `{script}`, not rerun by make_all"
    return f"written by `{script}`, committed at {commit} on {date}, not rerun by make_all"


def _cal_parameters():
    return _file_provenance(CAL_PARAMETERS, "python benchmarks/calibration_parameters.py")


def _ratio_study_text(study):
    """The F_R∞/F_R row's measured candidates, from benchmarks/results/ratio_study.json."""
    by = {v["key"]: v for v in study["variants"]}
    ok = [v for v in study["variants"] if "ratio" in v]
    parts = []
    d = by["default"]
    parts.append(f"{d['label']}: {d['ratio']:.3f}")
    for v in ok:
        if v["key"] == "default":
            continue
        ref = by[v["compared_with"]]
        against = "" if ref["key"] == "default" else f" against {ref['label']}"
        parts.append(f"{v['label']}: {v['ratio']:.3f} ({v['ratio'] - ref['ratio']:+.3f}{against})")
    parts.append(
        f"F_R from the stress power ∫σ:ε̇ (the paper's formula) instead of ∫S:ė^v: {d['ratio_stress_power']:.3f} "
        f"({d['ratio_stress_power'] - d['ratio']:+.3f})"
    )
    failed = [v for v in study["variants"] if "error" in v]
    for v in failed:
        stiff = re.search(r"max h·λ = ([0-9.]+)", v["error"])
        why = f"RK4 beyond its stability limit, max h·λ = {stiff.group(1)}" if stiff else v["diagnosis"].split(":")[0]
        parts.append(f"{v['label']}: no result ({why})")
    ratios = [v["ratio"] for v in ok] + [d["ratio_stress_power"]]
    toward = min(ratios)
    return "; ".join(parts), min(ratios), max(ratios), toward


def _pressure_row(data, ctx):
    """Row 1 of REPRODUCTION.md: peak pressure toward the inlet: the converged central-section measures."""
    f3, mesh, scene, u3, flag = (ctx[k] for k in ("f3", "mesh", "scene", "u3", "flag"))
    r, s, rf = f3["rolling"], f3["static"], f3["rolling_finer"]
    change_peak = rf["central_peak_pressure_MPa"] / r["central_peak_pressure_MPa"] - 1
    change_centroid = rf["pressure_centroid_x2_mm"] / r["pressure_centroid_x2_mm"] - 1
    change_patch = rf["patch_peak_pressure_MPa"] / r["patch_peak_pressure_MPa"] - 1
    moved = r["pressure_centroid_x2_mm"] < s["pressure_centroid_x2_mm"]
    if u3:
        moved = moved and u3["pressure_centroid_x2_mm"] < s["pressure_centroid_x2_mm"]
    converged = [
        name
        for name, change in (("the central peak", change_peak), ("the pressure centroid", change_centroid))
        if abs(change) < 0.01
    ]
    half_width = 0.5 * scene["tire"]["tread_width"]
    corner = abs(r["patch_peak_x3_mm"]) > 0.9 * half_width
    where_patch = "at the tread corner" if corner else "at"
    return _row(
        "Rolling (60 km/h, 11.5 kN) moves the peak pressure toward the inlet, compared with the immovable tire "
        "on a flat plate (fig. 3)",
        "toward the inlet",
        "central section x3 = 0: "
        + _both(
            r,
            u3,
            lambda m: (
                f"peak {m['central_peak_pressure_MPa']:.3f} MPa at x2 = {m['central_peak_x2_mm']:.1f} mm, "
                f"pressure centroid {m['pressure_centroid_x2_mm']:.2f} mm"
            ),
        )
        + f" rolling; static on the flat plate peak {s['central_peak_pressure_MPa']:.3f} MPa, centroid "
        f"{round(s['pressure_centroid_x2_mm'], 2) + 0.0:.2f} mm. On the next finer mesh ({f3['finer_mesh']}) the central peak "
        f"changes by {_pct_signed(change_peak)}, the centroid by {_pct_signed(change_centroid)}; the patch maximum "
        f"({r['patch_peak_pressure_MPa']:.3f} MPa {where_patch} x3 = {r['patch_peak_x3_mm']:.1f} mm) by "
        f"{_pct_signed(change_patch)}",
        f"python paper_figures/fig3.py{flag}",
        mesh,
        (
            "Agrees: the rolling centroid lies on the inlet side of the static one"
            + (" with either parameter set." if u3 else ".")
            if moved
            else "Disagrees: the rolling pressure centroid is not on the inlet side."
        )
        + (
            f" Quoted: {' and '.join(converged)}, which change by less than 1 % under refinement."
            if converged
            else " Neither central measure is converged to 1 % on this mesh."
        )
        + (
            " The patch maximum sits at the corner of the trapezoid section, a corner singularity of the contact "
            "pressure, and grows under refinement: no converged number."
            if corner and change_patch > 0.01
            else ""
        ),
    )


def _adhesion_row(data, ctx):
    """Row 2 of REPRODUCTION.md: adhesion at inlet and outlet, point by point, against μ = 1 and 0.8 (both
    Coulomb solves of this run's fig3)."""
    f3, mesh, u3, flag = (ctx[k] for k in ("f3", "mesh", "u3", "flag"))
    r, mu, low = f3["rolling"], f3["rolling_mu"], f3.get("rolling_mu_low")
    slides = f"μ = {mu['mu']:g}: {_zones(mu['slip_zones'])} ({_pct(mu['sliding_fraction'] or 0.0)} of the patch)"
    if low:
        slides += f"; μ = {low['mu']:g}: {_zones(low['slip_zones'])} ({_pct(low['sliding_fraction'] or 0.0)})"
    exit_ratio = max(x for _, x in r["outlet_edge"])
    inlet_ratio = max(x for _, x in r["inlet_edge"])
    slid = (mu["sliding_fraction"] or 0.0) > 0 or (low is not None and (low["sliding_fraction"] or 0) > 0)
    return _row(
        "Circumferential adhesion stress at the inlet and outlet is of the same order as the pressure there (fig. 3)",
        "same order; sliding likely at inlet and outlet",
        f"local abs(p_t2)/p_n at the first {len(r['inlet_edge'])} contact points of the central line "
        f"{_edge(r['inlet_edge'])}; at the last {len(r['outlet_edge'])} {_edge(r['outlet_edge'])}"
        + (f" ({REF}: outlet {_edge(u3['outlet_edge'])})" if u3 else "")
        + f". With Coulomb friction, {slides}; F_R {mu['F_R']:.2f} N against {r['F_R']:.2f} N in adhesion",
        f"python paper_figures/fig3.py{flag}",
        mesh,
        f"At the outlet the ratio reaches {exit_ratio:.2f}"
        + (" (above 1: more than rubber on steel can carry)" if exit_ratio > 1 else "")
        + (
            ", and a Coulomb solve with μ = 0.8–1.0 slides there: same order, as the paper says"
            if slid
            else f", below μ = {min(common.MU_LINES):g}: nothing slides on this mesh"
        )
        + f"; at the inlet it stays at most {inlet_ratio:.2f}, "
        + ("below μ, and nothing slides there" if inlet_ratio < min(common.MU_LINES) else "reaching μ")
        + ", so the paper's inlet sliding is not found. The adhesion edge values are point values at a stick "
        "singularity and depend on the mesh; the sliding zone of the Coulomb solve is the physical statement.",
    )


def _footprint_row(data, ctx):
    """Row 3 of REPRODUCTION.md: static footprint vs pressure mat."""
    f3, mesh, flag = (ctx[k] for k in ("f3", "mesh", "flag"))
    s = f3["static"]
    return _row(
        "The computed static footprint (immovable tire, flat plate, 11.5 kN) matched a pressure-mat measurement",
        "matched the measurement (no numbers given)",
        f"central peak {s['central_peak_pressure_MPa']:.3f} MPa, contact length {s['contact_length_mm']:.1f} mm, "
        f"width {s['contact_width_mm']:.1f} mm, u0 = {s['approach_mm']:.3f} mm; central profile × width carries "
        f"{s['profile_load_estimate_N'] / s['load_N']:.3f} of the load; on the drum the central peak is "
        f"{f3['static_drum']['central_peak_pressure_MPa']:.3f} MPa (curve 3d of fig. 3, not in the paper; the flat plate is the paper's curve 3, its curve 4 the mat)",
        f"python paper_figures/fig3.py{flag}",
        mesh,
        "Not comparable: the paper gives no measured numbers and skroll has no mat data; the profile is smooth, "
        "symmetric and carries the load exactly (load control).",
    )


def _speed_row(data, ctx):
    """Row 4 of REPRODUCTION.md: speed: an assumption, and what heating adds."""
    f4, mesh, flag = (ctx[k] for k in ("f4", "mesh", "flag"))
    rise = max(f4["speed_rise"].values())
    speeds = sorted({x["speed_kmh"] for x in f4["rows"]})
    loads4 = sorted({x["load_N"] for x in f4["rows"]})
    hot = f4.get("hot") or []
    hot_text, hot_sentence = "", ""
    if hot:
        a, b = hot[0], hot[-1]
        hot_text = (
            f"; self-heated (steady, default [thermal]) at {f4['hot_load_N'] / 1000:g} kN: F_R "
            + ", ".join(f"{h['F_R_hot_N']:.1f}" for h in hot)
            + " N at "
            + ", ".join(f"{h['speed_kmh']:g}" for h in hot)
            + f" km/h (cold {a['F_R_cold_N']:.1f} N), peak temperature {a['peak_temperature_C']:.0f} → "
            f"{b['peak_temperature_C']:.0f} °C"
        )
        trend = "falls" if b["F_R_hot_N"] < a["F_R_hot_N"] else "rises"
        hot_sentence = (
            f" With self-heating the temperature rises with the power P = F_R·V and F_R {trend} with speed, by "
            f"{_pct(abs(b['F_R_hot_N'] / a['F_R_hot_N'] - 1))} from {a['speed_kmh']:g} to {b['speed_kmh']:g} km/h: "
            "heating makes F_R speed-dependent, in the direction opposite to the measured rise (with the generic WLF "
            "constants, not the compound's)."
        )
    return _row(
        f"F_R almost independent of speed from {speeds[0]:g} to {speeds[-1]:g} km/h (fig. 4)",
        "measured rise < 10 %",
        f"cold: rise {_pct(rise)} at every load ({', '.join(f'{v / 1000:g}' for v in loads4)} kN){hot_text}",
        f"python paper_figures/fig4.py{flag}",
        mesh,
        "Not a prediction: speed independence is an assumption of the model, as of the paper's (B ∝ ω, so B/ω and "
        "with it the steady flow law do not depend on the speed); only ω and P scale with it." + hot_sentence,
    )


def _straight_line_row(data, ctx):
    """Row 5 of REPRODUCTION.md: straight line, tested by the log–log slope (R² does not test it)."""
    f5, mesh, flag, loads5 = (ctx[k] for k in ("f5", "mesh", "flag", "loads5"))
    fit = f5["fits"].get("F_R_drum_N", {})
    slope = fit.get("loglog_slope", math.nan)
    shipped = f5.get("shipped")

    def line(fits):
        g = fits.get("F_R_drum_N", {})
        return (
            f"F_R = {g.get('slope', math.nan):.5f}·F1 {g.get('intercept_N', math.nan):+.1f} N, "
            f"R² = {g.get('r2', math.nan):.4f}"
        )

    def loglog(fits):
        return f"{fits.get('F_R_drum_N', {}).get('loglog_slope', math.nan):.2f}"

    def rise(rows):
        c = [x["coefficient_drum"] for x in rows]
        return c[-1] / c[0] - 1

    sentence = (
        f"Calibrated: close to proportional, log–log slope {slope:.2f} (F_R/F1 rises by {_pct(rise(f5['rows']))} "
        "over the loads); the straight-line fit has a negative intercept. R² does not test this (every set here "
        "has R² > 0.999); the slope does"
        if abs(slope - 1) <= 0.1
        else f"Curved for the calibrated set: log–log slope {slope:.2f}; R² does not show it, the slope does"
    )
    if shipped:
        s_slope = shipped["fits"]["F_R_drum_N"]["loglog_slope"]
        sentence += (
            f". The shipped ε0 = {shipped['rubber']['epsilon0']:g} gives slope {s_slope:.2f}: F_R/F1 rises by "
            f"{_pct(rise(shipped['rows']))} from {loads5[0] / 1000:g} to {loads5[-1] / 1000:g} kN, far from a line "
            "through the origin; the paper's near-straight line holds only for the tuned ε0."
        )
    else:
        sentence += "."
    return _row(
        "F_R against F1 is close to a straight line (fig. 5)",
        "close to a straight line",
        f"linear fit on the drum, {loads5[0] / 1000:g}–{loads5[-1] / 1000:g} kN: "
        + _three(f5, line, lambda x: x["fits"])
        + ". Log–log slope d ln F_R/d ln F1 on the drum (1: F_R ∝ F1): "
        + _three(f5, loglog, lambda x: x["fits"]),
        f"python paper_figures/fig5.py{flag}",
        mesh,
        sentence,
    )


def _band_row(data, ctx):
    """Row 6 of REPRODUCTION.md: coefficient band."""
    f5, mesh, u5, flag, cal, loads5 = (ctx[k] for k in ("f5", "mesh", "u5", "flag", "cal", "loads5"))
    coeffs = [x["coefficient_drum"] for x in f5["rows"]]
    mlo, mhi = common.PAPER["measured_band"]
    clo, chi = common.PAPER["computed_band"]
    cal_loads = set(cal["loads_N"]) if cal else set()

    def band(rows_):
        c = [x["coefficient_drum"] for x in rows_]
        n_in = sum(mlo - 5e-5 <= v <= mhi + 5e-5 for v in c)
        return f"{min(c):.4f}–{max(c):.4f} ({n_in} of {len(c)} loads in the measured band at 4 digits)"

    uc = [x["coefficient_drum"] for x in u5["rows"]] if u5 else []
    outside = [x["load_N"] for x in f5["rows"] if not mlo <= round(x["coefficient_drum"], 4) <= mhi]
    below = max((mlo - c for c in coeffs), default=0.0)
    return _row(
        "F_R/F1 on the 1000 mm drum (fig. 5)",
        f"measured {mlo}–{mhi}, computed {clo}–{chi}: the paper's computed values lie below its measurements",
        f"over {loads5[0] / 1000:g}–{loads5[-1] / 1000:g} kN: "
        + _three(f5, band, lambda x: x["rows"])
        + (
            ". The calibrated parameters were fitted to the measured band at "
            + ", ".join(f"{v / 1000:g}" for v in sorted(cal_loads))
            + " kN; loads outside the measured band (calibrated, 4 digits): "
            + (", ".join(f"{v / 1000:g}" for v in outside) + " kN" if outside else "none")
            if cal
            else ""
        ),
        f"python paper_figures/fig5.py{flag}",
        mesh,
        (
            "Calibrated: fitted to the measured band, so in it at the fitted loads by construction, not a prediction"
            + (f"; below it at the other loads by at most {below:.4f}" if below > 0 else "")
            + ". The paper's computed values lie below its measurements; "
            + ("the calibrated ones do not" if below <= 0.0005 else f"the calibrated ones too, by up to {below:.4f}")
            + f". {REF} (the paper's G*, ε0 fitted to the paper's computed band {clo}–{chi}, so tuned too): "
            f"{min(uc):.4f}–{max(uc):.4f}"
            + (", below the measured band like the paper's computation." if max(uc) < mlo else ".")
            + _shipped_band(f5.get("shipped"), (clo, chi))
            if cal and uc
            else "Uncalibrated: compare with the paper's computed band."
        ),
    )


def _shipped_band(shipped, computed):
    """The band sentence's part on the shipped rubber (skroll's default ε0), if fig. 5 ran it."""
    if not shipped:
        return ""
    c = [x["coefficient_drum"] for x in shipped["rows"]]
    n_in = sum(computed[0] - 5e-5 <= v <= computed[1] + 5e-5 for v in c)
    return (
        f" The shipped ε0 = {shipped['rubber']['epsilon0']:g} (not tuned): {min(c):.4f}–{max(c):.4f}, "
        f"{n_in} of {len(c)} loads in the paper's computed band."
    )


def _flat_road_row(data, ctx):
    """Row 7 of REPRODUCTION.md: flat-road ratio, and the study of the gap."""
    f5, mesh, flag, study, where, q, loads5 = (ctx[k] for k in ("f5", "mesh", "flag", "study", "where", "q", "loads5"))
    ratios = [x["flat_over_drum"] for x in f5["rows"]]
    study_text, study_sentence = "", ""
    if study:
        text, lo_r, hi_r, toward = _ratio_study_text(study)
        study_text = (
            f". Candidate explanations, each measured at {study['load_N'] / 1000:g} kN on the calibrated scene unless "
            f"named (`{study['command']}`, {_provenance(study)}, `{_rel(RATIO_STUDY.with_suffix('.md'), where)}`; "
            "in brackets the change against the default unless named): " + text
        )
        study_sentence = (
            f" None of the candidates closes the gap: over all of them the ratio stays within {lo_r:.3f}–{hi_r:.3f}; "
            f"the closest to the paper, {toward:.3f}, is still {toward - 0.75:.3f} above 0.75. The gap is not "
            "explained by the element, the integrator, the formula for F_R, the sector, friction or the rubber "
            "parameters (the calibrated pair, the shipped ε0 = 0.01, and G* = 3.2, 4, 5 MPa each with the ε0 fitted "
            "to the paper's computed band: the G* = 4 and 5 pairs lie in the computed band, G* = 5 below the "
            f"measured one: benchmarks/results/calibration_parameters.md, {_cal_parameters()}); its cause is not "
            "identified."
        )
    return _row(
        "Flat-road correction F_R∞/F_R at Rd = 1000 mm (fig. 5, drum_radius)",
        f"≈ {common.PAPER['flat_over_drum']} (Clark √(Rd/(Rd+R0)) = {f5['clark_ratio']:.3f})",
        f"at {loads5[-1] / 1000:g} kN: "
        + _three(f5, lambda v: f"{v:.3f}", lambda x: x["rows"][-1]["flat_over_drum"])
        + f" (calibrated {min(ratios):.3f}–{max(ratios):.3f} over the loads)"
        + study_text,
        f"python paper_figures/fig5.py{flag}; " + (study["command"] if study else ""),
        mesh,
        (
            f"Disagrees: between the paper's 0.75 and Clark's {f5['clark_ratio']:.2f}; the drum's curvature raises "
            "F_R more than Clark's geometric correction predicts but less than the paper reports."
            if 0.78 < q < f5["clark_ratio"]
            else "Agrees with the paper within 0.03."
            if abs(q - 0.75) <= 0.03
            else "Differs from both the paper and Clark's correction."
        )
        + study_sentence,
    )


def _drum_radius_row(data, ctx):
    """Row 8 of REPRODUCTION.md: drum radius."""
    fd, mesh, flag = (ctx[k] for k in ("fd", "mesh", "flag"))
    frs = [x["F_R_N"] for x in fd["rows"]]
    radii = [x["drum_radius_mm"] for x in fd["rows"]]
    falls = all(a > b for a, b in zip(frs, frs[1:]))
    return _row(
        "F_R decreases as the drum radius grows (drum_radius)",
        "decreases",
        "calibrated: F_R = "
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


def _compression_row(data, ctx):
    """Row 9 of REPRODUCTION.md: compression."""
    f5, mesh, u5, flag, loads5 = (ctx[k] for k in ("f5", "mesh", "u5", "flag", "loads5"))
    comp = f5["max_compression_fraction"]
    return _row(
        "Compression u0 at the largest load within 8 % of the rubber thickness",
        "≤ 8 %",
        f"at {loads5[-1] / 1000:g} kN on the drum: "
        + _both(comp, u5["max_compression_fraction"] if u5 else None, _pct),
        f"python paper_figures/fig5.py{flag}",
        mesh,
        "Agrees: small strains, as the model assumes." if comp <= 0.08 else "Exceeds the paper's working range.",
    )


def _calibration_row(data, ctx):
    """Row 10 of REPRODUCTION.md: calibration: what was fitted to what."""
    cal = ctx["cal"]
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
        bnd = cal["target"].get("band")
        goal = f"the measured band {bnd[0]:g}–{bnd[1]:g}" if bnd else "the measured coefficient"
        un = data["uncalibrated"]
        return _row(
            f"Calibration: {' and '.join(symbol[k] for k in cal['fitted'])} fitted to {goal} of F_R/F1 on the drum "
            "at " + ", ".join(f"{v / 1000:g}" for v in cal["loads_N"]) + " kN (ε0 is not given by the paper; its "
            "material values are approximate, to be refined when tuning)",
            "ε0 not given; G* = 3.2 MPa approximate; measured F_R/F1 0.017–0.019",
            f"{fitted}; F_R/F1 = "
            + ", ".join(f"{x['coefficient']:.4f}" for x in cal["rows"])
            + " at "
            + ", ".join(f"{x['load_N'] / 1000:g}" for x in cal["rows"])
            + " kN; rms ln distance outside the band "
            f"{cal['residual_rms']:.3f}; "
            + ", ".join(f"d ln F_R/d ln {symbol[k]} = {v:+.3f}" for k, v in cal["sensitivity"].items())
            + (f"; Jacobian condition {cal['jacobian_condition']:.3g}" if len(cal["fitted"]) > 1 else "")
            + f". The {REF} (uncalibrated in name only) = the paper's G* = "
            f"{un['overrides']['rubber.viscous_shear_modulus']:g} MPa with ε0 = {un['overrides']['rubber.epsilon0']:g}, "
            f"fitted to the paper's computed band, not to a measurement ({un['source']}; {_cal_parameters()})",
            cal["command"],
            cal_mesh(cal),
            (
                "Met at every calibration load; any point inside the band has zero residual, so the fit stops at the "
                "first such pair it reaches: one point of a valley of equally good (ε0, G*) pairs, not a measured "
                "value. With the paper's G* = 3.2 MPa no ε0 reaches the band at the light loads (F_R has a maximum "
                "over ε0: `python benchmarks/calibration_parameters.py`). ε0 and B/ω enter nearly only as their "
                "ratio (sensitivities of opposite sign)."
                if cal["residual_max"] < 0.01
                else "Not met: the largest F_R/F1 met during the fit was "
                + ", ".join(f"{c:.4f}" for c in _best_coefficients(cal))
                + " at those loads."
            ),
        )


def _cost_row(data, ctx):
    """Row 11 of REPRODUCTION.md: accuracy and cost."""
    f5, mesh, smoke, q = (ctx[k] for k in ("f5", "mesh", "smoke", "q"))
    ebe = [x["energy_balance_error_drum"] for x in f5["rows"]] + [x["energy_balance_error_flat"] for x in f5["rows"]]
    times = data["points"]["rolling_solve_times_s"]
    return _row(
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
            "the paper's F_R∞/F_R."
        ),
    )


def _row(result, paper, skroll, command, mesh_text, sentence):
    """One line of the REPRODUCTION.md table."""
    return f"| {result} | {paper} | {skroll} | `{command}` | {mesh_text} | {sentence} |"


#: the table's rows, in order: each computes its numbers from make_all's data (None: no row)
ROWS = (
    _pressure_row,
    _adhesion_row,
    _footprint_row,
    _speed_row,
    _straight_line_row,
    _band_row,
    _flat_road_row,
    _drum_radius_row,
    _compression_row,
    _calibration_row,
    _cost_row,
)


def _context(data, where):
    """What the rows share: the figures' data, the reference (uncalibrated) runs, the studies read."""
    smoke = data["smoke"]
    f3, f5 = data["fig3"], data["fig5"]
    return {
        "smoke": smoke,
        "flag": " --smoke" if smoke else "",
        "f3": f3,
        "f4": data["fig4"],
        "f5": f5,
        "fd": data["drum_radius"],
        "mesh": f3["mesh"],
        "scene": f3["scene"],
        "u5": f5.get("reference"),
        "u3": f3.get("rolling_reference"),
        "study": data.get("ratio_study"),
        "cal": data.get("calibration"),
        "q": f5["flat_over_drum_at_max_load"],
        "loads5": [x["load_N"] for x in f5["rows"]],
        "where": where,
    }


def reproduction_markdown(data, where):
    """The REPRODUCTION.md text: one row per docs/model.md §7 result, every number taken from data."""
    ctx = _context(data, where)
    rows = [text for text in (make(data, ctx) for make in ROWS) if text is not None]
    return _page(data, ctx, rows)


def _gates(data):
    """[(figure, point, trusted)] of every solve the figures draw, from their quality gates."""
    f3, f4, f5, fd = (data[k] for k in ("fig3", "fig4", "fig5", "drum_radius"))
    out = [("fig3", case, t) for case, (t, _) in f3.get("quality", {}).items() if case != "finer"]
    out += [("fig4", f"cold {r['load_N'] / 1000:g} kN", r["trusted"]) for r in f4["rows"] if r["speed_kmh"] == 30.0]
    out += [("fig4", f"hot {h['speed_kmh']:g} km/h", h["trusted"]) for h in f4.get("hot") or []]
    for name, part in (("calibrated", f5), (REF, f5.get("reference")), ("shipped", f5.get("shipped"))):
        for r in (part or {}).get("rows", []):
            for where in ("drum", "flat"):
                out.append(("fig5", f"{name} {r['load_N'] / 1000:g} kN {where}", r[f"trusted_{where}"]))
    out += [("drum_radius", f"Rd = {r['drum_radius_mm']:g} mm", r["trusted"]) for r in fd["rows"]]
    return out


def _quality_line(data):
    """The page's line on the quality gate: how many drawn solves are trusted, which are not."""
    gates = _gates(data)
    bad = [f"{fig} {point}" for fig, point, t in gates if not t]
    return (
        f"\nQuality gate (each solve's `quality`; `trusted` column in every CSV, open markers in every figure): "
        f"{len(gates) - len(bad)} of {len(gates)} drawn solves trusted"
        + (f"; not trusted: {', '.join(bad)}.\n" if bad else ".\n")
    )


def _page(data, ctx, rows):
    """The page around the table: how it was made, the scene, the figures (the template)."""
    f3, f4, f5, fd, mesh, scene, cal, study, where, smoke = (
        ctx[k] for k in ("f3", "f4", "f5", "fd", "mesh", "scene", "cal", "study", "where", "smoke")
    )

    figs = "\n".join(f"- `{_rel(d['png'], where)}` (data `{_rel(d['csv'], where)}`)" for d in (f3, f4, f5, fd))
    cal_line = ""
    if cal:
        cal_line = (
            f"\nCalibrated scene: `{_rel(cal['scene_file'], where)}` (`skroll roll "
            f"{_rel(cal['scene_file'], where)}`); the figures use it. The {REF} (called uncalibrated before, "
            "but tuned too): the paper's scene with "
            f"G* = {data['uncalibrated']['overrides']['rubber.viscous_shear_modulus']:g} MPa and "
            f"ε0 = {data['uncalibrated']['overrides']['rubber.epsilon0']:g}, the ε0 fitted to the paper's computed "
            "band 0.015–0.018. Shipped: the paper's scene as skroll ships it (G* = 3.2 MPa, ε0 = 0.01, not tuned). "
            "Fig. 5 draws all three sets; fig. 3 draws the calibrated set only (its rolling case on the "
            f"{REF} is solved and quoted below); figs. 4 and drum_radius the calibrated set.\n"
        )
    study_line = ""
    if study:
        study_line = (
            f"\nThe F_R∞/F_R candidates are read from `{_rel(RATIO_STUDY, where)}`, written by `{study['command']}` "
            f"at {_provenance(study)}: its numbers are of that tree. Every other number, the μ = 0.8 sliding share "
            "included, is from this run.\n"
        )
    return f"""# Reproduction of Belkin & Semenov (2016) with skroll

Generated by `{data["command"]}` — do not edit: every number below comes from that run
({"SMOKE run on the coarse mesh: a check of the tooling, not a result" if smoke else "full run"};
{data["machine"]["cpus"]} cores, Python {data["machine"]["python"]}; this invocation took {data["wall_time_s"]:.0f} s and
solved {data["points"]["solved"]} of the figures' {data["points"]["points"]} sweep points; {data["points"].get("shared", 0)} are scenes another figure
solved in this run, taken from it, the others were read back from earlier runs in `{_rel(Path(f3["csv"]).parent / "runs", where)}`).
Scene: the paper's (docs/model.md §1) with ε0 = {scene["rubber"]["epsilon0"]:.4g}, G* = {scene["rubber"]["viscous_shear_modulus"]:.4g} MPa, B/ω = {scene["rubber"]["b_over_omega"]:.4g},
{scene["operation"]["speed_kmh"]:g} km/h, drum {scene["drum"]["radius"]:g} mm unless stated; mesh {mesh}.
{cal_line}{study_line}
Figures:

{figs}
{_quality_line(data)}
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

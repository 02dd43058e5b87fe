"""Defaults study: which mesh and sector keep F_R within 1 % of the reference over a family of scenes.

    python benchmarks/defaults_study.py            # full study (7 scenes, about 15-30 min on 2 cores)
    python benchmarks/defaults_study.py --quick    # smoke version: 2 scenes, coarse meshes (under a minute)
    python benchmarks/defaults_study.py --fresh    # ignore the per-run cache, solve everything again

The issue asks for defaults that are "the cheapest settings whose F_R is within 1 % of the
reference".  benchmarks/speed_vs_error.py answers that on the paper's scene alone; this study asks it
over the scenes users run: the paper's (11.5 kN, 60 km/h, Rd = 1000 mm, ε0 = 0.01), a light (6 kN)
and a double (23 kN) load, a small drum (Rd = 400 mm) and a flat road, ε0 = 0.003 and 0.03 (ε0 = 0.1
and 0.001 are in the README's sector study).

Candidates: the meshes 24 × 4 × 3, 36 × 6 × 4, 48 × 8 × 6 on the ±π/3 sector, and the ±π/4 sector on
48 × 8 × 6 and 36 × 6 × 4.

References, per scene:
  * mesh: the Richardson extrapolation F_R,∞ from 48 × 8 × 6, 72 × 12 × 9, 96 × 16 × 12 on ±π/3
    (h ∝ 1/n_fine, richardson() of benchmarks/rolling_studies.py); if the observed order is not in
    [0.5, 8] (or the differences change sign) the finest mesh stands in, and the study says so;
  * sector: the full revolution (mesh.full_revolution = true, periodic) on the same mesh as the
    sector run;
  * total ("exact": h → 0 and no truncation): F_R,∞ × F_R(full revolution, 48 × 8 × 6) / F_R(±π/3,
    48 × 8 × 6), i.e. the mesh reference with the ±π/3 truncation of the 48 mesh taken off.
Mesh candidates are judged against the mesh reference, sector candidates against the full
revolution on their mesh; every candidate is also judged against the total reference, which is what
a user of the defaults gets.  A ScopeError (patch at the sector edge, compression > 15 %) is a result
of its own: a candidate that refuses a scene that its reference can solve fails there.

Every solve runs in a fresh subprocess (the worker of benchmarks/rolling_studies.py), one at a time.
Each run's result is kept as a JSON file under benchmarks/results/defaults_study/ named by scene and
setting (the overrides are stored in it and checked), so an interrupted study resumes where it stopped;
timeouts and crashed workers are not kept.  Writes benchmarks/results/defaults_study.md and
defaults_study.json (raw numbers); --quick writes defaults_study_quick.* and its cache into the
temporary directory unless --out is given.
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from rolling_studies import emit, fmt, mesh_overrides, richardson, run, short_error, table  # noqa: E402
from speed_vs_error import (  # noqa: E402
    DEFAULT_MESH,
    LADDER,
    RUN_CAP_S,
    SECTORS,
    machine_note,
    relerr,  # noqa: E402
    sector_overrides,
)

SCENES = [
    ("paper", "paper (11.5 kN, Rd 1000, ε0 0.01)", []),
    ("load6k", "light load 6 kN", ["operation.load=6000"]),
    ("load23k", "double load 23 kN", ["operation.load=23000"]),
    ("drum400", "drum Rd = 400 mm", ["drum.radius=400"]),
    ("flat", "flat road (Rd = ∞)", ["drum.radius=inf"]),
    ("eps0.003", "ε0 = 0.003", ["rubber.epsilon0=0.003"]),
    ("eps0.03", "ε0 = 0.03", ["rubber.epsilon0=0.03"]),
]
QUICK_SCENES = ("paper", "drum400")
SECTOR_ANGLES = dict(SECTORS)  # "±π/4" -> π/4, "±π/3" -> π/3, ...
DEFAULT_SECTOR = "±π/3"
FULL = "full revolution"
CANDIDATE_SECTOR = "±π/4"
ORDER_RANGE = (0.5, 8.0)  # observed Richardson orders outside it: the finest mesh is the reference
TOLERANCE = 0.01


def mesh_name(mesh):
    return " × ".join(map(str, mesh))


def setting_overrides(mesh, sector):
    extra = ["mesh.full_revolution=true"] if sector == FULL else sector_overrides(SECTOR_ANGLES[sector])
    return mesh_overrides(mesh) + extra


def setting_tag(mesh, sector):
    kind = "full" if sector == FULL else sector.replace("±", "pm").replace("π/", "pi")
    return "x".join(map(str, mesh)) + "_" + kind


def plan(quick):
    """(ladder, candidates, sector meshes): what each scene needs."""
    if quick:
        ladder = LADDER[:3]  # 24, 36, 48: the reference of the smoke version
        return (
            ladder,
            [(LADDER[0], DEFAULT_SECTOR), (LADDER[1], DEFAULT_SECTOR), (LADDER[0], CANDIDATE_SECTOR)],
            [LADDER[0]],
        )
    ladder = LADDER  # 24 … 96; the Richardson reference uses the three finest
    candidates = [(m, DEFAULT_SECTOR) for m in LADDER[:3]] + [
        (LADDER[1], CANDIDATE_SECTOR),
        (DEFAULT_MESH, CANDIDATE_SECTOR),
    ]
    return ladder, candidates, [LADDER[1], DEFAULT_MESH]


def git_state():
    """Commit of this checkout and whether skroll/ differs from it (works in a git worktree too)."""

    def git(*a):
        try:
            return subprocess.run(
                ["git", "-C", str(HERE.parent), *a], capture_output=True, text=True, timeout=30
            ).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return ""

    head = git("rev-parse", "--short=12", "HEAD") or "unknown"
    dirty = bool(git("status", "--porcelain", "--", "skroll"))
    return head, dirty


class Cache:
    """One JSON per run, named by scene and setting; stores the overrides so a changed study reruns."""

    KEEP_FAILURES = ("Timeout",)  # not kept: depend on the machine's load

    def __init__(self, directory, extra, fresh, head):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.extra, self.fresh, self.head = extra, fresh, head
        self.solved = self.reused = 0
        self.machine_s = 0.0  # process time of the solves run now
        self.cached_machine_s = 0.0  # process time, as recorded, of the runs taken from the cache

    def get(self, scene, overrides_scene, mesh, sector):
        overrides = overrides_scene + setting_overrides(mesh, sector) + self.extra
        path = self.dir / f"{scene}__{setting_tag(mesh, sector)}.json"
        label = f"{scene} {mesh_name(mesh)} {sector}"
        if not self.fresh and path.exists():
            res = json.loads(path.read_text())
            if res.get("overrides") == overrides:
                self.reused += 1
                self.cached_machine_s += res.get("process_s", res.get("elapsed_s", 0.0))
                note = "" if res.get("skroll_head") == self.head else f" (solved at skroll {res.get('skroll_head')})"
                print(f"  [cached] {label}: {status_line(res)}{note}", file=sys.stderr, flush=True)
                return res
        t = time.perf_counter()
        res = run(overrides, timeout=RUN_CAP_S)
        res.setdefault("process_s", time.perf_counter() - t)
        self.solved += 1
        self.machine_s += res["process_s"]
        res.update(
            overrides=overrides,
            scene=scene,
            mesh_setting=list(mesh),
            sector=sector,
            skroll_head=self.head,
            solved_at=time.strftime("%Y-%m-%d %H:%M:%S"),
        )
        if res["ok"] or not (res.get("error_type") in self.KEEP_FAILURES or res["error_type"].startswith("exit")):
            path.write_text(json.dumps(res, indent=1, default=float) + "\n")
        print(f"  [{res['process_s']:6.1f} s] {label}: {status_line(res)}", file=sys.stderr, flush=True)
        return res


def status_line(res):
    if not res["ok"]:
        return short_error(res, 110)
    return (
        f"F_R = {res['rolling']['rolling_resistance_N']:.6g} N, {res['solver']['iterations']} it, "
        f"{res['solver']['wall_time_s']:.1f} s{'' if res['converged'] else ', NOT converged'}"
    )


def f_r(res):
    return res["rolling"]["rolling_resistance_N"] if res and res["ok"] else None


def reference(runs, ladder):
    """The scene's references from its runs {(mesh, sector): result}."""
    good = [m for m in ladder if f_r(runs[(m, DEFAULT_SECTOR)]) is not None]
    ref = {
        "ladder": {mesh_name(m): f_r(runs[(m, DEFAULT_SECTOR)]) for m in good},
        "order": None,
        "richardson": None,
        "mesh_ref": None,
        "mesh_ref_kind": None,
        "finest": None,
    }
    if not good:
        ref["mesh_ref_kind"] = "none: every ladder run failed"
        return ref
    finest = good[-1]
    ref["finest"] = mesh_name(finest)
    three = good[-3:]
    if len(three) == 3:
        p, f_inf = richardson([1.0 / m[0] for m in three], [f_r(runs[(m, DEFAULT_SECTOR)]) for m in three])
        ref["order"], ref["richardson"] = p, f_inf
        ref["richardson_from"] = [m[0] for m in three]
    p = ref["order"]
    if p is not None and ORDER_RANGE[0] <= p <= ORDER_RANGE[1]:
        ref["mesh_ref"], ref["mesh_ref_kind"] = ref["richardson"], "Richardson"
        ref["mesh_ref_uncertainty"] = abs(f_r(runs[(finest, DEFAULT_SECTOR)]) / ref["richardson"] - 1)
    else:
        why = (
            "too few meshes"
            if len(three) < 3
            else "not monotone"
            if p is None
            else f"order {p:.2f} not in [{ORDER_RANGE[0]:g}, {ORDER_RANGE[1]:g}]"
        )
        ref["mesh_ref"], ref["mesh_ref_kind"] = f_r(runs[(finest, DEFAULT_SECTOR)]), f"finest mesh ({why})"
        if len(good) >= 2:  # no extrapolation: the last step of the ladder bounds the reference's error
            ref["mesh_ref_uncertainty"] = abs(ref["mesh_ref"] / f_r(runs[(good[-2], DEFAULT_SECTOR)]) - 1)
    # truncation of the default sector on the finest mesh that has a full revolution run
    for m in sorted({m for (m, s) in runs if s == FULL}, reverse=True):
        f_full, f_def = f_r(runs[(m, FULL)]), f_r(runs.get((m, DEFAULT_SECTOR)))
        if f_full is not None and f_def is not None:
            ref["truncation_mesh"] = mesh_name(m)
            ref["default_sector_truncation"] = f_def / f_full - 1
            ref["total_ref"] = ref["mesh_ref"] * f_full / f_def
            break
    else:
        ref["total_ref"] = None
    return ref


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick",
        action="store_true",
        help=f"scenes {', '.join(QUICK_SCENES)}, meshes up to "
        "48 × 8 × 6 (the reference), candidates on 24 × 4 × 3 and 36 × 6 × 4",
    )
    parser.add_argument("--fresh", action="store_true", help="ignore the cache (solve again, overwrite it)")
    parser.add_argument(
        "--only", action="append", metavar="SCENE", choices=[s[0] for s in SCENES], help="only this scene (repeatable)"
    )
    parser.add_argument(
        "--set",
        dest="extra",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="extra override for every run (changes every cache entry)",
    )
    parser.add_argument(
        "--out",
        default=None,
        help="directory of the .md, .json and the cache (default "
        "benchmarks/results, or the temporary directory with --quick)",
    )
    return parser.parse_args()


def needed_settings(ladder, candidates, sector_meshes):
    """Every (mesh, sector) a scene needs, cheapest first."""
    return sorted(
        {(m, DEFAULT_SECTOR) for m in ladder} | set(candidates) | {(m, FULL) for m in sector_meshes},
        key=lambda ms: (ms[0][0], [DEFAULT_SECTOR, CANDIDATE_SECTOR, FULL].index(ms[1])),
    )


def solve_scenes(cache, scenes, needed):
    """{scene: {(mesh, sector): result}}, from the cache or solved now."""
    # level by level across the scenes, so that an early failure of any scene shows at once
    runs = {name: {} for name, _, _ in scenes}
    for mesh, sector in needed:
        for name, _, ov in scenes:
            runs[name][(mesh, sector)] = cache.get(name, ov, mesh, sector)
    return runs


def judged(runs, ref, mesh, sector):
    """(primary error, what it is against, error vs the total reference, truncation vs full revolution)."""
    f = f_r(runs[(mesh, sector)])
    full = runs.get((mesh, FULL))
    trunc = relerr(f, f_r(full)) if full is not None else None
    total = relerr(f, ref["total_ref"])
    if sector == DEFAULT_SECTOR:
        return relerr(f, ref["mesh_ref"]), "mesh reference", total, trunc
    return trunc, f"full revolution {mesh_name(mesh)}", total, trunc


def report_header(quick, head, dirty, machine_before):
    command = " ".join(["python benchmarks/defaults_study.py"] + sys.argv[1:])
    return [
        f"# Defaults study: mesh and sector over a family of scenes{' (quick)' if quick else ''}\n",
        f"<!-- Output of `{command}`; skroll at {head}{' (skroll/ modified)' if dirty else ''}. "
        f"Machine: {machine_before}. -->\n",
        "Every solve in a fresh subprocess, one at a time (benchmarks/rolling_studies.py's worker). Wall = the "
        "solve's own `wall_time_s`. Errors in %; `energy bal.` is skroll's `energy_balance_error` "
        "|F_R + E_out − F_R,drum|/F_R.\n",
    ]


def reference_row(label, ref, ladder):
    return [
        label,
        ", ".join(fmt(ref["ladder"].get(mesh_name(m)), ".6g") for m in ladder[-3:]),
        fmt(ref["order"], ".2f"),
        fmt(ref["richardson"], ".6g"),
        ref["mesh_ref_kind"],
        fmt(ref["mesh_ref"], ".6g"),
        fmt(None if ref.get("mesh_ref_uncertainty") is None else 100 * ref["mesh_ref_uncertainty"], ".3f"),
        fmt(
            None if ref.get("default_sector_truncation") is None else 100 * ref["default_sector_truncation"],
            "+.3f",
        ),
        fmt(ref["total_ref"], ".6g"),
    ]


def references_section(scenes, refs, ladder, sector_meshes):
    finest3 = ", ".join(str(m[0]) for m in ladder[-3:])
    header = [
        "scene",
        f"F_R on {finest3} (N)",
        "observed order p",
        "Richardson F_R,∞ (N)",
        "mesh reference",
        "F_R,ref (N)",
        "uncertainty of F_R,ref (%)",
        f"±π/3 vs full rev. ({mesh_name(max(sector_meshes))}) (%)",
        "total reference (N)",
    ]
    lines = [
        "## References\n",
        table(header, [reference_row(label, refs[name], ladder) for name, label, _ in scenes]),
        f"\nRichardson from n_fine = {finest3} (h ∝ 1/n_fine); an order outside "
        f"[{ORDER_RANGE[0]:g}, {ORDER_RANGE[1]:g}] or a sign change of the differences makes the finest mesh the "
        "mesh reference. Total reference = mesh reference × F_R(full revolution)/F_R(±π/3) on the mesh named "
        "in the column before it (the truncation of the ±π/3 sector taken off). Uncertainty of F_R,ref: "
        "|F_R(finest)/F_R,∞ − 1| for a Richardson reference, |F_R(finest)/F_R(next finest) − 1| for the finest "
        "mesh; a candidate whose error is within that of 1 % is a borderline case.",
    ]
    for name, label, _ in scenes:
        if refs[name]["mesh_ref_kind"] != "Richardson":
            lines.append(f"\n**{label}**: no Richardson reference ({refs[name]['mesh_ref_kind']}).")
    return lines


def run_row(label, runs, ref, mesh, sector, role):
    """One run's row of the table of every run: its errors against each reference that applies."""
    r = runs[(mesh, sector)]
    if not r["ok"]:
        return [label, mesh_name(mesh), sector, role] + ["—"] * 9 + [fmt(r.get("elapsed_s"), ".1f"), short_error(r, 90)]
    ro, s = r["rolling"], r["solver"]
    f = ro["rolling_resistance_N"]
    _, _, total, trunc = judged(runs, ref, mesh, sector) if sector != FULL else (None, None, None, None)
    e_mesh = relerr(f, ref["mesh_ref"]) if sector == DEFAULT_SECTOR else None
    if sector == FULL:
        total = relerr(f, ref["total_ref"])
    return [
        label,
        mesh_name(mesh),
        sector,
        role,
        r["mesh"]["dofs"],
        fmt(f, ".6g"),
        fmt(None if e_mesh is None else 100 * e_mesh, "+.3f"),
        fmt(None if trunc is None or sector == FULL else 100 * trunc, "+.3f"),
        fmt(None if total is None else 100 * total, "+.3f"),
        fmt(100 * ro["energy_balance_error"], ".3f"),
        "yes" if r["converged"] else "NO",
        s["iterations"],
        fmt(s["wall_time_s"], ".1f"),
        fmt(r.get("process_s"), ".1f"),
        "ok",
    ]


def every_run_section(scenes, runs, refs, needed, candidates):
    cand_set = set(candidates)
    rows = []
    for name, label, _ in scenes:
        for mesh, sector in needed:
            role = "candidate" if (mesh, sector) in cand_set else "reference"
            if (mesh, sector) == (DEFAULT_MESH, DEFAULT_SECTOR):
                role = "candidate (current default)"
            rows.append(run_row(label, runs[name], refs[name], mesh, sector, role))
    header = [
        "scene",
        "mesh",
        "sector",
        "role",
        "DOFs",
        "F_R (N)",
        "vs mesh ref. (%)",
        "vs full rev. same mesh (%)",
        "vs total ref. (%)",
        "energy bal. (%)",
        "converged",
        "iterations",
        "wall (s)",
        "process (s)",
        "status",
    ]
    return ["\n## Every run\n", table(header, rows)]


def candidate_verdict(scenes, runs, refs, mesh, sector):
    """Worst error of one candidate over the scenes, against its own and the total reference."""
    prim, tot, refused, walls, dofs, unconverged = [], [], [], [], [], []
    against = None
    for name, label, _ in scenes:
        r = runs[name][(mesh, sector)]
        e, against, total, _ = judged(runs[name], refs[name], mesh, sector)
        ref_ok = (
            refs[name]["mesh_ref"] is not None
            if sector == DEFAULT_SECTOR
            else f_r(runs[name].get((mesh, FULL))) is not None
        )
        if not r["ok"]:
            if ref_ok:
                refused.append(f"{label} ({r['error_type']})")
            continue
        walls.append(r["solver"]["wall_time_s"])
        dofs.append(r["mesh"]["dofs"])
        if not r["converged"]:
            unconverged.append(label)
        if e is not None:
            prim.append((abs(e), e, label))
        if total is not None:
            tot.append((abs(total), total, label))
    worst = max(prim) if prim else None
    worst_t = max(tot) if tot else None
    return dict(
        mesh=list(mesh),
        sector=sector,
        against=against.replace(mesh_name(mesh), "same mesh"),
        max_abs_error=worst and worst[1],
        worst_scene=worst and worst[2],
        passes=bool(prim) and worst[0] <= TOLERANCE and not refused and not unconverged,
        max_abs_total_error=worst_t and worst_t[1],
        worst_total_scene=worst_t and worst_t[2],
        passes_total=bool(tot) and worst_t[0] <= TOLERANCE and not refused and not unconverged,
        refused=refused,
        not_converged=unconverged,
        scenes_judged=len(prim),
        wall_sum_s=sum(walls),
        wall_max_s=max(walls, default=None),
        dofs=max(dofs, default=None),
    )


def verdict_row(v):
    note = "; ".join(
        filter(
            None,
            [
                ("refuses: " + ", ".join(v["refused"])) if v["refused"] else "",
                ("not converged: " + ", ".join(v["not_converged"])) if v["not_converged"] else "",
            ],
        )
    )
    return [
        mesh_name(v["mesh"]),
        v["sector"]
        + (" (current default)" if (tuple(v["mesh"]), v["sector"]) == (DEFAULT_MESH, DEFAULT_SECTOR) else ""),
        v["against"],
        v["scenes_judged"],
        fmt(None if v["max_abs_error"] is None else 100 * v["max_abs_error"], "+.3f")
        + (f" ({v['worst_scene']})" if v["worst_scene"] else ""),
        "**yes**" if v["passes"] else "**no**",
        fmt(None if v["max_abs_total_error"] is None else 100 * v["max_abs_total_error"], "+.3f")
        + (f" ({v['worst_total_scene']})" if v["worst_total_scene"] else ""),
        "yes" if v["passes_total"] else "no",
        fmt(v["dofs"], "d"),
        fmt(v["wall_sum_s"], ".1f"),
        fmt(v["wall_max_s"], ".1f"),
        note or "—",
    ]


def candidates_section(verdicts):
    header = [
        "mesh",
        "sector",
        "judged against",
        "scenes",
        "max |error| (%) (scene)",
        "within 1 % everywhere",
        "max |error| vs total ref. (%) (scene)",
        "total within 1 % everywhere",
        "DOFs (max)",
        "wall, sum over scenes (s)",
        "wall, max (s)",
        "notes",
    ]
    return ["\n## Candidates: max |error| over the scenes\n", table(header, [verdict_row(v) for v in verdicts])]


def sector_truncation(scenes, runs, m, sector):
    """(verdict, scenes judged) of one sector on mesh m: its worst truncation against the full revolution."""
    errs, refused, walls, dofs = [], [], [], []
    for name, label, _ in scenes:
        r, full = runs[name][(m, sector)], runs[name][(m, FULL)]
        if not r["ok"]:
            if full["ok"]:
                refused.append(f"{label} ({r['error_type']})")
            continue
        walls.append(r["solver"]["wall_time_s"])
        dofs.append(r["mesh"]["dofs"])
        e = relerr(f_r(r), f_r(full))
        if e is not None:
            errs.append((abs(e), e, label))
    worst = max(errs) if errs else None
    v = dict(
        mesh=list(m),
        sector=sector,
        max_abs_truncation=worst and worst[1],
        worst_scene=worst and worst[2],
        refused=refused,
        passes=bool(errs) and worst[0] <= TOLERANCE and not refused,
        wall_sum_s=sum(walls),
        dofs=max(dofs, default=None),
    )
    return v, len(errs)


def sector_section(scenes, runs, sector_meshes):
    """({mesh: [sector verdicts]}, the report's lines of the sector truncation table)."""
    sector_verdicts, srows = {}, []
    for m in sector_meshes:
        sector_verdicts[mesh_name(m)] = []
        for sector in (CANDIDATE_SECTOR, DEFAULT_SECTOR):
            if (m, sector) not in runs[scenes[0][0]]:
                continue
            v, judged_scenes = sector_truncation(scenes, runs, m, sector)
            sector_verdicts[mesh_name(m)].append(v)
            worst = v["max_abs_truncation"]
            srows.append(
                [
                    mesh_name(m),
                    sector,
                    judged_scenes,
                    fmt(None if worst is None else 100 * worst, "+.3f")
                    + (f" ({v['worst_scene']})" if worst is not None else ""),
                    "**yes**" if v["passes"] else "**no**",
                    fmt(v["dofs"], "d"),
                    fmt(v["wall_sum_s"], ".1f"),
                    ("refuses: " + ", ".join(v["refused"])) if v["refused"] else "—",
                ]
            )
    header = [
        "mesh",
        "sector",
        "scenes",
        "max |truncation| (%) (scene)",
        "within 1 % everywhere",
        "DOFs (max)",
        "wall, sum over scenes (s)",
        "notes",
    ]
    return sector_verdicts, [
        "\n### Sector truncation: F_R against the full revolution on the same mesh\n",
        table(header, srows),
    ]


def cheapest(vs, key):
    vs = [v for v in vs if v[key]]
    return min(vs, key=lambda v: (v["wall_sum_s"], v["dofs"] or 0)) if vs else None


def cheapest_mesh_line(verdicts, scenes, refs):
    mesh_pass = cheapest([v for v in verdicts if v["sector"] == DEFAULT_SECTOR], "passes")
    unc = [
        (refs[name].get("mesh_ref_uncertainty"), label)
        for name, label, _ in scenes
        if refs[name].get("mesh_ref_uncertainty") is not None
    ]
    worst_unc = max(unc) if unc else None
    return "- **Cheapest passing mesh** (on ±π/3, against the mesh reference): " + (
        f"{mesh_name(mesh_pass['mesh'])}, max |error| {100 * abs(mesh_pass['max_abs_error']):.3f} % "
        f"({mesh_pass['worst_scene']}): a margin of {100 * (TOLERANCE - abs(mesh_pass['max_abs_error'])):.2f} "
        "points of % to the 1 % bound"
        + (
            f", against a reference uncertainty of up to {100 * worst_unc[0]:.3f} % ({worst_unc[1]})."
            if worst_unc
            else "."
        )
        if mesh_pass
        else "none."
    )


def conclusions(verdicts, sector_verdicts, sector_meshes, scenes, refs):
    """The cheapest passing mesh, sector and candidate, and how the cost is counted."""
    lines = ["", cheapest_mesh_line(verdicts, scenes, refs)]
    for m in sector_meshes:
        best = cheapest(sector_verdicts[mesh_name(m)], "passes")
        lines.append(
            f"- **Cheapest passing sector on {mesh_name(m)}** (truncation against the full revolution on that mesh): "
            + (
                f"{best['sector']}, max |truncation| {100 * abs(best['max_abs_truncation']):.3f} % "
                f"({best['worst_scene']})."
                if best
                else "none."
            )
        )
    tot_pass = cheapest(verdicts, "passes_total")
    lines.append(
        "- **Cheapest candidate within 1 % of the total reference** (mesh and sector together): "
        + (
            f"{mesh_name(tot_pass['mesh'])} on {tot_pass['sector']}, max |error| "
            f"{100 * abs(tot_pass['max_abs_total_error']):.3f} % ({tot_pass['worst_total_scene']})."
            if tot_pass
            else "none."
        )
    )
    lines.append(
        "\nCost = the sum over the scenes of the solve's wall time (the runs are sequential and the machine is "
        "shared, so single times are noisy by some 10 %; DOFs are the exact measure of size). A sector candidate's "
        "error against the full revolution is its truncation alone; against the total reference it also carries "
        "its mesh's error."
    )
    return lines


def main():
    args = parse_args()
    quick = args.quick
    outdir = Path(args.out or (Path(tempfile.gettempdir()) / "skroll-benchmarks" if quick else HERE / "results"))
    stem = "defaults_study_quick" if quick else "defaults_study"
    head, dirty = git_state()
    cache = Cache(outdir / stem, args.extra, args.fresh, head + ("+dirty" if dirty else ""))
    scenes = [s for s in SCENES if (s[0] in QUICK_SCENES if quick else True) and (not args.only or s[0] in args.only)]
    ladder, candidates, sector_meshes = plan(quick)
    started = time.perf_counter()
    machine_before = machine_note()
    needed = needed_settings(ladder, candidates, sector_meshes)
    runs = solve_scenes(cache, scenes, needed)
    refs = {name: reference(runs[name], ladder) for name, _, _ in scenes}

    lines = report_header(quick, head, dirty, machine_before)  # the report, printed and written at the end
    lines += references_section(scenes, refs, ladder, sector_meshes)
    lines += every_run_section(scenes, runs, refs, needed, candidates)
    verdicts = [candidate_verdict(scenes, runs, refs, mesh, sector) for mesh, sector in candidates]
    lines += candidates_section(verdicts)
    sector_verdicts, sector_lines = sector_section(scenes, runs, sector_meshes)
    lines += sector_lines
    lines += conclusions(verdicts, sector_verdicts, sector_meshes, scenes, refs)
    elapsed = time.perf_counter() - started
    lines.append(
        f"\n_{cache.solved} solves now ({cache.machine_s:.0f} s of process time), {cache.reused} taken from the "
        f"cache ({cache.cached_machine_s:.0f} s when they were solved); {elapsed:.0f} s in all. Machine at the "
        f"end: {machine_note()}._"
    )

    emit("\n".join(lines))
    outdir.mkdir(parents=True, exist_ok=True)
    (outdir / f"{stem}.md").write_text("\n".join(lines) + "\n")
    raw = {
        "skroll_head": head,
        "skroll_modified": dirty,
        "extra_overrides": args.extra,
        "tolerance": TOLERANCE,
        "order_range": ORDER_RANGE,
        "scenes": {name: {"label": label, "overrides": ov} for name, label, ov in scenes},
        "references": refs,
        "candidates": verdicts,
        "sectors": sector_verdicts,
        "runs": {name: [dict(runs[name][k], setting=setting_tag(*k)) for k in needed] for name, _, _ in scenes},
        "process_time_s": {"now": cache.machine_s, "cached": cache.cached_machine_s},
        "elapsed_s": elapsed,
    }
    (outdir / f"{stem}.json").write_text(json.dumps(raw, indent=1, default=float) + "\n")
    print(f"wrote {outdir / (stem + '.md')} and {stem}.json; per-run cache in {cache.dir}", file=sys.stderr)


if __name__ == "__main__":
    main()

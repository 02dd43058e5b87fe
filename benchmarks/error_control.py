"""Validation of accuracy on request (skroll/studies/accuracy.py, docs/numerics.md#accuracy-on-request).

    python benchmarks/error_control.py                 # ten scenes, target 1 % (heavy: ~10-30 min on 2 cores)
    python benchmarks/error_control.py --target 0.02   # another target
    python benchmarks/error_control.py --only paper,eps0.1
    python benchmarks/error_control.py --fresh         # ignore the per-scene cache

For each scene: ``solve_accurate`` (the ladder, the sector study, the mesh from the static footprint);
then, on the chosen sector and fine zone, a reference one refinement beyond the last rung (cold), and
one cold solve on the finally chosen mesh and sector (the cost the ladder is compared with).  The true
error is |F_R(reported) − F_R(reference)| / F_R(reference); the estimate must bound it (≥), and the
whole ladder (static footprint, sector study, rungs) must cost at most 3× the single solve.

Scenes: the seven of benchmarks/defaults_study.py, a smaller tire (500 × 120 mm on the 1000 mm drum
at 8 kN), a thin rubber layer (10 mm) on a 200 mm roller in plane strain, and ε0 = 0.1 (slow flow,
where the ±π/3 sector is 2.2 % off and the full ring is needed).  Each scene's result is kept under
benchmarks/results/error_control/ (resumable); the table goes to benchmarks/results/error_control.md.
Every file is written through skroll.output's atomic writers.
"""

import argparse
import json
import logging
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from defaults_study import SCENES as DEFAULT_SCENES  # noqa: E402
from rolling_studies import table  # noqa: E402

from skroll.output import write_json, write_text_atomic  # noqa: E402
from skroll.rolling import solve_rolling  # noqa: E402
from skroll.scene import load_scene  # noqa: E402
from skroll.studies.accuracy import rung_counts, sector_half_angle, solve_accurate, with_mesh  # noqa: E402

SMALL_TIRE = [
    "tire.outer_radius=250",
    "tire.inner_radius=190",
    "tire.tread_width=120",
    "tire.base_width=130",
    "operation.load=8000",
]
THIN_ROLLER = [
    "tire.outer_radius=100",
    "tire.inner_radius=90",
    "tire.tread_width=50",
    "tire.base_width=50",
    "mesh.plane_strain=true",
    "mesh.half_model=false",
    "operation.load=3000",
]
SCENES = DEFAULT_SCENES + [
    ("small_tire", "tire 500 × 120 mm, 8 kN", SMALL_TIRE),
    ("thin_roller", "10 mm layer on a 200 mm roller, plane strain, 3 kN", THIN_ROLLER),
    ("eps0.1", "ε0 = 0.1 (slow flow)", ["rubber.epsilon0=0.1"]),
]
OUT = HERE / "results"


def run_scene(key, overrides, target):
    scene = load_scene(overrides=overrides + [f"accuracy.target={target!r}"])
    t = time.perf_counter()
    result = solve_accurate(scene)
    ladder_s = time.perf_counter() - t
    e = result["error_estimate"]
    half = sector_half_angle(result["scene"])
    final = e["rungs"][-1]
    t = time.perf_counter()
    single = solve_rolling(with_mesh(scene, final, e["fine_half_angle_rad"], half))
    single_s = time.perf_counter() - t
    finer = rung_counts(e["rungs"][0], e["refinement"], len(e["rungs"]), scene["mesh"]["plane_strain"])
    t = time.perf_counter()
    ref = solve_rolling(with_mesh(scene, finer, e["fine_half_angle_rad"], half))
    ref_s = time.perf_counter() - t
    F, F_ref = result["rolling"]["rolling_resistance_N"], ref["rolling"]["rolling_resistance_N"]
    F_single = single["rolling"]["rolling_resistance_N"]
    return {
        "scene": key,
        "overrides": overrides,
        "target": target,
        "F_R_N": F,
        "F_R_single_N": F_single,
        "F_R_reference_N": F_ref,
        "reference_mesh": list(finer),
        "true_error": abs(F - F_ref) / F_ref,
        "estimate": e["relative_estimate"],
        "bounded": e["relative_estimate"] >= abs(F - F_ref) / F_ref,
        "ladder_s": ladder_s,
        "single_s": single_s,
        "reference_s": ref_s,
        "cost_ratio": e["cost"]["solves_s"] / single_s,
        "error_estimate": e,
    }


def _used(q):
    """ ", used 2" where the order of the extrapolation is not the observed one (skroll.studies.accuracy.ORDER_CAP)."""
    used = q.get("order_used")
    return f", used {used:.2g}" if q["method"] == "richardson" and used is not None and used != q["order"] else ""


def row(label, r):
    e = r["error_estimate"]
    q = e["quantities"]["rolling_resistance_N"]
    return [
        label,
        " × ".join(map(str, e["rungs"][-1])) + f" ({len(e['rungs'])} rungs)",
        e["sector"]["chosen"] + (f", a = {e['fine_half_angle_rad']:.3g}" if e["fine_zone_restarts"] else ""),
        f"{r['F_R_N']:.4g}",
        f"{100 * r['estimate']:.2f} % ({q['method']}"
        + (f", p = {q['order']:.2g}" if q["order"] else "")
        + _used(q)
        + ")",
        f"{100 * e['sector_relative_estimate']:.2f} %",
        f"{100 * r['true_error']:.2f} %",
        "yes" if r["bounded"] else "**no**",
        f"{r['cost_ratio']:.2f}",
        f"{e['cost']['solves_s']:.1f} / {r['single_s']:.1f}",
        "yes" if e["met"] else "**no**",
    ]


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--target", type=float, default=0.01)
    ap.add_argument("--only", default="")
    ap.add_argument("--fresh", action="store_true")
    ap.add_argument("--out", default=str(OUT))
    return ap.parse_args()


def scene_result(key, overrides, target, cache, fresh):
    """The scene's result from the cache (if solved with the same overrides) or solved now and kept."""
    path = cache / f"{key}_{target:g}.json"
    r = None
    if path.exists() and not fresh:
        r = json.loads(path.read_text())
        if r.get("overrides") != overrides:
            r = None
    if r is None:
        try:
            r = run_scene(key, overrides, target)
        except Exception as err:  # noqa: BLE001 - a failure is a result of its own
            r = {"scene": key, "overrides": overrides, "failed": f"{type(err).__name__}: {err}"}
        write_json(path, r)
    return r


def report(target, rows, results):
    good = [r for r in results if "failed" not in r]
    bounded = sum(r["bounded"] for r in good)
    within = sum(r["cost_ratio"] <= 3.0 for r in good)
    header = [
        "scene",
        "chosen mesh",
        "sector",
        "F_R (N)",
        "estimate (mesh method)",
        "of it sector",
        "true error",
        "bounded",
        "cost ratio",
        "ladder / single (s)",
        "target met",
    ]
    return "\n".join(
        [
            "# Error control: estimate against true error",
            "",
            f"`python benchmarks/error_control.py --target {target:g}` (target {100 * target:g} %); "
            "true error against a cold solve one refinement beyond the last rung on the chosen sector; "
            "cost ratio = all solves of the ladder (static footprint, sector study, rungs) over one cold solve "
            "on the chosen mesh and sector. 2 shared cores, one solve at a time.",
            "",
            table(header, rows),
            "",
            f"Estimate bounds the true error in {bounded} of {len(good)} scenes; cost ratio ≤ 3 in {within} of "
            f"{len(good)}; {len(results) - len(good)} failed.",
            "",
        ]
    )


def main():
    args = parse_args()
    logging.getLogger("skroll").setLevel(logging.ERROR)
    out = Path(args.out)
    cache = out / "error_control"
    cache.mkdir(parents=True, exist_ok=True)
    only = set(filter(None, args.only.split(",")))
    rows, results = [], []
    for key, label, overrides in SCENES:
        if only and key not in only:
            continue
        r = scene_result(key, overrides, args.target, cache, args.fresh)
        results.append(r)
        if "failed" in r:
            print(f"{key}: FAILED {r['failed']}", flush=True)
            rows.append([label, "failed: " + r["failed"][:80]] + [""] * 9)
            continue
        rows.append(row(label, r))
        print(" | ".join(rows[-1]), flush=True)
    text = report(args.target, rows, results)
    write_text_atomic(out / f"error_control{'' if args.target == 0.01 else f'_{args.target:g}'}.md", text)
    print(text)


if __name__ == "__main__":
    main()

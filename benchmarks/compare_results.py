"""Diff the results of two skroll trees on a set of scenes: every number of results.json (bookkeeping aside)
and every array of fields.vtu / thermal.vtu and every column of warmup.csv, relative to 1e-10.

    python benchmarks/compare_results.py [--before PATH] [--after PATH] [--rtol 1e-10]
        [--before-results DIR] [--after-results DIR] [--only NAME ...]

Runs ``skroll static``, ``skroll roll`` and ``skroll heat`` on the default scene and on coarse variants
(stick, Gauss contact points with the instantaneous modulus, the full ring, rk4, plane strain, the full
model on a flat road, Coulomb friction mu = 1 free and braked, a braked point at a slip ratio, a
cornering point, the steady self-heating and a short warm-up) with each tree's code (``PYTHONPATH``;
only the ``skroll.cli.main`` entry point is used, so any package layout works), then lists what
differs.  This is how a restructure shows that it changed no number (docs/numerics.md); keys or arrays
present in one tree only are listed as such, and a command that fails is shown with its exit code and
the last lines of its stderr.

``--before-results DIR`` keeps the before tree's outputs: a case whose outputs DIR holds (made by the
same command, exit 0) is reused, any other is run with ``--before`` into DIR.  With every case kept,
``--before`` may be left out:

    python benchmarks/compare_results.py --before-results /work/baseline_results --after .

Exit status: 0 when every case is identical, 1 otherwise.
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

import meshio
import numpy as np

COARSE = ["mesh.n_fine=16", "mesh.n_radial=3", "mesh.n_axial=2"]
BRAKE = ["operation.drive=slip_ratio", "operation.slip_ratio=-0.01"]
#: case -> (skroll command, --set overrides, further arguments)
CASES = {
    "static": ("static", [], []),
    "static_stick": ("static", ["contact.static_tangential=stick", *COARSE], []),
    "static_inst": ("static", ["static.modulus=instantaneous", "contact.quadrature=gauss", *COARSE], []),
    "roll": ("roll", [], []),
    "roll_ring": ("roll", ["mesh.full_revolution=true", *COARSE], []),
    "roll_rk4": ("roll", ["rolling.integrator=rk4", "contact.quadrature=gauss", *COARSE], []),
    "roll_ps": ("roll", ["mesh.plane_strain=true", "mesh.half_model=false", *COARSE], []),
    "roll_full": ("roll", ["mesh.half_model=false", "drum.radius=inf", *COARSE], []),
    # free rolling at mu = 1 slides nowhere on this mesh; braked at kappa = -0.05 a quarter of it slides
    "roll_mu1": ("roll", ["contact.friction_coefficient=1", *COARSE], []),
    "roll_mu1_brake": (
        "roll",
        ["contact.friction_coefficient=1", "operation.drive=slip_ratio", "operation.slip_ratio=-0.05", *COARSE],
        [],
    ),
    "roll_brake": ("roll", [*BRAKE, *COARSE], []),
    "roll_corner": ("roll", ["operation.slip_angle=1", "mesh.half_model=false", *COARSE], []),
    "heat": ("heat", COARSE, []),
    "heat_warmup": ("heat", COARSE, ["--transient", "--minutes", "2"]),
}
#: files diffed besides results.json, where present in either tree
FILES = ("fields.vtu", "thermal.vtu", "warmup.csv")
#: results.json keys that are bookkeeping of the machine, not numbers of the solve: wall-clock seconds
#: (solver/timing/*, and by the code's naming every key ending in "_time_s": solver/wall_time_s,
#: thermal/wall_time_s, the static solver's setup_time_s and solve_time_s) and memory
#: (solver/peak_memory_mb).  Physics keys in seconds (rolling/omega_rad_s, thermal/time_step_s) are compared.
SKIPPED = ("timing", "peak_memory_mb", "checksum")  # the checksum covers the wall times
SKIPPED_SUFFIX = "_time_s"
#: run skroll.cli.main of the tree given as argv[1] and refuse a skroll imported from anywhere else (the
#: venv's editable install would stand in silently for a tree without skroll)
CODE = """import sys, pathlib, skroll
tree = pathlib.Path(sys.argv[1]).resolve()
if tree not in pathlib.Path(skroll.__file__).resolve().parents:
    sys.exit(f"compare_results: skroll imported from {skroll.__file__}, not from {tree}")
from skroll.cli import main
sys.exit(main(sys.argv[2:]))"""
TAIL = 6


def arguments(name):
    """The skroll arguments of a case, without --out."""
    command, overrides, extra = CASES[name]
    return [command, *[a for o in overrides for a in ("--set", o)], *extra, "--quiet", "--accept-untrusted"]


def commit_of(tree):
    """The tree's git commit (with '+dirty' for uncommitted changes), or '' outside git."""
    git = ["git", "-C", str(tree)]
    head = subprocess.run([*git, "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    if head.returncode:
        return ""
    dirty = subprocess.run([*git, "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True)
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def run_case(tree, out, name):
    """Run one case with the tree's code into out/name; record exit code, seconds and stderr tail."""
    command = [sys.executable, "-c", CODE, str(tree), *arguments(name), "--out", str(out / name)]
    t0 = time.perf_counter()
    proc = subprocess.run(command, env=dict(os.environ, PYTHONPATH=str(tree)), capture_output=True, text=True, cwd=tree)
    record = {
        "arguments": arguments(name),
        "exit": proc.returncode,
        "seconds": round(time.perf_counter() - t0, 2),
        "stderr_tail": proc.stderr.strip().splitlines()[-TAIL:],
        "tree": str(tree),
        "commit": commit_of(tree),
    }
    (out / f"{name}.run.json").write_text(json.dumps(record, indent=1) + "\n")
    return record


def kept_record(out, name):
    """The record of a kept case in out, if it was made by today's command, exited 0 and wrote results."""
    path = out / f"{name}.run.json"
    if not (path.exists() and (out / name / "results.json").exists()):
        return None
    record = json.loads(path.read_text())
    ok = record.get("arguments") == arguments(name) and record.get("exit") == 0
    return dict(record, reused=True) if ok else None


def run(tree, out, names, label, reuse=False):
    """Records of every case: kept ones (reuse) or run now with the tree's code."""
    out.mkdir(parents=True, exist_ok=True)
    records = {}
    for name in names:
        record = kept_record(out, name) if reuse else None
        if record is None:
            if tree is None:
                sys.exit(f"{label}: {out} holds no usable outputs of {name}: give --{label} PATH to run them")
            record = run_case(tree, out, name)
        records[name] = record
        state = "kept" if record.get("reused") else f"{record['seconds']:.1f} s"
        print(f"  {label:6} {name:15} {state:>8}, exit {record['exit']} ({record['commit']})", file=sys.stderr)
    return records


def differs(a, b, rtol):
    """Two numbers differ beyond rtol (two nans agree)."""
    if a == b or (math.isnan(a) and math.isnan(b)):
        return False
    return not abs(a - b) <= rtol * max(abs(a), abs(b))


def walk(a, b, path, rtol, out):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k in SKIPPED or k.endswith(SKIPPED_SUFFIX):
                continue
            if k not in a or k not in b:
                out.append((f"{path}/{k}", "only in " + ("after" if k not in a else "before")))
            else:
                walk(a[k], b[k], f"{path}/{k}", rtol, out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append((path, f"length {len(a)} against {len(b)}"))
        for i, (x, y) in enumerate(zip(a, b)):
            walk(x, y, f"{path}[{i}]", rtol, out)
    elif all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (a, b)):
        if differs(a, b, rtol):
            out.append((path, f"{a!r} against {b!r}"))
    elif a != b:
        out.append((path, f"{a!r} against {b!r}"))


def array_diff(path, x, y, rtol, out):
    """Arrays differ: in shape, where nan, or by max |x - y| / max |x|, |y| beyond rtol."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.shape != y.shape:
        out.append((path, f"shape {x.shape} against {y.shape}"))
        return
    if not np.array_equal(np.isnan(x), np.isnan(y)):
        out.append((path, "nan at other entries"))
        return
    x, y = np.nan_to_num(x), np.nan_to_num(y)
    scale = max(np.abs(x).max(initial=0.0), np.abs(y).max(initial=0.0))
    d = np.abs(x - y).max(initial=0.0) / scale if scale > 0 else 0.0
    if d > rtol:
        out.append((path, f"relative {d:.2e}"))


def compare_vtu(fa, fb, rtol, out):
    ma, mb = meshio.read(fa), meshio.read(fb)
    array_diff(f"{fa.name}/points", ma.points, mb.points, rtol, out)
    ca, cb = [c.data for c in ma.cells], [c.data for c in mb.cells]
    if [c.type for c in ma.cells] != [c.type for c in mb.cells] or not all(map(np.array_equal, ca, cb)):
        out.append((f"{fa.name}/cells", "connectivity differs"))
    point = (ma.point_data, mb.point_data)
    cell = ({k: np.concatenate(v) for k, v in d.items()} for d in (ma.cell_data, mb.cell_data))
    for kind, (da, db) in (("point", point), ("cell", tuple(cell))):
        for k in sorted(set(da) | set(db)):
            if k not in da or k not in db:
                out.append((f"{fa.name}/{kind}/{k}", "only in " + ("after" if k not in da else "before")))
            else:
                array_diff(f"{fa.name}/{kind}/{k}", da[k], db[k], rtol, out)


def compare_csv(fa, fb, rtol, out):
    (ha, *ra), (hb, *rb) = fa.read_text().splitlines(), fb.read_text().splitlines()
    if ha != hb:
        out.append((f"{fa.name}/header", f"{ha!r} against {hb!r}"))
        return
    rows = [np.array([[float(v) for v in r.split(",")] for r in rs]).reshape(len(rs), -1) for rs in (ra, rb)]
    if rows[0].shape != rows[1].shape:
        out.append((f"{fa.name}", f"shape {rows[0].shape} against {rows[1].shape}"))
        return
    for j, column in enumerate(ha.split(",")):
        for i, (x, y) in enumerate(zip(rows[0][:, j], rows[1][:, j])):
            if differs(x, y, rtol):
                out.append((f"{fa.name}/{column}[{i}]", f"{x!r} against {y!r}"))


def failure_lines(label, record):
    if record["exit"] == 0:
        return []
    return [f"    {label} exit {record['exit']}: skroll {' '.join(record['arguments'])}"] + [
        f"    {label} stderr| {line}" for line in record["stderr_tail"]
    ]


def compare_case(name, a, b, records, rtol):
    """Lines of one case: its verdict, then each difference (and failed commands)."""
    ra, rb = records
    failed = failure_lines("before", ra) + failure_lines("after", rb)
    ja, jb = a / name / "results.json", b / name / "results.json"
    if not (ja.exists() and jb.exists()):
        missing = " and ".join(s for s, f in (("before", ja), ("after", jb)) if not f.exists())
        return [f"{name}: results missing ({missing})", *failed]
    out = []
    walk(json.loads(ja.read_text()), json.loads(jb.read_text()), "", rtol, out)
    for file in FILES:
        fa, fb = a / name / file, b / name / file
        if fa.exists() != fb.exists():
            out.append((file, "only in " + ("before" if fa.exists() else "after")))
        elif fa.exists():
            (compare_csv if file.endswith(".csv") else compare_vtu)(fa, fb, rtol, out)
    verdict = "identical" if not out else f"{len(out)} differences"
    times = f"{ra['seconds']:.1f} s / {rb['seconds']:.1f} s" + (" (before kept)" if ra.get("reused") else "")
    head = f"{name}: {verdict}{' (a command failed)' if failed else ''}  [{times}]"
    return [head, *failed, *[f"    {p}: {m}" for p, m in out]]


def parse(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", help="the before tree (may be left out when --before-results keeps every case)")
    parser.add_argument("--after", default=str(Path(__file__).resolve().parents[1]), help="the after tree")
    parser.add_argument("--rtol", type=float, default=1e-10)
    parser.add_argument("--before-results", metavar="DIR", help="keep the before outputs here and reuse them")
    parser.add_argument("--after-results", metavar="DIR", help="keep the after outputs here (always run)")
    parser.add_argument("--only", nargs="+", metavar="NAME", choices=list(CASES), help="run these cases only")
    args = parser.parse_args(argv)
    if args.before is None and args.before_results is None:
        parser.error("give --before PATH, --before-results DIR or both")
    return args


def main(argv=None):
    args = parse(argv)
    names = args.only or list(CASES)
    before = Path(args.before).resolve() if args.before else None
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        a = Path(args.before_results).resolve() if args.before_results else Path(tmp) / "before"
        b = Path(args.after_results).resolve() if args.after_results else Path(tmp) / "after"
        ra = run(before, a, names, "before", reuse=args.before_results is not None)
        rb = run(Path(args.after).resolve(), b, names, "after")
        lines = [line for name in names for line in compare_case(name, a, b, (ra[name], rb[name]), args.rtol)]
    print("\n".join(lines))
    bad = [line.split(":")[0] for line in lines if not line.startswith(" ") and "identical  [" not in line]
    print(f"{len(names) - len(bad)} of {len(names)} cases identical at rtol {args.rtol:g}", end="")
    print(f"{'; differing: ' + ', '.join(bad) if bad else ''} ({time.perf_counter() - t0:.0f} s)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())

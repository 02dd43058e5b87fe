"""Diff the results of two skroll trees on a set of scenes: every number of results.json (timings aside)
and every array of fields.vtu, relative to 1e-10.

    python benchmarks/compare_results.py --before PATH [--after PATH] [--rtol 1e-10]

Runs ``skroll static`` and ``skroll roll`` on the default scene and on coarse variants (stick, Gauss
contact points with the instantaneous modulus, the full ring, rk4, plane strain, the full model on a
flat road) with each tree's code (``PYTHONPATH``), then lists what differs.  This is how a
restructure shows that it changed no number (docs/numerics.md); keys present in one tree only are
listed as such.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import meshio
import numpy as np

COARSE = ["mesh.n_fine=16", "mesh.n_radial=3", "mesh.n_axial=2"]
CASES = {
    "static": ("static", []),
    "static_stick": ("static", ["contact.static_tangential=stick", *COARSE]),
    "static_inst": ("static", ["static.modulus=instantaneous", "contact.quadrature=gauss", *COARSE]),
    "roll": ("roll", []),
    "roll_ring": ("roll", ["mesh.full_revolution=true", *COARSE]),
    "roll_rk4": ("roll", ["rolling.integrator=rk4", "contact.quadrature=gauss", *COARSE]),
    "roll_ps": ("roll", ["mesh.plane_strain=true", "mesh.half_model=false", *COARSE]),
    "roll_full": ("roll", ["mesh.half_model=false", "drum.radius=inf", *COARSE]),
}
SKIPPED = ("time", "memory", "timing", "wall")


def run(tree, out):
    code = "import sys; from skroll.cli import main; sys.exit(main(sys.argv[1:]))"
    for name, (mode, overrides) in CASES.items():
        sets = [a for o in overrides for a in ("--set", o)]
        command = [sys.executable, "-c", code, mode, *sets, "--quiet", "--out", str(out / name)]
        subprocess.run(command, env=dict(os.environ, PYTHONPATH=str(tree)), capture_output=True, cwd=tree)


def walk(a, b, path, rtol, out):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if any(s in k for s in SKIPPED) or k.endswith("_s"):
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
    elif isinstance(a, (int, float)) and not isinstance(a, bool) and isinstance(b, (int, float)):
        if not (a == b or abs(a - b) <= rtol * max(abs(a), abs(b))):
            out.append((path, f"{a!r} against {b!r}"))
    elif a != b:
        out.append((path, f"{a!r} against {b!r}"))


def compare(before, after, rtol):
    lines = []
    for name in CASES:
        ra, rb = before / name / "results.json", after / name / "results.json"
        if not (ra.exists() and rb.exists()):
            lines.append(f"{name}: results missing ({'before' if not ra.exists() else 'after'})")
            continue
        out = []
        walk(json.loads(ra.read_text()), json.loads(rb.read_text()), "", rtol, out)
        ma, mb = meshio.read(ra.parent / "fields.vtu"), meshio.read(rb.parent / "fields.vtu")
        for kind, da, db in (("point", ma.point_data, mb.point_data), ("cell", ma.cell_data, mb.cell_data)):
            for k in sorted(set(da) & set(db)):
                x, y = (da[k], db[k]) if kind == "point" else (da[k][0], db[k][0])
                d = np.abs(x - y).max() / max(np.abs(x).max(), 1e-300)
                if d > rtol:
                    out.append((f"{kind}/{k}", f"relative {d:.2e}"))
        lines.append(f"{name}: {'identical' if not out else f'{len(out)} differences'}")
        lines += [f"    {p}: {m}" for p, m in out]
    return lines


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", required=True)
    parser.add_argument("--after", default=str(Path(__file__).resolve().parents[1]))
    parser.add_argument("--rtol", type=float, default=1e-10)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        a, b = Path(tmp) / "before", Path(tmp) / "after"
        run(Path(args.before).resolve(), a)
        run(Path(args.after).resolve(), b)
        print("\n".join(compare(a, b, args.rtol)))


if __name__ == "__main__":
    main()

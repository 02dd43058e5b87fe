"""Diff the figure tables of two ``paper_figures/make_all.py`` runs: every numeric cell of fig3.csv,
fig4.csv, fig5.csv and drum_radius.csv, relative to its own size.

    python benchmarks/compare_figures.py BEFORE_OUT AFTER_OUT [--rtol 1e-6]

Prints per table the largest relative difference |a − b| / max(|a|, |b|) over its cells (cells equal
as text, nan or inf in both, count as 0) and the column and row where it is; exits 1 if a table's
shape or text cells differ or a difference exceeds rtol.  Each point is solved to
``rolling.tolerance`` = 1e-6, so two runs whose warm starts differ agree to about that, not bit for bit.
"""

import argparse
import csv
import math
import sys
from pathlib import Path

TABLES = ("fig3.csv", "fig4.csv", "fig5.csv", "drum_radius.csv")


def _number(text):
    try:
        return float(text)
    except ValueError:
        return None


def difference(a, b):
    """Relative difference of two cells' texts: 0 if equal, None if not both numbers."""
    if a == b:
        return 0.0
    x, y = _number(a), _number(b)
    if x is None or y is None:
        return None
    if math.isnan(x) and math.isnan(y):
        return 0.0
    scale = max(abs(x), abs(y))
    return abs(x - y) / scale if scale > 0 else 0.0


def compare(before, after):
    """(largest relative difference, where, problems) of one table against another."""
    with open(before, newline="") as f:
        rows_a = list(csv.reader(f))
    with open(after, newline="") as f:
        rows_b = list(csv.reader(f))
    if len(rows_a) != len(rows_b) or rows_a[0] != rows_b[0]:
        return math.inf, "shape or header", [f"{len(rows_a)} against {len(rows_b)} rows"]
    worst, where, problems = 0.0, "", []
    for i, (ra, rb) in enumerate(zip(rows_a[1:], rows_b[1:]), start=1):
        for column, a, b in zip(rows_a[0], ra, rb):
            d = difference(a, b)
            if d is None:
                problems.append(f"row {i} {column}: {a!r} against {b!r}")
            elif d > worst:
                worst, where = d, f"row {i} {column} ({a} against {b})"
    return worst, where, problems


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--rtol", type=float, default=1e-6)
    args = parser.parse_args()
    failed = False
    for name in TABLES:
        worst, where, problems = compare(Path(args.before) / name, Path(args.after) / name)
        print(f"{name}: largest relative difference {worst:.2e} at {where or '-'}")
        for p in problems:
            print(f"  differs: {p}")
        failed |= bool(problems) or worst > args.rtol
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

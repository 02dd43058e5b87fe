"""Cost of the self-heating coupling against one rolling solve (the issue's targets: coupled steady
state ≤ 4× one rolling solve on the default mesh, a 30-minute warm-up ≤ 60 s on 2 cores).

    python benchmarks/heating_cost.py [--loads 6000,8500,11500] [--before REV] [--write]

Per load, in one process on one discretization: the fastest of two cold rolling solves, then
``steady_heating``; with ``--before REV`` also the coupling of ``skroll/thermal/heating.py`` at git revision
REV (its own default thermal.relaxation 0.5), the two alternating which goes first; and the
reference fixed point (``thermal.tolerance`` = 0.001 K) to which both answers are compared.  At the
last load ``warm_up`` over 30 minutes.  Writes ``benchmarks/results/heating_cost.md`` with ``--write``.
"""

import argparse
import importlib.util
import subprocess
import tempfile
import time
from pathlib import Path

from skroll import load_scene, solve_rolling
from skroll.model import resolve
from skroll.numerics.discretize import discretize
from skroll.thermal.heating import steady_heating, warm_up

REPO = Path(__file__).resolve().parent.parent
REFERENCE_TOLERANCE = 1e-3  # K


def heating_at(rev):
    """The module skroll/thermal/heating.py of git revision ``rev``, importable next to today's package."""
    text = subprocess.run(
        ["git", "show", f"{rev}:skroll/thermal/heating.py"], cwd=REPO, check=True, capture_output=True, text=True
    ).stdout
    path = Path(tempfile.mkdtemp()) / "heating_before.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("skroll.heating_before", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def timed(f, *args, **kwargs):
    """(f(...), wall time (s), CPU time of this process (s): the steadier figure on a shared machine)."""
    t, c = time.perf_counter(), time.process_time()
    out = f(*args, **kwargs)
    return out, time.perf_counter() - t, time.process_time() - c


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loads", default="6000,8500,11500")
    parser.add_argument("--before", default=None, help="git revision of the coupling to compare with")
    parser.add_argument("--write", action="store_true")
    return parser.parse_args()


def table_head(args, before):
    """The report's title, command line and the header of its table."""
    command = "python benchmarks/heating_cost.py" + (f" --before {args.before}" if before else "") + " --write"
    lines = [
        "# Self-heating: cost against one rolling solve",
        "",
        f"`{command}` (default mesh 48×8×6, 60 km/h, default [thermal]; 2 cores shared with other jobs: "
        "compare the ratios, measured in one process; wall-clock ratio, and in brackets the ratio of the "
        "process's CPU times, which the other jobs disturb less)",
        "",
    ]
    head = (
        "| load (N) | one rolling solve (s) | coupled (s) | ratio | coupling iterations | peak T (°C) "
        "| F_R cold → hot (N) |"
    )
    if before:
        head += f" before {args.before}: coupled (s) | ratio | iterations | peak T (°C) | F_R hot (N) |"
    head += " reference peak T (°C) | reference F_R hot (N) |"
    return lines + [head, "|" + "---:|" * (head.count("|") - 1)]


def load_row(i, load, before):
    """(table row, scene, discretization) of one load: one rolling solve, the coupling(s), the reference."""
    scene = load_scene(overrides=[f"operation.load={load}"])
    disc = discretize(resolve(scene).geometry)
    one = [timed(solve_rolling, scene, disc=disc)[1:] for _ in range(2)]
    wall, cpu = min(t[0] for t in one), min(t[1] for t in one)
    runs = {}
    order = ["new", "before"] if i % 2 == 0 else ["before", "new"]
    for which in order if before else ["new"]:
        if which == "new":
            runs["new"] = timed(steady_heating, scene, disc=disc)
        else:
            old_scene = load_scene(overrides=[f"operation.load={load}", "thermal.relaxation=0.5"])
            runs["before"] = timed(before.steady_heating, old_scene, disc=disc)
    ref = steady_heating(
        load_scene(overrides=[f"operation.load={load}", f"thermal.tolerance={REFERENCE_TOLERANCE}"]), disc=disc
    ).thermal
    h, coupled, coupled_cpu = runs["new"]
    th = h.thermal
    row = (
        f"| {load:.0f} | {wall:.2f} | {coupled:.2f} | {coupled / wall:.2f} ({coupled_cpu / cpu:.2f}) "
        f"| {th['coupling_iterations']} "
        f"| {th['peak_temperature_C']:.2f} | {th['rolling_resistance_cold_N']:.1f} → "
        f"{th['rolling_resistance_hot_N']:.2f} |"
    )
    if before:
        hb, tb, tb_cpu = runs["before"]
        b = hb.thermal
        row += (
            f" {tb:.2f} | {tb / wall:.2f} ({tb_cpu / cpu:.2f}) | {b['coupling_iterations']} "
            f"| {b['peak_temperature_C']:.2f} "
            f"| {b['rolling_resistance_hot_N']:.2f} |"
        )
    row += f" {ref['peak_temperature_C']:.2f} | {ref['rolling_resistance_hot_N']:.2f} |"
    return row, scene, disc


def main():
    args = parse_args()
    before = heating_at(args.before) if args.before else None
    lines = table_head(args, before)
    loads = [float(v) for v in args.loads.split(",")]
    for i, load in enumerate(loads):
        row, scene, disc = load_row(i, load, before)
        lines.append(row)
        print(row, flush=True)
    w, seconds, cpu_seconds = timed(warm_up, scene, 30, disc=disc)
    lines += [
        "",
        f"30-minute warm-up at {loads[-1]:.0f} N: {seconds:.1f} s ({cpu_seconds:.1f} s CPU), "
        f"{w.thermal['coupling_iterations']} rolling solves, peak {w.thermal['peak_temperature_C']:.1f} °C.",
    ]
    lines += [
        "",
        "The coupling: each step the fixed point of the source at the last solve's displacement (docs/model.md "
        "§10.4); before: the Aitken-relaxed fixed point. Reference: today's coupling at thermal.tolerance = "
        f"{REFERENCE_TOLERANCE:g} K. One rolling solve: the faster of two cold solves; the coupled time "
        "includes its own cold solve.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write:
        (REPO / "benchmarks" / "results" / "heating_cost.md").write_text(text)


if __name__ == "__main__":
    main()

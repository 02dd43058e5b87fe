"""Cost of the self-heating coupling against one rolling solve (the issue's targets: coupled steady
state ≤ 4× one rolling solve on the default mesh, a 30-minute warm-up ≤ 60 s on 2 cores).

    python benchmarks/heating_cost.py [--loads 6000,8500,11500] [--write]

Per load, in one process on one discretization: the fastest of two cold rolling solves, then
``steady_heating`` and, at the last load, ``warm_up`` over 30 minutes; writes
``benchmarks/results/heating_cost.md`` with ``--write``.
"""

import argparse
import time
from pathlib import Path

from skroll import load_scene, solve_rolling
from skroll.discretize import discretize
from skroll.heating import steady_heating, warm_up


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loads", default="6000,8500,11500")
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    lines = [
        "# Self-heating: cost against one rolling solve",
        "",
        "`python benchmarks/heating_cost.py` (default mesh 48×8×6, 60 km/h, default [thermal]; 2 cores)",
        "",
        "| load (N) | one rolling solve (s) | coupled steady state (s) | ratio | coupling iterations "
        "| peak T (°C) | F_R cold → hot (N) |",
        "|---:|---:|---:|---:|---:|---:|---|",
    ]
    loads = [float(v) for v in args.loads.split(",")]
    for load in loads:
        scene = load_scene(overrides=[f"operation.load={load}"])
        disc = discretize(scene)
        one = []
        for _ in range(2):
            t = time.perf_counter()
            solve_rolling(scene, disc=disc)
            one.append(time.perf_counter() - t)
        t = time.perf_counter()
        h = steady_heating(scene, disc=disc)
        coupled = time.perf_counter() - t
        th = h.thermal
        lines.append(
            f"| {load:.0f} | {min(one):.2f} | {coupled:.2f} | {coupled / min(one):.2f} | {th['coupling_iterations']} "
            f"| {th['peak_temperature_C']:.1f} | {th['rolling_resistance_cold_N']:.1f} → "
            f"{th['rolling_resistance_hot_N']:.1f} |"
        )
    t = time.perf_counter()
    w = warm_up(scene, 30, disc=disc)
    lines += [
        "",
        f"30-minute warm-up at {loads[-1]:.0f} N: {time.perf_counter() - t:.1f} s, "
        f"{w.thermal['coupling_iterations']} rolling solves, peak {w.thermal['peak_temperature_C']:.1f} °C.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write:
        (Path(__file__).resolve().parent / "results" / "heating_cost.md").write_text(text)


if __name__ == "__main__":
    main()

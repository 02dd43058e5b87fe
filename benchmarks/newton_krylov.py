"""Anderson against a Newton–Krylov step on the rolling fixed point, from the same iterate.

    python benchmarks/newton_krylov.py [--write]

The outer iteration x → G(x) (one march of e^v and one frozen-set solve, ``skroll.rolling.step.iterate``)
is run as the solver runs it until the contact set has stopped changing (its first iterate with
no set change and a relative change below 10⁻²). From there the set is frozen and the march is
implicit, and two methods go on from the same x:

* Anderson (the solver's, ``rolling.anderson_depth``);
* Jacobian-free Newton–Krylov on F(x) = G(x) − x (``scipy.optimize.newton_krylov``, GMRES, no
  line search): G already contains the frozen-set solve, so the frozen-set solve is the
  preconditioner the issue names; every Krylov vector costs one evaluation of G, as an Anderson
  iteration does.

Each evaluation of G is counted and the error of its input is measured against a solve to
``rolling.tolerance`` = 10⁻¹⁰ (max-norm of u relative to max |u|). On the paper's scene and the two
hard cases (ε0 = 10⁻⁴, Rd = 400 mm), default mesh. Writes benchmarks/results/newton_krylov.md with
``--write``.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import scipy.optimize as so

from skroll.model import resolve
from skroll.numerics.accelerate import Anderson
from skroll.numerics.discretize import discretize
from skroll.numerics.traction import TangentialLaw
from skroll.rolling import iteration, policies, solve_rolling, step
from skroll.rolling.state import setup
from skroll.scene import load_scene

HERE = Path(__file__).resolve().parent
CASES = {"paper": [], "eps0 = 1e-4": ["rubber.epsilon0=1e-4"], "Rd = 400 mm": ["drum.radius=400"]}
TOLERANCE = 1e-6  # the solver's rolling.tolerance
MAX_EVALUATIONS = 40


def frozen_map(scene):
    """(G, x): the map with the contact set frozen where it stopped changing, implicit march, and that iterate."""
    model = resolve(scene)
    disc = discretize(model.geometry)
    ops, state = setup(model, disc, None, TangentialLaw.of(model.operation, model.contact))
    opts = model.rolling
    anderson, x, rel, it = Anderson(opts.anderson_depth), None, 1.0, 0
    while True:
        it += 1
        policies.choose_integrator(state.march, rel, opts)
        out = step.iterate(ops, state, x)
        rel = iteration.relative_change(out.u, x, disc.n_dofs)
        if x is not None and out.changes == 0 and rel < 1e-2:
            break
        if out.changes or x is None:  # the map changed: restart the acceleration, as the solver does
            anderson.reset()
            x = out.x
        else:
            x = anderson.update(x, out.x)
    state.contact.pinning.pin(np.ones(state.contact.active.shape, bool), state.contact.active)  # the set from here on
    state.march.next_integrator, state.march.rk4_allowed = "implicit", False

    def G(x):
        return step.iterate(ops, state, x).x

    return G, out.x, disc.n_dofs, it


def error(x, u_ref, n):
    return float(np.abs(x[:n] - u_ref).max() / np.abs(u_ref).max())


def run_anderson(G, x, depth, u_ref, n):
    acc, trace = Anderson(depth), []
    for _ in range(MAX_EVALUATIONS):
        trace.append(error(x, u_ref, n))
        if trace[-1] < TOLERANCE:
            break
        x = acc.update(x, G(x))
    return trace


def run_newton_krylov(G, x, u_ref, n):
    trace = []

    def F(y):
        trace.append(error(y, u_ref, n))
        if len(trace) > MAX_EVALUATIONS:
            raise StopIteration
        return G(y) - y

    try:
        # stop on the solver's measure: F is the change of one iteration; its size is the error of G(x)
        so.newton_krylov(F, x, method="gmres", line_search=None, f_tol=TOLERANCE * np.abs(x[:n]).max(),
                         inner_maxiter=10, maxiter=MAX_EVALUATIONS)  # fmt: skip
    except (StopIteration, so.NoConvergence):
        pass
    return trace


def evaluations_to(trace, tol=TOLERANCE):
    """Evaluations of G spent before an input within tol of the reference (None: never)."""
    return next((k for k, e in enumerate(trace) if e < tol), None)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true")
    args = parser.parse_args()
    lines = [
        "# Anderson against Newton–Krylov on the rolling fixed point",
        "",
        f"`python benchmarks/newton_krylov.py{' --write' if args.write else ''}` (default mesh; error: "
        "max |u − u_ref| / max |u_ref|, u_ref solved to rolling.tolerance = 1e-10; "
        "evaluations of G = marches + frozen-set solves)",
        "",
        "| case | iterations to a frozen set | its error there | Anderson: evaluations to 1e-6 | "
        "Newton–Krylov: evaluations to 1e-6 | Anderson errors | Newton–Krylov errors | time (s) |",
        "|---|---:|---:|---:|---:|---|---|---:|",
    ]
    for name, extra in CASES.items():
        t = time.perf_counter()
        scene = load_scene(overrides=extra)
        u_ref = solve_rolling(load_scene(overrides=extra + ["rolling.tolerance=1e-10"])).start.x
        G, x, n, it = frozen_map(scene)
        u_ref = u_ref[:n]
        a = run_anderson(G, x, scene["rolling"]["anderson_depth"], u_ref, n)
        G, x, n, it = frozen_map(scene)  # the same start again, its own state
        k = run_newton_krylov(G, x, u_ref, n)

        def fmt(trace):
            return ", ".join(f"{e:.1e}" for e in trace)

        lines.append(
            f"| {name} | {it} | {a[0]:.1e} | {evaluations_to(a)} | {evaluations_to(k)} | {fmt(a)} | {fmt(k)} | "
            f"{time.perf_counter() - t:.0f} |"
        )
        print(lines[-1], file=sys.stderr, flush=True)
    report = "\n".join(lines) + "\n"
    print(report)
    if args.write:
        (HERE / "results" / "newton_krylov.md").write_text(report)


if __name__ == "__main__":
    main()

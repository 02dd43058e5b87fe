"""Characteristic curves: F2(κ) against the slip ratio, F3(α) and M_z(α) against the slip angle
(``skroll curve``; docs/model.md §9.5, §9.8).

A curve is one operating-point variable over ``points`` values, for a list of friction
coefficients μ:

- ``"longitudinal"``: the slip ratio κ = ``operation.slip_ratio`` (1), every point with
  ``operation.drive = "slip_ratio"``; F2 is the drum's force on the tire along e2 (> 0 braking,
  < 0 driving, κ > 0 drives).
- ``"lateral"``: the slip angle α = ``operation.slip_angle`` (deg), the base scene's drive as it
  is; needs the full model (``mesh.half_model = false``).

The values run from −max to +max (``symmetric``, the default: an odd number of points, 0 in the
middle, so that the curve's oddness about free rolling is visible) or from 0 to +max. The adhesion
curve μ = inf is always solved (the reference of every finite μ), then the μ given, in order.

Every μ is two warm chains from free rolling outward, 0 → +max and 0 → −max, each point started
from its neighbour (:func:`skroll.studies.sweep.solve_chain`; a slip-ratio solve started from a point of
the same curve goes on from its κ and R_e, docs/model.md §9.7); the chains run in parallel processes
(``jobs``) and depend on the values only, never on ``jobs``, so the results are the same whatever
``jobs``. The − chain solves the point 0 again as its own start (the same cold solve); the row of
the + chain is kept. Points are solved with ``rolling.keep_unconverged = true``: an unconverged
point is kept in the table with its last numbers, ``converged = 0`` and its reason; a point that
fails without a result (an error) is kept with empty numbers and its reason.

:func:`run_curve` returns the rows (:data:`COLUMNS` as dict keys); :func:`write_curve` writes
``<kind>.csv`` and ``<kind>.png``.
"""

import csv
import math
import sys
from dataclasses import dataclass

import numpy as np

from ..output import atomic_write, open_atomic, prepare_out_dir
from ..scene import as_scene
from .runners import _run_locally, check_arguments
from .sweep import _check_sizes

#: most values of one curve per μ
MAX_CURVE_POINTS = 101
#: the most μ of one curve (inf included)
MAX_MUS = 8


class CurveError(ValueError):
    """A malformed curve specification (kind, points, max, μ, a scene that cannot carry the variable)."""


@dataclass(frozen=True)
class Variable:
    """The operating-point variable of a curve kind: its scene field, CSV column, label and open bound."""

    field: str
    column: str
    label: str
    name: str  # of |value| in messages
    bound: float  # |value| < bound (the scene field's range)
    overrides: tuple = ()  # fixed scene fields of every point


KINDS = {
    "longitudinal": Variable(
        "operation.slip_ratio",
        "kappa",
        "slip ratio κ (1)",
        "|kappa|",
        1.0,
        (("operation.drive", "slip_ratio"),),
    ),
    "lateral": Variable("operation.slip_angle", "alpha_deg", "slip angle α (deg)", "|alpha| (degrees)", 45.0),
}

#: the numbers of a row after the variable's column
COLUMNS = [
    "mu",
    "F2_N",
    "F3_N",
    "Mz_Nmm",
    "F1_N",
    "sliding_fraction",
    "friction_force_N",
    "F_R_N",
    "converged",
    "trusted",
    "iterations",
    "seconds",
    "reason",
]


def curve_values(max_value, points, symmetric=True):
    """The variable's values: ``points`` from −max to max (symmetric, odd points) or from 0 to max."""
    if isinstance(points, bool) or not isinstance(points, int):
        raise CurveError(f"--points (points) = {points!r}: must be a whole number")
    low = 3 if symmetric else 2
    if not low <= points <= MAX_CURVE_POINTS or (symmetric and points % 2 == 0):
        what = "an odd number from 3" if symmetric else "from 2"
        raise CurveError(
            f"--points (points) = {points}: must be {what} to {MAX_CURVE_POINTS}"
            + (" (symmetric about 0: 0 in the middle)" if symmetric else "")
        )
    values = np.linspace(-max_value if symmetric else 0.0, max_value, points)
    values[np.abs(values) < 1e-15 * max_value] = 0.0  # an exact 0: the chains' root is free rolling
    return [round(float(v), 12) for v in values]


def check_curve(base_scene, kind, max_value, mus):
    """(Variable, μ list with inf first) of a valid curve, else CurveError naming the option and range."""
    if kind not in KINDS:
        raise CurveError(f"kind {kind!r}: must be one of {', '.join(KINDS)}")
    var = KINDS[kind]
    if isinstance(max_value, bool) or not isinstance(max_value, (int, float)) or not math.isfinite(max_value):
        raise CurveError(f"--max (max) = {max_value!r}: must be a finite number")
    if not 0 < max_value < var.bound:
        raise CurveError(
            f"--max (max) = {max_value:g}: the largest {var.name} must be in (0, {var.bound:g}) "
            f"({var.field} runs from -max to max)"
        )
    out = [math.inf]
    for mu in mus:
        if isinstance(mu, bool) or not isinstance(mu, (int, float)) or not mu > 0:
            raise CurveError(f"--mu (mus) = {mu!r}: a friction coefficient must be > 0 (inf = adhesion)")
        if float(mu) not in out:
            out.append(float(mu))
    if len(out) > MAX_MUS:
        raise CurveError(f"--mu (mus): {len(out)} friction coefficients with inf, at most {MAX_MUS}")
    mesh = base_scene["mesh"]
    if kind == "lateral" and (mesh["half_model"] or mesh["plane_strain"]):
        raise CurveError(
            "lateral curve: operation.slip_angle != 0 needs the full model: set mesh.half_model = false"
            + (" and mesh.plane_strain = false" if mesh["plane_strain"] else "")
            + " (--set mesh.half_model=false)"
        )
    return var, out


def _scene(base, var, mu, value):
    fields = {**dict(var.overrides), "contact.friction_coefficient": mu, var.field: value}
    return as_scene(base, {**fields, "rolling.keep_unconverged": True})


def plan(base_scene, kind, max_value, points=11, mus=(), symmetric=True):
    """The curve's points [(μ, value, scene)], its chains (lists of point indices; the − chain's
    head is the point 0 again, solved as its start) and the Variable; errors before anything runs."""
    base = as_scene(base_scene)
    var, mu_list = check_curve(base, kind, max_value, mus)
    values = curve_values(max_value, points, symmetric)
    tasks, chains = [], []
    for mu in mu_list:
        first = len(tasks)
        tasks += [(mu, v, _scene(base, var, mu, v)) for v in values]
        zero = first + values.index(0.0)
        up = list(range(zero, first + len(values)))
        down = list(range(zero, first - 1, -1))
        chains += [c for c in (up, down) if len(c) > 1]
    return tasks, chains, var


def run_curve(base_scene, kind, max_value, points=11, mus=(), symmetric=True, jobs=None, progress=True, force=False):
    """Solve a characteristic curve (see the module docstring); returns its rows, in (μ, value) order.

    base_scene : a scene dict, TOML path or None (the paper's scene).
    kind : ``"longitudinal"`` (κ) or ``"lateral"`` (α, deg).
    max_value : the largest |κ| (in (0, 1)) or |α| (deg, in (0, 45)).
    points : values per μ (symmetric: odd, 3 to MAX_CURVE_POINTS).
    mus : finite friction coefficients (> 0) besides the adhesion curve μ = inf.
    jobs : local worker processes for the chains (default: all cores; 1: this process).
    progress : one line per finished point on stderr (False: silent; or a stream).
    force : do not refuse a mesh the size guard (``skroll.checks.size``) finds too large for this
        machine's memory shared by the jobs (SizeError, before anything runs).
    """
    check_arguments(
        "run_curve", kind=(kind, "text"), max_value=(max_value, "number"), points=(points, "int"),
        mus=(mus, "numbers"), jobs=(jobs, "int"),
    )  # fmt: skip
    tasks, chains, var = plan(base_scene, kind, max_value, points, mus, symmetric)
    if not force:
        _check_sizes([t[2] for t in tasks], "roll", jobs)
    stream = sys.stderr if progress is True else (progress or None)
    rows = [None] * len(tasks)
    done = [0]

    def finish(i, raw):
        if rows[i] is None:  # the − chain's head repeats the + chain's point 0
            rows[i] = _row(var, *tasks[i][:2], raw)
            done[0] += 1
            if stream is not None:
                r = rows[i]
                state = "converged" if r["converged"] else f"NOT CONVERGED ({r['reason']})"
                if raw.get("summary") is None:
                    state = f"FAILED ({r['reason']})"
                print(
                    f"[curve] {done[0]}/{len(tasks)} {var.column} = {tasks[i][1]:g}, mu = {tasks[i][0]:g}: {state}",
                    file=stream,
                    flush=True,
                )

    args = [[(tasks[i][2], "roll", None, False) for i in c] for c in chains]
    _run_locally(chains, args, finish, jobs, None)
    return rows


def _row(var, mu, value, raw):
    """A curve row from a sweep chain's row (its summary; None for a point that raised)."""
    s = raw.get("summary")
    row = {var.column: value, **dict.fromkeys(COLUMNS)}
    row.update(mu=mu, converged=0, trusted=0, reason=raw.get("error", ""))
    if s is None:
        return row
    t, r = s["traction"], s["rolling"]
    row.update(
        F2_N=t["longitudinal_force_N"],
        F3_N=t["lateral_force_N"],
        Mz_Nmm=t["aligning_moment_Nmm"],
        F1_N=s["load_N"],
        sliding_fraction=t["sliding_fraction"],
        friction_force_N=t["friction_force_N"],
        F_R_N=r["rolling_resistance_N"],
        converged=int(bool(s["converged"])),
        trusted=int(bool(s["quality"]["trusted"])),
        iterations=s["solver"]["iterations"],
        seconds=s["solver"]["wall_time_s"],
        reason=s.get("reason", "") if not s["converged"] else "; ".join(s["quality"]["reasons"]),
    )
    return row


def write_csv(rows, kind, path):
    """The curve's table: the variable's column, then :data:`COLUMNS`; inf as inf, missing empty."""
    names = [KINDS[kind].column] + COLUMNS
    with open_atomic(path, newline="") as file:
        writer = csv.writer(file)
        writer.writerow(names)
        for row in rows:
            writer.writerow([_cell(row.get(n)) for n in names])
    return path


def read_csv(path, kind):
    """The rows :func:`write_csv` wrote (numbers as floats, the counts as ints, empty cells None)."""
    counts = ("converged", "trusted", "iterations")
    with open(path, newline="") as file:
        rows = list(csv.DictReader(file))
    names = [KINDS[kind].column] + COLUMNS
    return [{n: _parsed(n, r.get(n, ""), counts) for n in names} for r in rows]


def _parsed(name, text, counts):
    if name == "reason":
        return text
    if text == "":
        return None
    return int(text) if name in counts else float(text)


def _cell(value):
    if value is None:
        return ""
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return str(value).replace("\n", " ")


def mu_label(mu):
    return "μ = ∞ (adhesion)" if math.isinf(mu) else f"μ = {mu:g}"


def plot(rows, kind, load, axes):
    """Draw the curve on axes: longitudinal [F2 axes], lateral [F3 axes, M_z axes]; ±μ F1 (N) dashed
    for every finite μ; open markers: points not converged or not trusted (their numbers kept, the
    reason in the CSV); a point that failed without numbers is not drawn."""
    var = KINDS[kind]
    panels = [("F2_N", 1.0, "$F_2$ (N), drum on tire along $e_2$")]
    if kind == "lateral":
        panels = [("F3_N", 1.0, "lateral force $F_3$ (N)"), ("Mz_Nmm", 1e-3, "aligning moment $M_z$ (N·m)")]
    mus = list(dict.fromkeys(r["mu"] for r in rows))
    for ax, (column, scale, ylabel) in zip(axes, panels):
        for k, mu in enumerate(mus):
            pts = [r for r in rows if r["mu"] == mu and r[column] is not None]
            x = [r[var.column] for r in pts]
            y = [scale * r[column] for r in pts]
            color = f"C{k}"
            ax.plot(x, y, "-", color=color, lw=1.2, label=mu_label(mu))
            ok = [r["converged"] == 1 and r["trusted"] == 1 for r in pts]
            ax.plot([a for a, c in zip(x, ok) if c], [b for b, c in zip(y, ok) if c], "o", color=color, ms=4)
            bad = [(a, b) for a, b, c in zip(x, y, ok) if not c]
            if bad:
                ax.plot(
                    *zip(*bad), "o", mfc="white", color=color, ms=5, label=f"{mu_label(mu)}: not converged or untrusted"
                )
            if math.isfinite(mu) and column != "Mz_Nmm":
                for sign in (1, -1):
                    ax.axhline(sign * mu * load, color=color, ls="--", lw=0.8)
        if any(math.isfinite(mu) for mu in mus) and column != "Mz_Nmm":
            ax.plot([], [], "k--", lw=0.8, label="±μ $F_1$")
        ax.axhline(0.0, color="gray", lw=0.5)
        ax.axvline(0.0, color="gray", lw=0.5)
        ax.set_xlabel(var.label)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return axes


def write_curve(rows, kind, load, out_dir, title=""):
    """``out_dir/<kind>.csv`` and ``out_dir/<kind>.png``; returns their paths."""
    from matplotlib.figure import Figure  # no pyplot: no backend or global figure state

    out = prepare_out_dir(out_dir, outputs=())  # the curve's own files are replaced atomically
    csv_path = write_csv(rows, kind, out / f"{kind}.csv")
    n = 2 if kind == "lateral" else 1
    fig = Figure(figsize=(6.4 * n, 4.8))
    plot(rows, kind, load, fig.subplots(1, n, squeeze=False)[0])
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    png = atomic_write(out / f"{kind}.png", lambda tmp: fig.savefig(tmp, dpi=120))
    return csv_path, png

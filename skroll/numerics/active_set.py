"""The contact loop that the static and the rolling solve share (docs/model.md §5, §8).

Both iterate on the active set Ω_c = {g° − u_n > 0} of the tread points; for a frozen
set the penalty problem is linear, its matrix K + Cᵀ Wn C (+ tangential terms) has
one sparsity pattern for every set, and the load condition is one row of a small
dense system (``closure.bordered_solve``).  Here: the initial set, the detection of
a set that cycles, the load row, the factorization of the current set with its
statistics, and the one non-convergence policy: a solve that does not converge
raises its ``NotConverged`` error with the iteration history, unless the scene asks
to keep it (``static.keep_unconverged``, ``rolling.keep_unconverged``); then the
result is returned marked ``converged = false`` with the reason.
"""

import logging
import time
from dataclasses import dataclass, replace

import numpy as np

from .assembly import weighted_gram
from .discretize import GEOMETRY
from .linsolve import linear_solver
from .lowrank import DIRECT_METHODS, LowRankError, UpdatedSolve, break_even_rank, set_change

log = logging.getLogger(__name__)


class NotConverged(RuntimeError):
    """A solve did not converge; ``history`` holds its iterations (dicts)."""

    def __init__(self, message, history=()):
        super().__init__(message)
        self.history = list(history)


class ContactNotConverged(NotConverged):
    """The static active set did not settle within solver.max_iterations, or cycled."""


# pressure at points on the wrong side of a frozen contact set, over the peak pressure, that the
# pinning tolerates (and the quality gate's limit, checks.quality.LIMITS)
INCONSISTENT_PRESSURE = 0.01


def not_converged(error, reason, history, keep):
    """The policy: raise ``error(reason, history)``, or, when ``keep``, warn and go on."""
    if not keep:
        raise error(reason, history)
    log.warning("not converged (result kept and marked): %s", reason)


def initial_active_set(disc):
    """The tread points that a rigid approach of 1 % of the rubber thickness would close."""
    tire = disc.geometry.tire
    return disc.tread.gap_shape + 0.01 * (tire.outer_radius - tire.inner_radius) > 0


class SetHistory:
    """The active sets met so far: a set met again means the iteration cycles."""

    def __init__(self):
        self._seen = set()
        self._sets = []  # (key, set) in the order met

    def repeats(self, active):
        """Record ``active``; True if it was met before."""
        return self.cycle_members(active) is not None

    def cycle_members(self, active):
        """Record ``active``; if it was met before, the points that differ among the sets met since its
        first visit (the cycle's members, a bool array), else None."""
        active = np.asarray(active, dtype=bool)
        key = active.tobytes()
        first = next((i for i, (k, _) in enumerate(self._sets) if k == key), None) if key in self._seen else None
        self._seen.add(key)
        self._sets.append((key, active.copy()))
        if first is None:
            return None
        cycle = np.stack([a for _, a in self._sets[first:]])
        return cycle.any(axis=0) & ~cycle.all(axis=0)


class ContactPinning:
    """The points of a cycling contact set kept at a decision, and the pinnings converged on (docs/model.md §8.4).

    ``pin(members, active)``: the cycle's members keep their decision in ``active`` (added to any
    pinned before); ``apply(active)``: the set with the pinned decisions in place; ``retry``: at a
    converged state, whether another pinning is to be solved for.  The decision pinned is the
    cycle's member met last, not the one that fits best: a point just past a braking patch's exit,
    out, is pressed in by several times the peak pressure, and in it holds with a small tension.
    So the pinned points on the wrong side past ``INCONSISTENT_PRESSURE`` are flipped;
    of at most ``TRIES`` pinnings converged on, the one with the least wrong-side pressure is
    restored and accepted at its next convergence (its free points may have moved, so the very set
    recorded need not come back).
    """

    TRIES = 3

    def __init__(self):
        self.pinned = None  # (n_points,) bool, None before a cycle
        self.frozen = None  # the pinned points' decisions (in contact or not)
        self._converged = []  # (wrong-side pressure over the peak, set key, frozen) per pinning converged on
        self._restored = False

    def pin(self, members, active):
        self.pinned = members if self.pinned is None else self.pinned | members
        self.frozen = active.copy() if self.frozen is None else np.where(members, active, self.frozen)

    def apply(self, active):
        return active if self.pinned is None else np.where(self.pinned, self.frozen, active)

    def retry(self, active, overlap, per_peak):
        """True (and the decisions changed) if another pinning is to be solved for.

        active: the converged set; overlap: g° − u_n there (mm); per_peak: kn / peak pressure (1/mm).
        """
        if self._restored:
            return False
        wrong = (overlap > 0) != active
        worst = per_peak * np.abs(overlap[wrong]).max(initial=0.0)
        key = active.tobytes()
        if not any(k == key for _, k, _ in self._converged):
            self._converged.append((worst, key, self.frozen.copy()))
        flip = wrong & self.pinned
        if worst <= INCONSISTENT_PRESSURE or not flip.any():
            return False
        flipped = (active ^ flip).tobytes()
        if len(self._converged) < self.TRIES and not any(k == flipped for _, k, _ in self._converged):
            log.info("contact: %d pinned point(s) on the wrong side (%.2g of the peak pressure); flipped",
                     int(flip.sum()), worst)  # fmt: skip
            self.frozen = self.frozen ^ flip
            return True
        best = min(self._converged, key=lambda t: t[0])
        if best[1] == key:
            return False
        self.frozen, self._restored = best[2], True
        return True


def load_row(disc, Wn, target):
    """The load condition mirror Σ Wn (g_shape + u0 − C u) = F1 as (a, b_u0, c): a·u + b_u0 u0 = c.

    Wn: penalty weights kn·w on the active points (N/mm); target: F1 (N).
    """
    mirror = disc.mirror
    return -mirror * (disc.normal.T @ Wn), mirror * Wn.sum(), target - mirror * (Wn @ disc.tread.gap_shape)


@dataclass
class Start:
    """What a later solve on the same geometry starts from (docs/numerics.md#warm-starts).

    mode: "static" or "rolling"; disc: the discretization; operators: (moduli key,
    K, penalty assembly), reused when the moduli are the same; system: what
    ``ContactSystem.handover`` gave, whose symbolic analysis the next solve takes
    over (consumed by it); active: the contact set; x: the solve's unknowns (rolling
    (u, u0, s, c, d), static (u, u0)); ev_last: a closed ring's end state, or None.
    """

    mode: str
    disc: object
    operators: tuple
    system: dict
    active: np.ndarray
    x: np.ndarray
    ev_last: np.ndarray = None


def extrapolated(before, last, ratio):
    """The secant predictor: the Start ``last`` moved on ``ratio`` times its step from ``before``.

    x = x_last + ratio (x_last − x_before), and a closed ring's end state likewise; the contact set,
    operators and factorization are the last's (the first iteration decides the set afresh).  ``last``
    itself when the two are not comparable: another mode or mesh, or another number of unknowns.
    """
    if before.mode != last.mode or before.disc is not last.disc or before.x.shape != last.x.shape:
        return last
    ev_last = last.ev_last
    if ev_last is not None and before.ev_last is not None:
        ev_last = last.ev_last + ratio * (last.ev_last - before.ev_last)
    return replace(last, x=last.x + ratio * (last.x - before.x), ev_last=ev_last)


def usable_start(start, geometry, mode):
    """The ``Start`` of ``start`` (a Result, a Start or None) if it fits the geometry's tire, drum and mesh
    (``skroll.model.Geometry``) and the mode, else None."""
    start = getattr(start, "start", start)
    if start is None:
        return None
    if start.mode != mode or any(getattr(start.disc.geometry, s) != getattr(geometry, s) for s in GEOMETRY):
        log.info("warm start ignored: it was solved for another geometry or mode; starting from rest")
        return None
    return start


def rubber_key(moduli):
    """What the stiffness depends on: (K, G_eff) in MPa."""
    return tuple(float(v) for v in moduli)


def stiffness_and_assembly(disc, bulk_modulus, shear_modulus, tangential, start=None):
    """K(G) constrained and the fixed-pattern assembly of K + penalty terms, from ``start`` when it has them.

    tangential: the tangential operators of the penalty terms after the normal one (T2[, T3]).
    """
    key = rubber_key((bulk_modulus, shear_modulus))
    if start is not None and start.operators[0] == key and len(start.operators) == 3:
        return start.operators[1], start.operators[2]
    K = disc.stiffness(shear_modulus, bulk_modulus)
    return K, weighted_gram(K, [disc.normal] + list(tangential))


class ContactSystem:
    """The factorization of the matrix of the current contact set, and what it cost.

    ``factorize(A, weights, operators)`` replaces it: when the penalty weights changed at
    few points, by a low-rank (Woodbury) update of the kept factorization (``lowrank``,
    up to its measured break-even rank), else by a refactorization (on the same sparsity
    pattern PARDISO redoes only the numerical phase).  Calling the object solves for one
    or more right-hand sides, with the ``SolverOptions`` ``opts``.  ``previous``:
    what an earlier solve's ``handover`` gave, whose symbolic analysis is kept.
    ``stats`` has linear_solves, factorizations, lowrank_updates, cg_iterations and
    linear_method; ``setup_s`` and ``solve_s`` the time spent (s).
    """

    def __init__(self, disc, opts, previous=None):
        self._options = dict(
            method=opts.linear, rtol=opts.rtol, maxiter=opts.max_cg_iterations, near_nullspace=disc.rigid_modes
        )
        self._solver = None if previous is None else previous.pop("solver", None)
        self._A = self._weights = None  # the matrix solved for, and its penalty weights
        self.stats = {"linear_solves": 0, "factorizations": 0, "lowrank_updates": 0, "cg_iterations": []}
        self.setup_s = self.solve_s = 0.0

    def factorize(self, A, weights=None, operators=None):
        """Solve with A from now on; ``weights``/``operators`` (as given to ``weighted_gram``) allow an update."""
        t = time.perf_counter()
        try:
            self._update(A, weights, operators)
        except LowRankError:
            self._refactorize(A)
        self._A, self._weights = A, None if weights is None else tuple(np.array(w) for w in weights)
        self.setup_s += time.perf_counter() - t

    def _update(self, A, weights, operators):
        if weights is None or self._weights is None or self.stats.get("linear_method") not in DIRECT_METHODS:
            raise LowRankError("no kept factorization to update", "rank")
        X, dw, keys = set_change(operators, self._weights, weights)
        self._solver = UpdatedSolve(
            self._solver, X, dw, keys=keys, A=A, rtol=self._options["rtol"], max_rank=break_even_rank(A.shape[0])
        )
        self.stats["linear_solves"] += self._solver.base_columns
        self.stats["lowrank_updates"] += 1

    def _refactorize(self, A):
        self._retire()
        options = dict(self._options)
        base = getattr(self._solver, "base", self._solver)  # PARDISO keeps its analysis in the factorized base
        self._solver = linear_solver(A, options.pop("method"), reuse=base, **options)
        self.stats["factorizations"] += 1
        self.stats["linear_method"] = self._solver.method

    def __call__(self, rhs):
        t = time.perf_counter()
        try:
            x = self._solver(rhs)
        except LowRankError:  # the update missed its tolerance on this right-hand side: refactorize
            self._refactorize(self._A)
            x = self._solver(rhs)
        self.stats["linear_solves"] += 1 if rhs.ndim == 1 else rhs.shape[1]
        self.solve_s += time.perf_counter() - t
        return x

    def handover(self):
        """The factorization, for a later solve to take over (its statistics stay here)."""
        self._retire()
        solver, self._solver = getattr(self._solver, "base", self._solver), None
        return {"solver": solver}

    def _retire(self):
        if self._solver is not None:
            self.stats["cg_iterations"] += list(self._solver.iterations)
            self._solver.iterations.clear()  # counted once, whoever takes the solver over

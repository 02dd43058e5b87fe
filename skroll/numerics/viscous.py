"""The viscous strain of a displacement, marched along the point rows (docs/model.md §4, §8.3).

The rolling iteration asks, once per iteration, for e^v(u).  What persists between
its calls is real state: which integrator marches next (rk4 standing in for the
implicit one while the iterate is far from convergence, until it leaves its
stability interval), the end state of a closed ring (carried from one call to the
next), and what the marches cost.
"""

import logging
import time
from dataclasses import replace

import numpy as np

from .rows import march, march_ring
from .tensor import deviator, to_cylindrical

log = logging.getLogger(__name__)

PERIODIC_PASSES = 3  # marches per call on a closed ring


class ViscousMarch:
    """e^v(u) on a discretization for one rubber; ``integrator`` is the one the caller wants in the end.

    ``next_integrator`` is the march of the next call ("rk4" standing in, or
    ``integrator``); ``rk4_allowed`` whether rk4 may still stand in (not once it has
    handed over or left its stability interval, nor where the solve forbids it); ``counts`` has explicit_marches and
    implicit_marches, ``seconds`` the time spent.
    """

    def __init__(self, disc, rubber, integrator):
        self.disc, self.rubber, self.integrator = disc, _per_row(rubber, disc.points.rows), integrator
        self.next_integrator = "rk4"
        self.rk4_allowed = True
        self.ev_last = None  # e^v at the rows' last points, on a closed ring
        self.counts = {"explicit_marches": 0, "implicit_marches": 0}
        self.seconds = 0.0

    def __call__(self, u):
        """(e, e^v, info) for the displacement u: (6, n_points) cylindrical components, the march's info.

        info["dissipation"] is f̃ S^v:S^v (MPa/rad) on the point rows.  An rk4 march
        past its stability limit is redone with ``integrator``, which marches from then on.
        """
        t = time.perf_counter()
        pts = self.disc.points
        e = to_cylindrical(deviator(self.disc.strain(u)), pts.phi)
        e_rows, phi_rows = e[:, pts.rows], pts.phi[pts.rows]
        ev_rows, info = self._march_rows(e_rows, phi_rows, self.next_integrator)
        if info["integrator"] != self.integrator and info["rk4_stability_exceeded"]:
            log.info(
                "rolling: an rk4 march was past its stability limit (h·λ up to %.3g): implicit from here",
                info["max_step_stiffness"],
            )
            self.next_integrator, self.rk4_allowed = self.integrator, False
            ev_rows, info = self._march_rows(e_rows, phi_rows, self.integrator)
        self.counts["explicit_marches" if info["integrator"] == "rk4" else "implicit_marches"] += 1
        ev = np.empty_like(e)
        ev[:, pts.rows] = ev_rows
        self.seconds += time.perf_counter() - t
        return e, ev, info

    def _march_rows(self, e_rows, phi_rows, integrator):
        # an rk4 march standing in for the implicit one is checked (and redone) by the caller: no
        # warning of its own, and no floating-point warnings when it overflows
        warn = integrator == self.integrator
        density = np.empty(phi_rows.shape)
        with np.errstate(**({} if warn else {"over": "ignore", "invalid": "ignore"})):
            if not self.disc.sector.periodic:
                ev_rows, info = march(e_rows, phi_rows, self.rubber, integrator, warn=warn, dissipation=density)
            else:
                # closed ring: the remaining mismatch is carried to the next call and checked at convergence
                ev_last = self.ev_last if self.ev_last is not None else np.zeros((6, e_rows.shape[1]))
                ev_rows, info, self.ev_last = march_ring(
                    e_rows, phi_rows, self.rubber, integrator, ev_last, PERIODIC_PASSES, warn=warn, dissipation=density
                )
        info["dissipation"] = density
        return ev_rows, info


def _per_row(rubber, rows):
    """The rubber as the march takes it: a B/ω given per quadrature point becomes one value per row."""
    if np.ndim(rubber.b_over_omega) == 0:
        return rubber
    return replace(rubber, b_over_omega=np.asarray(rubber.b_over_omega)[rows[:, 0]])

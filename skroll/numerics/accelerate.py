"""Acceleration of the rolling fixed point x = g(x), and the rule that stops it (docs/model.md §8).

The map u → e^v(u) → u contracts at about G*/(G + G*); Anderson acceleration on
x = (u, z) makes it converge in a few tens of iterations.  The stop rule bounds the
error left in x from the observed contraction ρ of the change: for a geometric
sequence of changes the rest of the series is change · ρ/(1 − ρ).  Where ρ cannot be
observed (the map changed, or there is nothing left to contract: a fixed point reached
in one step), the rule falls back on the a-priori bound ρ0 = G*/(G + G*) of the viscous
map, and a change at rounding level is converged whatever the tolerance
(docs/numerics.md#outer-iteration-rk4-start-and-stop-rule).
"""

import math

import numpy as np

# a relative change of the iterate at or below this is rounding of the solves (the changes of a
# converged elastic roller are 1e-13–1e-12): converged, whatever rolling.tolerance asks
ROUNDOFF = 1e-11


class Anderson:
    """Anderson acceleration (type II) of the fixed point x = g(x), ``depth`` differences kept."""

    def __init__(self, depth):
        self.depth = depth
        self.reset()

    def reset(self):
        """Forget the differences (the map changed)."""
        self.dx, self.df, self.last = [], [], None

    def update(self, x, g):
        """The next iterate from x and g(x)."""
        f = g - x
        if self.depth == 0:
            return g
        if self.last is not None:
            self.dx.append(x - self.last[0])
            self.df.append(f - self.last[1])
            if len(self.dx) > self.depth:
                self.dx.pop(0)
                self.df.pop(0)
        self.last = (x, f)
        if not self.dx:
            return g
        DF = np.column_stack(self.df)
        gamma = np.linalg.lstsq(DF, f, rcond=None)[0]
        return g - (np.column_stack(self.dx) + DF) @ gamma


def estimated_error(change, previous_change, same_map):
    """(ρ, error left) from the relative changes of two successive iterations.

    ρ = change / previous_change when the map is the one of the previous iteration
    (else 1: nothing is known), and the error left is change · ρ/(1 − ρ), inf for ρ ≥ 1
    (or a ρ that cannot be formed, 0/0).
    """
    rate = change / previous_change if same_map and previous_change > 0 else 1.0
    return rate, (change * rate / (1.0 - rate) if rate < 1.0 else math.inf)


def contraction_bound(rubber):
    """ρ0 = G*/(G + G*), the a-priori contraction of the viscous map u → e^v(u) → u (0: an elastic
    rubber, or none flowing: the map is constant but for the contact set and its entry points)."""
    G, Gv = rubber.shear_modulus, rubber.viscous_shear_modulus
    if Gv == 0 or not np.any(rubber.b_over_omega):
        return 0.0
    return Gv / (G + Gv)


def small_enough(change, error_left, tolerance, prior=None):
    """The stop rule: the error left below the tolerance, or a change far below it (0.01 of it) or at
    rounding level (``ROUNDOFF``), where a measured ρ is noise.  ``prior``: where no contraction could be
    measured (the map changed; None otherwise), the a-priori bound ρ0 on it: a change below the
    tolerance with change · ρ0/(1 − ρ0) below it too is converged (a fixed point reached in one step)."""
    if error_left < tolerance or change < max(0.01 * tolerance, ROUNDOFF):
        return True
    if prior is None or not 0.0 <= prior < 1.0 or change >= tolerance:
        return False
    return change * prior / (1.0 - prior) < tolerance

"""Acceleration of the rolling fixed point x = g(x), and the rule that stops it (docs/model.md §8).

The map u → e^v(u) → u contracts at about G*/(G + G*); Anderson acceleration on
x = (u, z) makes it converge in a few tens of iterations.  The stop rule bounds the
error left in x from the observed contraction ρ of the change: for a geometric
sequence of changes the rest of the series is change · ρ/(1 − ρ).
"""

import math

import numpy as np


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
    (else 1: nothing is known), and the error left is change · ρ/(1 − ρ), inf for ρ ≥ 1.
    """
    rate = change / previous_change if same_map else 1.0
    return rate, (change * rate / (1.0 - rate) if rate < 1.0 else math.inf)


def small_enough(change, error_left, tolerance):
    """The stop rule: error left below the tolerance, or a change far below it (at rounding level ρ ≈ 1)."""
    return error_left < tolerance or change < 0.01 * tolerance

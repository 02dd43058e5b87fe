"""The coupling of a rolling solve and the section's heat problem, per scene: the discretization, the
section matched to the 3D mesh, the conduction operator and its linear response to the element rows'
powers, the flow factors 1/a_T at the point rows, and the rolling solve at a section temperature
(docs/model.md §10).

Units: the rolling side mm, N, MPa, s; the heat side SI (W, W/m³, m) and °C (``skroll.thermal.conduction``).
"""

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from ..checks.size import discretization
from ..errors import SceneError
from ..model import resolve
from ..numerics.mesh import is_sharp
from ..rolling import solve_rolling
from .conduction import Conduction, section_mesh, shift_of
from .film import boundary_of


def section_of(disc, refine=1):
    """The section matched to the 3D mesh's radial and axial nodes."""
    s = disc.sector
    return section_mesh(s.r, s.xi, disc.geometry.tire, s.half_model, s.plane_strain, refine)


@dataclass
class Coupling:
    """What the coupling keeps per scene: its model (``skroll.model.Model``), discretization, section,
    conduction operator, probes, and the section's linear response to the element rows' powers."""

    model: object
    disc: object
    section: object
    conduction: Conduction
    probe: object  # nodal T -> T at the point rows

    @classmethod
    def of(cls, scene, disc=None, force=False):
        model = resolve(scene)
        if not is_sharp(model.tire):  # the section below is the trapezoid's: its rows would not match the mesh's
            raise SceneError(
                f"tire.shoulder_radius = {model.tire.shoulder_radius!r}, tire.crown_radius = "
                f"{model.tire.crown_radius!r}: self-heating meshes the trapezoid section only (for now); "
                "use tire.shoulder_radius = 0 and tire.crown_radius = inf for skroll heat"
            )
        disc = discretization(model, disc, "roll", force)
        th = model.thermal
        section = section_of(disc, th.refine)
        conduction = Conduction(section, th.conductivity, th.heat_capacity, boundary_of(model))
        basis, rows = disc.basis, disc.points.rows
        x = basis.mapping.F(basis.X).reshape(3, -1)[:, rows[:, rows.shape[1] // 2]]
        probe = conduction.probe(np.hypot(x[0], x[1]), x[2])
        return cls(model, disc, section, conduction, probe)

    @property
    def scene(self):
        """The scene dict of the coupling (``model.scene``)."""
        return self.model.scene

    @property
    def ambient(self):
        return self.model.thermal.ambient_temperature

    @property
    def n_rows(self):
        return self.disc.sector.element_rows.shape[0]

    @cached_property
    def row_volume(self):
        """(n_rows,) ring volume of every 3D element row's section cells (m³)."""
        return np.bincount(self.section.cell, self.section.volume, self.n_rows)

    @cached_property
    def response(self):
        """(T_0, Φ): the steady nodal temperature (°C) is T_0 + Φ W for element-row powers W (W),
        each spread uniformly over its row's ring volume (Φ in K/W, one solve per row)."""
        steady, cell = self.conduction.steady, self.section.cell
        T0 = steady(np.zeros(cell.size))
        return T0, np.column_stack([steady((cell == k) / self.row_volume[k]) - T0 for k in range(self.n_rows)])

    def cells(self, row_power):
        """q̄ (W/m³) per section cell of the element rows' powers (W)."""
        return (row_power / self.row_volume)[self.section.cell]

    def points(self, f_rows):
        """A value per point row as one per quadrature point (constant along each row)."""
        f = np.empty(self.disc.points.phi.shape)
        f[self.disc.points.rows] = f_rows[:, None]
        return f

    def flow_factor_rows(self, T_rows):
        """(n_point_rows,) 1/a_T at the point rows' temperatures (°C)."""
        f = 1.0 / shift_of(T_rows, self.model.thermal)
        if not np.all(np.isfinite(f) & (f > 0)):
            raise ValueError("flow factor not finite")
        return f

    def flow_factor(self, T):
        """(n_points,) 1/a_T at the quadrature points from the nodal section temperature T (°C)."""
        return self.points(self.flow_factor_rows(self.probe @ T))

    def cold_start(self, cold=None):
        """(T = ambient on the section, the rolling result there: ``cold`` if given)."""
        th = self.model.thermal
        T = np.full(self.section.basis.N, self.ambient)
        if cold is None:
            uniform = th.ambient_temperature == th.reference_temperature or th.shift_law == "none"
            cold = self.solve(None if uniform else T)
        return T, cold

    def solve(self, T, start=None, tolerance=None):
        """The rolling result at the section temperature T (None: the scene's rubber, a_T = 1).

        ``tolerance``: a looser rolling.tolerance for an inner solve of the coupling, whose
        temperature is itself not converged yet (never tighter than the scene's).
        """
        f = None if T is None else self.flow_factor(T)
        model = self.model
        if tolerance is not None and tolerance > model.rolling.tolerance:
            model = replace(model, rolling=replace(model.rolling, tolerance=tolerance))
        return solve_rolling(model, self.disc, start=start, flow_factor=f).but(flow_factor=f)

    def source(self, result):
        """(q̄ per section cell (W/m³), energy figures (W), the ``FrozenSource`` of the result)."""
        from .source import FrozenSource  # which itself builds on Coupling

        model = FrozenSource.of(self, result)
        return self.cells(model.power), model.figures, model

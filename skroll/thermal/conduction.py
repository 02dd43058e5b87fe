"""Axisymmetric heat conduction on the tire's cross-section, and the shift law a_T (docs/model.md §10).

The section is the trapezoid (r, x3) of the tire, meshed with bilinear quadrilaterals whose nodes
are the 3D mesh's radial and axial node positions (``section_mesh``).  Units here are SI: lengths
m, conductivity W/(m K), ρc J/(m³ K), film coefficients W/(m² K), sources W/m³, powers W, time s,
temperatures °C (differences K).  Every integral is over the whole ring: the forms carry the
factor 2π r of the axisymmetric volume and ``mirror`` (2 for the half model, whose plane x3 = 0
is a symmetry plane: insulated).

Steady:     −∇·(k∇T) = q̄                         in the section,
Transient:  ρc ∂T/∂t − ∇·(k∇T) = q̄               BDF2 (first step backward Euler), from T0,
Boundaries: −k ∂T/∂n = h_b (T − T_b) on each convective boundary b (tread, side, rim), or
            T = T_rim on the rim.

The shift law a_T(T) (WLF or Arrhenius, about T_ref) is a pair of pure functions; the rubber's
flow coefficient B/ω is divided by a_T.
"""

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu
from skfem import Basis, BilinearForm, ElementQuad1, FacetBasis, LinearForm, MeshQuad

from ..model import Tire
from ..scene import SceneError

MM = 1e-3  # m per mm
KELVIN = 273.15


# ----------------------------------------------------------------------------------- shift law
def log_shift(T, law, reference, c1=6.14, c2=146.6, activation_energy=60.0):
    """ln a_T at temperatures T (°C) about ``reference`` (°C); a_T < 1 above it (warm rubber flows faster).

    wlf:       log10 a_T = −c1 (T − T_ref)/(c2 + T − T_ref)      (c1: 1, c2: K)
    arrhenius: ln a_T = (E_a/R)(1/T − 1/T_ref)                  (E_a kJ/mol, T in K)
    none:      a_T = 1.
    Raises SceneError naming the field when a_T is not finite (WLF: T − T_ref ≤ −c2) or over/underflows.
    """
    T = np.asarray(T, dtype=float)
    if law == "none":
        return np.zeros_like(T)
    d = T - reference
    if law == "wlf":
        den = c2 + d
        if np.any(den <= 0):
            raise SceneError(
                f"thermal.wlf_c2 = {c2!r}: the WLF law has its pole at T = T_ref − c2 = {reference - c2:g} °C, "
                f"and the temperatures reach {float(T.min()):.4g} °C: raise thermal.wlf_c2"
            )
        ln = -math.log(10.0) * c1 * d / den
        field = "thermal.wlf_c1"
        value = c1
    elif law == "arrhenius":
        if np.any(T <= -KELVIN):
            raise SceneError(f"temperature {float(T.min()):.4g} °C below absolute zero in the Arrhenius shift law")
        ln = activation_energy * 1e3 / 8.314462618 * (1.0 / (T + KELVIN) - 1.0 / (reference + KELVIN))
        field, value = "thermal.activation_energy", activation_energy
    else:
        raise SceneError(f"thermal.shift_law = {law!r}: must be one of wlf, arrhenius, none")
    if not np.all(np.isfinite(ln)) or np.abs(ln).max(initial=0.0) > 700.0:
        worst = float(T.ravel()[np.argmax(np.abs(np.where(np.isfinite(ln), ln, np.inf)).ravel())])
        raise SceneError(
            f"{field} = {value!r}: the shift factor a_T overflows (|ln a_T| > 700) at {worst:.4g} °C "
            f"(thermal.shift_law = {law}, reference {reference:g} °C): use smaller shift constants"
        )
    return ln


def shift_factor(T, law, reference, **constants):
    """a_T (1) at temperatures T (°C): exp(``log_shift``)."""
    return np.exp(log_shift(T, law, reference, **constants))


def shift_of(T, thermal):
    """a_T at T (°C) with the constants of a ``skroll.model.ThermalSpec``."""
    return shift_factor(
        T,
        thermal.shift_law,
        thermal.reference_temperature,
        c1=thermal.wlf_c1,
        c2=thermal.wlf_c2,
        activation_energy=thermal.activation_energy,
    )


# ------------------------------------------------------------------------------------- section
@dataclass(frozen=True)
class Section:
    """The conduction problem's mesh and bases.

    ``mesh`` in metres (x = r, y = x3); ``cell``: (n_cells,) index of the 3D element row
    (ir + n_r·iz) each quad lies in (−1 if not from a 3D mesh); ``mirror``: 2 for a half section
    (x3 ≥ 0) whose x3 = 0 side is a symmetry plane; ``boundaries``: name → facets
    ("rim", "tread", "side", and "symmetry" for a half section).
    """

    mesh: MeshQuad
    basis: Basis
    cell: np.ndarray
    mirror: float
    boundaries: dict

    @property
    def volume(self):
        """(n_cells,) ring volume 2π mirror ∫ r dA of every quad (m³)."""
        return 2.0 * np.pi * self.mirror * (self.basis.dx * self.basis.mapping.F(self.basis.X)[0]).sum(axis=1)

    def facet_basis(self, name):
        return FacetBasis(self.mesh, self.basis.elem, facets=self.boundaries[name], intorder=4)


def section_mesh(r, xi, tire, half_model=True, plane_strain=False, refine=1):
    """The section of a tire on the tensor grid r (mm) × xi (the 3D mesh's node positions).

    x3 = ξ w(r)/2 with w(r) the trapezoid's width (plane strain: H0); ``refine`` splits each
    tensor cell into refine × refine quads (the 3D element row index ``cell`` is kept).
    """
    R0, Ri = tire.outer_radius, tire.inner_radius
    H0, Hi = tire.tread_width, tire.base_width
    r, xi = np.asarray(r, float), np.asarray(xi, float)
    rr, xx = _refined(r, refine), _refined(xi, refine)
    base = MeshQuad.init_tensor(rr, xx)
    centre = base.p[:, base.t].mean(axis=1)
    ir = np.clip(np.searchsorted(r, centre[0]) - 1, 0, len(r) - 2)
    iz = np.clip(np.searchsorted(xi, centre[1]) - 1, 0, len(xi) - 2)

    def width(p):
        return H0 + 0 * p[0] if plane_strain else Hi + (H0 - Hi) * (p[0] - Ri) / (R0 - Ri)

    mesh = base.morphed(lambda p: p[0] * MM, lambda p: 0.5 * p[1] * width(p) * MM)
    half = bool(half_model and not plane_strain and xi[0] >= 0.0)

    # named in tensor coordinates, on the unmorphed grid (the same facet numbering)
    def on(axis, value):
        return base.facets_satisfying(lambda x: np.isclose(x[axis], value, rtol=0, atol=1e-9), boundaries_only=True)

    boundaries = {"rim": on(0, r[0]), "tread": on(0, r[-1]), "side": on(1, xi[-1])}
    low = on(1, xi[0])
    if half:
        boundaries["symmetry"] = low
    else:
        boundaries["side"] = np.concatenate([boundaries["side"], low])
    return Section(
        mesh, Basis(mesh, ElementQuad1(), intorder=4), ir + (len(r) - 1) * iz, 2.0 if half else 1.0, boundaries
    )


def annulus_section(Ri, R0, height, n_r, n_z, refine=1):
    """A rectangle Ri ≤ r ≤ R0 (mm), 0 ≤ x3 ≤ height (mm) as a section (for the closed-form tests):
    "rim" r = Ri, "tread" r = R0, "side" x3 = height and "symmetry" x3 = 0; mirror 1."""
    tire = Tire(
        outer_radius=R0,
        inner_radius=Ri,
        tread_width=2 * height,
        base_width=2 * height,
        shoulder_radius=0.0,
        crown_radius=math.inf,
    )
    s = section_mesh(np.linspace(Ri, R0, n_r + 1), np.linspace(0, 1, n_z + 1), tire, refine=refine)
    return Section(s.mesh, s.basis, s.cell, 1.0, s.boundaries)


def _refined(x, k):
    if k == 1:
        return x
    t = np.linspace(0.0, 1.0, k + 1)[:-1]
    return np.concatenate([x[:-1, None] + np.diff(x)[:, None] * t[None, :], x[-1:]]) if x.ndim == 1 else x


# ----------------------------------------------------------------------------------- operators
@BilinearForm
def _conduction(u, v, w):
    return w.k * (u.grad[0] * v.grad[0] + u.grad[1] * v.grad[1]) * w.x[0]


@BilinearForm
def _mass(u, v, w):
    return w.c * u * v * w.x[0]


@BilinearForm
def _film(u, v, w):
    return w.h * u * v * w.x[0]


@LinearForm
def _load(v, w):
    return w.q * v * w.x[0]


@dataclass(frozen=True)
class Boundary:
    """The conditions of one conduction problem.

    ``films``: name → (h W/(m² K), T_b °C) convective boundaries; ``fixed``: name → T °C Dirichlet
    boundaries (at most the rim); names not given are insulated.
    """

    films: dict
    fixed: dict


class Conduction:
    """The assembled conduction problem on a section: K, M, the film terms, and their solves."""

    def __init__(self, section, conductivity, heat_capacity, boundary):
        for name, value in (("thermal.conductivity", conductivity), ("thermal.heat_capacity", heat_capacity)):
            if not value > 0 or not math.isfinite(value):
                raise SceneError(f"{name} = {value!r}: must be > 0 and finite")
        for name, (h, _) in boundary.films.items():
            if not h >= 0 or not math.isfinite(h):
                raise SceneError(f"film coefficient on the {name} = {h!r} W/(m2 K): must be >= 0 and finite")
        self.section, self.boundary = section, boundary
        b = section.basis
        ring = 2.0 * np.pi * section.mirror
        self.K = ring * _conduction.assemble(b, k=conductivity)
        self.M = ring * _mass.assemble(b, c=heat_capacity)
        self.film = {}
        self.f_film = np.zeros(b.N)
        self.film_bases = {}
        for name, (h, Tb) in boundary.films.items():
            fb = section.facet_basis(name)
            H = ring * _film.assemble(fb, h=h)
            self.film[name] = (H, Tb)
            self.film_bases[name] = fb
            self.f_film += H @ np.full(b.N, Tb)
        self.A = (self.K + sum((H for H, _ in self.film.values()), sp.csr_matrix(self.K.shape))).tocsr()
        self.D = np.unique(
            np.concatenate([b.get_dofs(section.boundaries[n]).all() for n in boundary.fixed] or [np.zeros(0, int)])
        ).astype(int)
        self.T_D = np.zeros(b.N)
        for name, T in boundary.fixed.items():
            self.T_D[b.get_dofs(section.boundaries[name]).all()] = T
        self.I = np.setdiff1d(np.arange(b.N), self.D)
        self._lu = {}

    def load(self, q_cells):
        """∫ q̄ v dV (W) of a source constant on each quad (W/m³, (n_cells,))."""
        q = np.broadcast_to(np.asarray(q_cells, float)[:, None], self.section.basis.dx.shape)
        return 2.0 * np.pi * self.section.mirror * _load.assemble(self.section.basis, q=np.ascontiguousarray(q))

    def _factor(self, key, A):
        if key not in self._lu:
            self._lu[key] = splu(A[self.I][:, self.I].tocsc())
        return self._lu[key]

    def _solve(self, key, A, b):
        T = self.T_D.copy()
        rhs = b[self.I] - A[self.I][:, self.D] @ self.T_D[self.D] if self.D.size else b[self.I]
        T[self.I] = self._factor(key, A).solve(rhs)
        return T

    def steady(self, q_cells):
        """The steady temperature (°C, nodal) of the source q̄ (W/m³ per quad)."""
        return self._solve("steady", self.A, self.load(q_cells) + self.f_film)

    def step_matrix(self, dt, order):
        """(system matrix, key) of one implicit step: BDF1 (M/dt + A) or BDF2 (3M/(2dt) + A)."""
        a = 1.0 if order == 1 else 1.5
        return (a / dt * self.M + self.A).tocsr(), (order, dt)

    def transient(self, T0, q_of, dt, n_steps, order=2, callback=None):
        """March ρc ∂T/∂t + A T = f(t) from T0 (nodal, °C) over n_steps of dt (s) by BDF2 (order 2;
        the first step backward Euler) or backward Euler (order 1).  ``q_of(T, t)`` gives the cell
        source at the start of each step (the coupling refreshes it); ``callback(t, T)`` after
        each step.  Returns the final T."""
        T_prev, T = None, np.array(T0, float)
        t = 0.0
        for _ in range(n_steps):
            f = self.load(q_of(T, t)) + self.f_film
            if order == 1 or T_prev is None:
                A, key = self.step_matrix(dt, 1)
                b = f + self.M @ T / dt
            else:
                A, key = self.step_matrix(dt, 2)
                b = f + self.M @ (2.0 * T - 0.5 * T_prev) / dt
            T_prev, T = T, self._solve(key, A, b)
            t += dt
            if callback is not None:
                callback(t, T)
        return T

    def heat_out(self, T, q_cells):
        """Heat leaving through every boundary (W, positive outward), and the source's total (W)."""
        out = {name: float(np.ones_like(T) @ (H @ (T - Tb))) for name, (H, Tb) in self.film.items()}
        total_source = float(self.load(q_cells).sum())
        if self.D.size:  # the Dirichlet boundaries' share: the residual of their equations
            r = self.A @ T - self.f_film - self.load(q_cells)
            for name in self.boundary.fixed:
                dofs = self.section.basis.get_dofs(self.section.boundaries[name]).all()
                out[name] = out.get(name, 0.0) - float(r[dofs].sum())
        return out, total_source

    def stored(self, T, T_ref):
        """Heat stored ∫ ρc (T − T_ref) dV (J)."""
        return float(np.ones_like(T) @ (self.M @ (T - T_ref)))

    def probe(self, r_mm, x3_mm):
        """Sparse map from nodal T to T at points (r, x3) in mm inside the section."""
        return self.section.basis.probes(np.vstack([np.asarray(r_mm) * MM, np.asarray(x3_mm) * MM]))

    def mean(self, T):
        """Volume mean of a nodal T over the ring (°C)."""
        b = self.section.basis
        vals = np.asarray(b.interpolate(T))
        rw = b.dx * b.mapping.F(b.X)[0]
        return float((vals * rw).sum() / rw.sum())

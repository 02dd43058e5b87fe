"""pytest-benchmark timings of skroll's building blocks at a coarse and at the default mesh.

    pytest benchmarks --benchmark-only --benchmark-json=benchmarks/results/<machine>.json

Not part of the default test run (``testpaths = tests``).
"""

import numpy as np
import pytest
import scipy.sparse as sp

from skroll.model import resolve
from skroll.numerics.assembly import stiffness
from skroll.numerics.discretize import discretize
from skroll.numerics.linsolve import available_methods, linear_solver
from skroll.numerics.mesh import build_mesh
from skroll.numerics.rows import march
from skroll.rolling import solve_rolling
from skroll.scene import load_scene
from skroll.static import solve_static

MESHES = {"coarse": ["mesh.n_fine=24", "mesh.n_radial=4", "mesh.n_axial=3"], "default": []}


@pytest.fixture(scope="module", params=list(MESHES))
def scene(request):
    return load_scene(overrides=MESHES[request.param])


@pytest.fixture(scope="module")
def disc(scene):
    return discretize(resolve(scene).geometry)


def test_mesh_build(benchmark, scene):
    benchmark(build_mesh, scene)


def test_stiffness_assembly(benchmark, disc):
    benchmark(stiffness, disc.basis, 108.0, 7.1, "bbar")


def test_strain(benchmark, disc):
    u = np.random.default_rng(0).normal(size=disc.n_dofs)
    benchmark(disc.strain, u)


def test_internal_force(benchmark, disc):
    stress = np.random.default_rng(0).normal(size=(6, disc.basis.dx.size))
    benchmark(disc.internal_force, stress)


def _contact_matrix(disc):
    w = disc.surface.weight.ravel()
    closed = np.abs(disc.surface.x[1].ravel()) < 30.0
    W = 2000.0 * w * closed
    A = (disc.stiffness(7.1, 108.0) + disc.normal.T @ sp.diags(W) @ disc.normal).tocsr()
    return A, disc.normal.T @ W


@pytest.mark.parametrize("method", ["pardiso", "cholmod", "amg", "superlu"])
def test_linear_setup_and_solve(benchmark, disc, method):
    if method not in available_methods():
        pytest.skip(f"{method} not installed")
    A, b = _contact_matrix(disc)

    def run():
        return linear_solver(A, method, near_nullspace=disc.rigid_modes)(b)

    benchmark.pedantic(run, rounds=3, iterations=1)


@pytest.mark.parametrize("integrator", ["implicit", "rk4"])
def test_row_integration(benchmark, disc, scene, integrator):
    phi = disc.points.phi[disc.points.rows]
    amplitude = np.array([0.01, -0.02, 0.01, 0.0, 0.005, 0.02])[:, None, None]
    e = amplitude * np.exp(-((phi / 0.15) ** 2))[None]
    benchmark(march, e, phi, resolve(scene).rubber, integrator)


def test_static_solve(benchmark, scene):
    benchmark.pedantic(solve_static, args=(scene,), rounds=2, iterations=1)


def test_rolling_solve(benchmark, scene):
    benchmark.pedantic(solve_rolling, args=(scene,), rounds=2, iterations=1)

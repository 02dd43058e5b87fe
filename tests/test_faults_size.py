"""The size guard: exact DOF counts from the mesh fields, refusal of huge meshes, the memory estimate."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import MESH_8, MESH_36

from skroll.checks import size
from skroll.model import resolve
from skroll.numerics.discretize import discretize
from skroll.numerics.mesh import graded_angles
from skroll.scene import SceneError, load_scene

SCENES = {
    "half model": [],
    "full model": ["mesh.half_model=false"],
    "plane strain": ["mesh.half_model=false", "mesh.plane_strain=true"],
    "full revolution": ["mesh.full_revolution=true"],
    "uniform, no growth": ["mesh.growth=1.0"],
    "graded, asymmetric sector": ["mesh.growth=1.3", "mesh.phi_minus=-1.2", "mesh.phi_plus=0.7"],
    "strong growth": ["mesh.growth=2.0", "mesh.fine_half_angle=0.1", "mesh.n_fine=5"],
    "q = 3, gauss contact": ["mesh.quadrature=3", "contact.quadrature=gauss", "mesh.n_radial=3"],
}


@pytest.mark.parametrize("extra", SCENES.values(), ids=SCENES.keys())
def test_estimate_counts_the_dofs_and_elements_of_discretize_exactly(extra):
    scene = load_scene(overrides=MESH_8 + extra)
    disc = discretize(resolve(scene).geometry)
    for mode in ("static", "roll"):
        est = size.estimate(scene, mode)
        assert est.dofs == disc.n_dofs
        assert est.elements == disc.sector.mesh.nelements
        assert est.nodes == disc.sector.mesh.p.shape[1]


@pytest.mark.parametrize("growth", [1.0, 1.02, 1.15, 1.5, 2.0])
@pytest.mark.parametrize("n_fine", [1, 7, 48, 1000, 123_457])
def test_analytic_angle_count_matches_graded_angles(n_fine, growth):
    mesh = dict(load_scene()["mesh"], n_fine=n_fine, growth=growth, phi_minus=-1.1, phi_plus=0.9)
    analytic = (
        n_fine
        + 1
        + sum(size._steps(length, 2.0 * mesh["fine_half_angle"] / n_fine, growth) for length in (1.1 - 0.3, 0.9 - 0.3))
    )
    spec = resolve(dict(load_scene(), mesh=mesh)).mesh
    assert analytic == len(graded_angles(-1.1, 0.9, 0.3, n_fine, growth)) == size.n_angles(spec)


def test_huge_mesh_is_refused_fast_and_names_the_fields():
    scene = load_scene(overrides=["mesh.n_fine=100000"])
    t = time.perf_counter()
    with pytest.raises(size.SizeError) as info:
        size.check_size(scene)
    assert time.perf_counter() - t < 1.0
    assert isinstance(info.value, SceneError)
    message = str(info.value)
    for part in ("mesh.n_fine = 100000", "mesh.n_radial = 8", "mesh.n_axial = 6", "DOFs", "GB", "--force"):
        assert part in message
    est = size.estimate(scene)
    assert est.dofs > 1.5e7 and est.peak_memory_bytes > 1e11


def test_absurd_n_fine_is_estimated_without_building_anything():
    scene = load_scene(overrides=["mesh.n_fine=1000000000"])
    t = time.perf_counter()
    est = size.estimate(scene, "static")
    assert time.perf_counter() - t < 0.5
    assert est.dofs > 3 * 1e9 * 9 * 7


def test_force_passes_and_the_default_mesh_fits():
    huge = load_scene(overrides=["mesh.n_fine=100000"])
    assert size.check_size(huge, force=True).dofs == size.estimate(huge).dofs
    est = size.check_size(load_scene(), available=4e9)
    assert est.dofs == 15_309 and est.path in ("roll/pardiso", "roll/cholmod", "roll/amg")


def test_refusal_uses_the_safety_margin():
    scene = load_scene()
    peak = size.estimate(scene).peak_memory_bytes
    size.check_size(scene, available=peak / size.SAFETY * 1.01)
    with pytest.raises(size.SizeError, match="available"):
        size.check_size(scene, available=peak / size.SAFETY * 0.99)


def test_available_memory_is_positive():
    available = size.available_memory_bytes()
    assert available is None or available > 0


MEASURED = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "memory_per_dof.json"


def test_estimate_matches_the_measured_ladder_dofs_exactly_and_peak_within_30_percent():
    """Every measured solve of benchmarks/results/memory_per_dof.json (2,940 to 272,175 DOFs, static and
    roll, PARDISO, CHOLMOD, AMG, SuperLU, q = 3, full model, plane strain, full revolution): the DOFs
    exactly and the peak resident memory within 30 % (measured: within 14.7 % on every row).

    The coarse meshes of the other tests need ~100 MB, nearly all the fit's constant a: a DOF term
    10x low moves them by ~30 % at most, the edge of that tolerance. At 272,175 DOFs the DOF term is 4.3-4.8 GB against
    a = 95 MB, so a 10x error is ~88 % off there (and already 31 % off at 6,825 DOFs).
    """
    rows = [r for r in json.loads(MEASURED.read_text()) if r["ok"] and r["method"] != "auto"]
    assert len(rows) >= 40 and max(r["dofs"] for r in rows) >= 250_000
    for r in rows:
        n_fine, n_radial, n_axial = r["mesh"]
        mesh = [f"mesh.n_fine={n_fine}", f"mesh.n_radial={n_radial}", f"mesh.n_axial={n_axial}"]
        scene = load_scene(overrides=mesh + [f"solver.linear={r['method']}", *r["extra"]])
        est = size.estimate(scene, r["mode"])
        assert est.dofs == r["dofs"], r
        assert est.peak_memory_bytes == pytest.approx(r["peak_rss_bytes"], rel=0.30), r


def test_auto_resolves_as_linear_solver_does():
    small = size.estimate(load_scene(overrides=MESH_8))
    assert small.dofs < 4000 and small.path.split("/")[1] in ("cholmod", "pardiso", "amg")
    assert size.estimate(load_scene(overrides=["solver.linear=amg"]), "static").path == "static/amg"


_WORKER = r"""
import json, sys
from skroll.scene import load_scene
from skroll.static import solve_static
scene = load_scene(overrides=sys.argv[1:])
r = solve_static(scene)
# VmHWM, not ru_maxrss: the latter keeps the forking parent's resident size across exec
hwm = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM"))
print(json.dumps({"dofs": r["mesh"]["dofs"], "peak": hwm * 1024}))
"""


def test_memory_estimate_within_30_percent_of_a_measured_solve():
    overrides = MESH_36 + ["solver.linear=pardiso"]
    pytest.importorskip("pypardiso")
    # a fresh process as the fit measured it: none of the variables earlier tests set in this one
    env = {k: v for k, v in os.environ.items() if k in ("PATH", "HOME", "LANG", "TMPDIR")}
    out = subprocess.run(
        [sys.executable, "-c", _WORKER, *overrides], capture_output=True, text=True, timeout=60, env=env
    )
    measured = json.loads(out.stdout.strip().splitlines()[-1])
    est = size.estimate(load_scene(overrides=overrides), "static")
    assert est.dofs == measured["dofs"]
    assert 0.7 <= est.peak_memory_bytes / measured["peak"] <= 1.3


def test_cli_and_sweep_refuse_a_mesh_too_large_before_meshing(tmp_path):
    """The guard is wired: `skroll roll` exits with its own code in well under a second, the Python
    API raises SizeError, and a sweep refuses before any point runs."""
    import time

    from skroll import solve_rolling
    from skroll.checks.size import SizeError
    from skroll.cli import main
    from skroll.cli.common import EXIT_TOO_LARGE
    from skroll.studies.sweep import run_sweep

    t = time.perf_counter()
    assert main(["roll", "--set", "mesh.n_fine=100000", "--quiet", "--out", str(tmp_path / "o")]) == EXIT_TOO_LARGE
    assert time.perf_counter() - t < 1.0
    with pytest.raises(SizeError, match=r"mesh\.n_fine = 100000"):
        solve_rolling(load_scene(overrides=["mesh.n_fine=100000"]))
    with pytest.raises(SizeError):
        run_sweep(None, {"mesh.n_fine": [12, 100000]}, out=tmp_path / "sw", progress=False)
    assert not list((tmp_path / "sw").glob("mesh.n_fine=12*"))  # nothing ran

"""Shared test presets: the coarse meshes (by size) and the rubber of the paper.

Mesh presets are lists of scene overrides ("section.key=value", the CLI's --set), named by the
number of fine-zone elements; later overrides win, so a test adds to a preset, e.g.
``MESH_24 + GRADED + ["drum.radius=inf"]``.  They are plain constants because most files compose
them at import time (module-level helpers and lists, parametrize lists, argv lists). Fixtures:
``paper_rubber`` (test_material), ``coarse_rolling_solve`` (the paper's scene rolled on
COARSE_ROLLING once per session: test_rolling, test_rolling_friction, test_fields).

Import them as ``from conftest import MESH_24`` (pytest puts tests/ on sys.path: no __init__.py).
"""

import pytest

from skroll.numerics.material import Rubber
from skroll.scene import load_scene

# --- coarse meshes, by size (fine-zone elements × radial × axial) ------------------------------------

MESH_8 = ["mesh.n_fine=8", "mesh.n_radial=2", "mesh.n_axial=2"]  # mesh structure, size estimates
MESH_12 = ["mesh.n_fine=12", "mesh.n_radial=2", "mesh.n_axial=2"]  # static / CLI / field checks
MESH_16 = ["mesh.n_fine=16", "mesh.n_radial=3", "mesh.n_axial=2"]  # calibration's tiny mesh
MESH_24 = ["mesh.n_fine=24", "mesh.n_radial=4", "mesh.n_axial=3"]  # the coarse rolling mesh
MESH_36 = ["mesh.n_fine=36", "mesh.n_radial=6", "mesh.n_axial=4"]  # one step finer than MESH_24

# --- modifiers -------------------------------------------------------------------------------------------

GRADED = ["mesh.growth=1.3"]  # the rolling tests' grading outside the fine zone
SHORT_SECTOR = ["mesh.phi_minus=-0.6", "mesh.phi_plus=0.6", "mesh.fine_half_angle=0.3"]  # fields, oracles
FULL = ["mesh.half_model=false"]

# --- the presets the test files share -------------------------------------------------------------------

COARSE_ROLLING = MESH_24 + GRADED  # rolling, friction, curves, checks, hard cases
COARSE_FIELDS = MESH_12 + SHORT_SECTOR  # the static field and oracle checks
FAST_STATIC = MESH_12 + ["mesh.growth=1.5", "mesh.fine_half_angle=0.2"]  # CLI runs


def as_sets(overrides):
    """["a=1", "b=2"] → ["--set", "a=1", "--set", "b=2"] (the CLI's argv form)."""
    return [a for s in overrides for a in ("--set", s)]


# --- the rubber of the paper (Belkin & Semenov 2016; m = n = 1) ------------------------------------------

PAPER_RUBBER = Rubber(
    bulk_modulus=108.0,
    shear_modulus=3.9,
    viscous_shear_modulus=3.2,
    flow_exponent_m=1.0,
    flow_exponent_n=1.0,
    b_over_omega=0.147,
    epsilon0=0.01,
)


@pytest.fixture
def paper_rubber():
    """The paper's rubber (a frozen dataclass: vary it with dataclasses.replace)."""
    return PAPER_RUBBER


@pytest.fixture(scope="session")
def coarse_rolling_solve():
    """The paper's scene rolled on COARSE_ROLLING, solved once per session (do not mutate)."""
    from skroll.rolling import solve_rolling

    return solve_rolling(load_scene(overrides=COARSE_ROLLING))

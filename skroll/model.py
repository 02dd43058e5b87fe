"""The scene resolved once: a frozen record per scene section, built at the drivers' door.

The drivers (``solve_static``, ``solve_rolling``, the heating coupling, the studies) call
:func:`resolve` on the scene dict they are given; everything below them takes these records.
A record's fields are its section's :data:`skroll.scene.SCHEMA` rows, in order, with the
units and meaning of each row in its docstring, so a new field is still one row of SCHEMA.
The functionality of these classes is a struct.
"""

import contextlib
import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .numerics.material import Rubber
from .scene import SCHEMA, SceneError, validate

_TYPES = {"float": float, "int": int, "bool": bool}


def _record(name, section, doc):
    """A frozen dataclass whose fields are the SCHEMA rows of ``section``, documented from them."""
    rows = SCHEMA[section]
    fields = [(key, _TYPES.get(row["type"], str)) for key, row in rows.items()]
    cls = dataclasses.make_dataclass(name, fields, frozen=True)
    cls.__module__ = __name__  # picklable by name, for the worker processes of sweeps
    cls.__doc__ = f"{doc}\n\nThe scene's ``[{section}]``:\n\n" + "\n".join(
        f"- {k}: {r['doc']}" for k, r in rows.items()
    )
    return cls


Tire = _record("Tire", "tire", "The tire's cross-section (mm).")
Drum = _record("Drum", "drum", "The test drum (mm; inf: a flat road).")
Operation = _record("Operation", "operation", "The operating point: load, speed and the longitudinal and lateral slip.")
ContactLaw = _record("ContactLaw", "contact", "The penalty contact and its friction.")
MeshSpec = _record("MeshSpec", "mesh", "The sector mesh: its angles, grading, symmetry and quadrature.")
StaticOptions = _record("StaticOptions", "static", "The options of the immovable tire's solve.")
SolverOptions = _record("SolverOptions", "solver", "The linear solver and the contact iteration's limit.")
RollingOptions = _record("RollingOptions", "rolling", "The options of the rolling fixed point.")
ThermalSpec = _record("ThermalSpec", "thermal", "The thermal data of self-heating: conduction, films, the shift law.")
AccuracySpec = _record("AccuracySpec", "accuracy", "The error control of ``--accuracy``: the mesh ladder and its stop.")

#: The record class of each scene section, in SCHEMA's order.
RECORDS = {
    "tire": Tire,
    "rubber": Rubber,
    "drum": Drum,
    "operation": Operation,
    "contact": ContactLaw,
    "mesh": MeshSpec,
    "static": StaticOptions,
    "solver": SolverOptions,
    "rolling": RollingOptions,
    "thermal": ThermalSpec,
    "accuracy": AccuracySpec,
}


@dataclass(frozen=True)
class Geometry:
    """What a discretization is built from: the tire, the drum, the mesh and the tread quadrature.

    Two scenes with equal geometries share a mesh, its bases and its contact operators.
    The functionality of this class is a struct.
    """

    tire: Tire
    drum: Drum
    mesh: MeshSpec
    tread_quadrature: str  # contact.quadrature: where the penalty is integrated ("nodal" or "gauss")


@dataclass(frozen=True)
class Model:
    """A validated scene as one record per section (see :data:`RECORDS`). A struct."""

    tire: Tire
    rubber: Rubber
    drum: Drum
    operation: Operation
    contact: ContactLaw
    mesh: MeshSpec
    static: StaticOptions
    solver: SolverOptions
    rolling: RollingOptions
    thermal: ThermalSpec
    accuracy: AccuracySpec

    @property
    def geometry(self):
        """The :class:`Geometry` of this model."""
        return Geometry(self.tire, self.drum, self.mesh, self.contact.quadrature)

    @property
    def scene(self):
        """The scene dict this model was resolved from (SCHEMA's order; what results.json records)."""
        return {
            s: {f.name: getattr(getattr(self, s), f.name) for f in dataclasses.fields(cls)}
            for s, cls in RECORDS.items()
        }

    def with_values(self, values):
        """This model with some fields changed: ``{"section.key": value}``, validated like a scene."""
        scene = self.scene
        for name, value in values.items():
            section, _, key = name.partition(".")
            scene.setdefault(section, {})[key] = value
        return resolve(scene)


def _fields_of(record, cls):
    return {f.name: getattr(record, f.name) for f in dataclasses.fields(cls)}


def resolve(scene):
    """The :class:`Model` of a scene dict (validated here; a scene edited after ``load_scene`` is checked again).

    A :class:`Model` is returned as it is.
    """
    if isinstance(scene, Model):
        return scene
    if not isinstance(scene, Mapping):
        raise TypeError(
            f"scene: expected a scene dict (skroll.load_scene) or a skroll.model.Model, not {type(scene).__name__}"
        )
    scene = validate(scene)
    return Model(**{s: cls(**scene[s]) for s, cls in RECORDS.items()})


#: the scene fields that scale a solve's numbers, named when its arithmetic overflows
SCALING_FIELDS = (
    "operation.load",
    "operation.speed_kmh",
    "rubber.bulk_modulus",
    "rubber.shear_modulus",
    "rubber.viscous_shear_modulus",
    "contact.normal_penalty",
    "contact.tangential_penalty",
)


@contextlib.contextmanager
def overflow_named(model, what):
    """The block with numpy's overflow raised (``np.errstate(over="raise")``; "invalid" and "divide" stay as
    they are: some code uses inf and nan on purpose); a FloatingPointError becomes a SceneError naming the
    scene fields that scale the solve, with their values: an error, not a warning and a trusted result."""
    try:
        with np.errstate(over="raise"):
            yield
    except FloatingPointError as err:
        fields = ", ".join(f"{name} = {_value(model, name)}" for name in SCALING_FIELDS)
        raise SceneError(
            f"{what}: arithmetic overflow ({err}): a number of the solve left the floating-point range; "
            f"the scene fields that scale it: {fields}: bring them nearer to the defaults"
        ) from err


def _value(model, name):
    section, _, key = name.partition(".")
    return f"{model.scene[section][key]:g}"


__all__ = [
    "RECORDS",
    "SCALING_FIELDS",
    "Geometry",
    "Model",
    "overflow_named",
    "resolve",
    *(cls.__name__ for cls in RECORDS.values()),
]

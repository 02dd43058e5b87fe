"""Scenes: the input of a skroll computation, as plain nested dicts.

A scene is ``{section: {key: value}}``, e.g. ``scene["tire"]["outer_radius"]``.
Units everywhere: mm, N, MPa, s, rad (see docs/model.md).  Every field is declared
once, in :data:`SCHEMA`; defaults, validation and the comments written by
:func:`scene_to_toml` all derive from that table, so a new field is one new row.

Each row of :data:`SCHEMA` holds

- ``default``: the value of the paper's scene (docs/model.md §1);
- ``type``: ``"float"``, ``"int"``, ``"bool"`` or a tuple of allowed strings;
- optional bounds ``gt`` (>), ``ge`` (>=), ``lt`` (<), ``le`` (<=);
- optional ``allow_inf``: a float field is finite unless this is true, and then
  only +inf passes the bounds (the bounds still refuse -inf);
- optional ``range`` (lo, hi): the plausible range, inclusive, checked after the bounds (a +inf
  that ``allow_inf`` lets through passes it), with ``why``: the physics (or the digits) behind it, shown
  in the error; an int field without a range is refused past :data:`INT_MAX` (32 bits);
- ``doc``: one line with the meaning and the units.

Constraints that involve several fields are the functions in
:data:`CROSS_CHECKS` (those of plausibility: ``skroll.ranges.RANGE_CHECKS``).
"""

import contextlib
import copy
import difflib
import json
import math
import numbers
import operator
import os
import stat
import tomllib
import types
from collections.abc import Iterable, Mapping

from .errors import SceneError
from .numerics.mesh import section_profile
from .ranges import INT_MAX, RANGE_CHECKS
from .schema import SCHEMA

_BOUNDS = (("gt", ">", operator.gt), ("ge", ">=", operator.ge), ("lt", "<", operator.lt), ("le", "<=", operator.le))


def _fmt(value):
    """The value as TOML would write it (repr for anything TOML cannot hold)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # the user's text as typed, not \u escapes
    if isinstance(value, numbers.Integral):
        if abs(int(value)).bit_length() > 200:  # str() is limited to 4300 digits; the digits are noise here
            return f"{'-' if value < 0 else ''}<an integer of {_digits(int(value))} digits>"
        return str(int(value))
    if isinstance(value, numbers.Real):
        # repr is the shortest text that reads back to the same float; it
        # spells the non-finite values inf, -inf and nan as TOML does.
        return repr(float(value))
    return repr(value)


def _digits(value):
    """The number of decimal digits of an int, without str() (limited to 4300 digits)."""
    n = abs(value)
    digits = max(1, int(n.bit_length() * math.log10(2)))
    return digits + (n >= 10**digits)


def _check_range(where, value, field, kind):
    """The plausible range of a row (``range``, or ±INT_MAX for an int), refused with its ``why``."""
    lo, hi = field.get("range", (-INT_MAX, INT_MAX) if kind == "int" else (-math.inf, math.inf))
    if value == math.inf and field.get("allow_inf", False):
        return
    if not lo <= value <= hi:
        why = field.get("why", "a count or an index past it does not fit in 32 bits" if kind == "int" else "")
        span = ", ".join(str(x) if isinstance(x, int) else f"{x:g}" for x in (lo, hi))
        raise SceneError(f"{where}: must be within [{span}]" + (f" ({why})" if why else ""))


def _check_value(name, value, field):
    """Check one value against its SCHEMA row; return it with ints promoted in float fields."""
    kind = field["type"]
    where = f"{name} = {_fmt(value)}"
    if isinstance(kind, tuple):
        if not isinstance(value, str) or value not in kind:
            raise SceneError(f"{where}: must be one of {', '.join(map(_fmt, kind))}")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise SceneError(f"{where}: must be true or false")
        return value
    noun = "an integer" if kind == "int" else "a number"
    # bool is an int subclass in Python, but true is never meant as 1.
    if isinstance(value, bool):
        raise SceneError(f"{where}: must be {noun}, not a boolean")
    if not isinstance(value, numbers.Real):
        raise SceneError(f"{where}: must be {noun}")
    if kind == "int":
        if not isinstance(value, numbers.Integral):
            raise SceneError(f"{where}: must be an integer")
        value = int(value)
    else:
        try:
            value = float(value)
        except OverflowError:
            raise SceneError(f"{where}: must be a number within +-1.8e308 (a double)") from None
        # Report the value as resolved: an int 0 reads "0.0", as scene_to_toml writes it.
        where = f"{name} = {_fmt(value)}"
        if math.isnan(value):
            raise SceneError(f"{where}: must be a number, not nan")
        if math.isinf(value) and not field.get("allow_inf", False):
            raise SceneError(f"{where}: must be finite")
    bounds = [(symbol, holds, field[key]) for key, symbol, holds in _BOUNDS if key in field]
    if not all(holds(value, bound) for _, holds, bound in bounds):
        allowed = " and ".join(f"{symbol} {_fmt(bound)}" for symbol, _, bound in bounds)
        raise SceneError(f"{where}: must be {allowed}")
    _check_range(where, value, field, kind)
    return value


def check_argument(name, value, accepted, what):
    """TypeError naming the argument ``name`` of the Python API unless value is None or an instance of
    ``accepted`` (a class or tuple of classes), described to the caller as ``what``."""
    if value is not None and not isinstance(value, accepted):
        raise TypeError(f"{name}: expected {what} or None, not {type(value).__name__}")


def _rim_inside_tread(scene):
    inner, outer = scene["tire"]["inner_radius"], scene["tire"]["outer_radius"]
    if not inner < outer:
        return f"tire.inner_radius = {_fmt(inner)}: must be < tire.outer_radius ({_fmt(outer)})"
    return None


def _some_shear_stiffness(scene):
    # Either branch may vanish (purely elastic or purely viscous rubber), not both:
    # with K alone the deviatoric part of the stiffness matrix is singular.
    g, g_star = scene["rubber"]["shear_modulus"], scene["rubber"]["viscous_shear_modulus"]
    if not g + g_star > 0:
        return f"rubber.shear_modulus + rubber.viscous_shear_modulus = {_fmt(g)} + {_fmt(g_star)}: must be > 0"
    return None


def _fine_zone_inside_sector(scene):
    mesh = scene["mesh"]
    limit = min(-mesh["phi_minus"], mesh["phi_plus"])
    if not mesh["fine_half_angle"] < limit:
        return (
            f"mesh.fine_half_angle = {_fmt(mesh['fine_half_angle'])}: "
            f"must be < min(-mesh.phi_minus, mesh.phi_plus) ({_fmt(limit)})"
        )
    return None


def _half_model_needs_depth(scene):
    if scene["mesh"]["half_model"] and scene["mesh"]["plane_strain"]:
        return (
            "mesh.half_model = true: plane strain has no x3 symmetry to exploit: "
            "set mesh.half_model = false (mesh.plane_strain = true)"
        )
    return None


def _slip_angle_needs_full_model(scene):
    alpha = scene["operation"]["slip_angle"]
    if alpha != 0 and scene["mesh"]["half_model"]:
        return (
            f"operation.slip_angle = {_fmt(alpha)}: the lateral drift is not symmetric about x3 = 0, "
            "set mesh.half_model = false (or operation.slip_angle = 0)"
        )
    if alpha != 0 and scene["mesh"]["plane_strain"]:
        return f"operation.slip_angle = {_fmt(alpha)}: plane strain has no lateral direction (mesh.plane_strain = true)"
    return None


def _one_longitudinal_condition(scene):
    op = scene["operation"]
    for key in ("axle_torque", "slip_ratio"):
        if op[key] != 0 and op["drive"] != key:
            return (
                f"operation.{key} = {_fmt(op[key])}: set operation.drive = {_fmt(key)} to use it "
                f"(operation.drive = {_fmt(op['drive'])}; exactly one longitudinal condition applies)"
            )
    return None


def _profile_fits(scene):
    # the section's own construction says why a fillet or crown does not fit (numerics.mesh.section_profile)
    tire = scene["tire"]
    if tire["shoulder_radius"] == 0.0 and math.isinf(tire["crown_radius"]):
        return None
    try:
        section_profile(types.SimpleNamespace(**tire))
    except SceneError as error:
        return str(error)
    return None


#: Checks that involve several fields; each takes a scene whose fields are all
#: individually valid and returns an error message, or None if it holds.
CROSS_CHECKS = [
    _rim_inside_tread,
    _profile_fits,
    _some_shear_stiffness,
    _fine_zone_inside_sector,
    _half_model_needs_depth,
    _slip_angle_needs_full_model,
    _one_longitudinal_condition,
    *RANGE_CHECKS,
]


def default_scene():
    """A fresh copy of the paper's scene (docs/model.md §1), in the units of :data:`SCHEMA`."""
    return {section: {key: field["default"] for key, field in fields.items()} for section, fields in SCHEMA.items()}


def validate(scene):
    """Check a complete scene and return a resolved copy of it.

    The copy has ints promoted to floats in float fields; the argument is not
    modified.  Raises :class:`SceneError` on the first problem: an unknown,
    missing or non-table section, an unknown or missing key, a value of the wrong
    type, nan, an infinity where a finite number is needed, a value out of range,
    or a failed cross-field check.
    """
    for section, table in scene.items():
        if section not in SCHEMA:
            # Name the first offending field too, so that a mistyped --set is recognised.
            where = ""
            if not isinstance(table, dict):
                where = f"{section} = {_fmt(table)}: "
            elif table:
                key, value = next(iter(table.items()))
                where = f"{section}.{key} = {_fmt(value)}: "
            match = difflib.get_close_matches(section, list(SCHEMA), n=1)
            hint = f" (did you mean [{match[0]}]?)" if match else ""
            raise SceneError(f"{where}unknown section [{section}]{hint}; known sections: {', '.join(SCHEMA)}")
    resolved = {}
    for section, fields in SCHEMA.items():
        if section not in scene:
            raise SceneError(f"missing section [{section}]")
        table = scene[section]
        if not isinstance(table, dict):
            raise SceneError(f"{section} = {_fmt(table)}: must be a table [{section}] of keys")
        for key, value in table.items():
            if key not in fields:
                match = difflib.get_close_matches(key, list(fields), n=1)
                hint = (
                    f" (did you mean {section}.{match[0]}?)"
                    if match
                    else f"; known keys in [{section}]: {', '.join(fields)}"
                )
                raise SceneError(f"{section}.{key} = {_fmt(value)}: unknown key{hint}")
        resolved[section] = {}
        for key, field in fields.items():
            if key not in table:
                raise SceneError(f"{section}.{key}: missing (default {_fmt(field['default'])})")
            resolved[section][key] = _check_value(f"{section}.{key}", table[key], field)
    for check in CROSS_CHECKS:
        message = check(resolved)
        if message is not None:
            raise SceneError(message)
    return resolved


def parse_value(text, name="value"):
    """A value as the command line gives it: a TOML value (6000, 1e3, inf, true), else the bare text.

    The bare text lets choices go without quotes (``--set contact.static_tangential=stick``).  An
    integer past Python's int-string limit (4300 digits) is a SceneError naming ``name``.
    """
    raw = text.strip()
    try:
        return tomllib.loads("v = " + raw)["v"]
    except tomllib.TOMLDecodeError:
        return raw
    except ValueError:  # "Exceeds the limit (4300 digits) for integer string conversion"
        raise SceneError(
            f"{name} = <a number of {len(raw)} characters>: must be a number within the field's range, of at most "
            "4300 digits (Python's limit of an integer read from text)"
        ) from None


def _parse_override(text):
    """Split a --set string "section.key=value" into ("section.key", value)."""
    name, sep, raw = text.partition("=")
    parts = name.strip().split(".")
    if not sep or len(parts) != 2 or not all(parts):
        raise SceneError(f"malformed override {_fmt(text)}: expected section.key=value")
    return name.strip(), parse_value(raw, name.strip())


def _apply(scene, overrides):
    """Set overrides ("section.key=value" strings or a {"section.key": value} mapping) in scene, in place."""
    if isinstance(overrides, str | Iterable) and not isinstance(overrides, Mapping):  # one string: one override
        overrides = [overrides] if isinstance(overrides, str) else list(overrides)
    if not isinstance(overrides, Mapping | list) or not all(isinstance(o, str) for o in overrides or ()):
        raise TypeError('overrides: expected "section.key=value" strings or a {"section.key": value} mapping')
    pairs = overrides.items() if isinstance(overrides, Mapping) else map(_parse_override, overrides)
    for name, value in pairs:
        section, dot, key = name.partition(".")
        if not (section and dot and key):
            raise SceneError(f"{name} = {_fmt(value)}: expected a field name section.key")
        table = scene.setdefault(section, {})
        # A section that the file made a non-table is left for validate to report.
        if isinstance(table, dict):
            table[key] = value
    return scene


def _read_scene_text(path):
    """The text of the scene file path; SceneError (naming the file) if it is not a regular file (a
    directory, FIFO, device or socket: checked before it is opened, a FIFO would block), cannot be
    read, is not UTF-8 or starts with a byte-order mark.  A missing file stays FileNotFoundError."""
    with contextlib.suppress(OSError):  # missing or unreadable: open says which
        if not stat.S_ISREG(os.stat(path).st_mode) and not stat.S_ISDIR(os.stat(path).st_mode):
            raise SceneError(f"scene file {path}: not a regular file (a FIFO, device or socket); give a TOML file")
    try:
        with open(path, "rb") as file:
            data = file.read()
    except FileNotFoundError:
        raise
    except IsADirectoryError as exc:
        raise SceneError(f"scene file {path}: is a directory, not a TOML file") from exc
    except OSError as exc:
        raise SceneError(f"scene file {path}: cannot be read: {exc.strerror or exc}") from exc
    if data.startswith(b"\xef\xbb\xbf"):
        raise SceneError(
            f"scene file {path}: starts with a UTF-8 byte-order mark (BOM), which TOML does not allow; "
            "save it as UTF-8 without BOM"
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise SceneError(
            f"scene file {path}: not UTF-8 text (byte 0x{data[exc.start]:02x} at line {line}); TOML files are UTF-8"
        ) from exc


def load_scene(
    path: str | os.PathLike | None = None, overrides: Iterable[str] = (), values: Mapping | None = None
) -> dict:
    """Resolve a scene: the defaults, then the TOML file at path, then overrides, then values.

    path : str or path-like, optional -- a TOML file of ``[section]`` tables.
    overrides : iterable of str -- "section.key=value" (the CLI's --set), applied
        in order; the value is read by :func:`parse_value`.  One string is one override.  A mapping
        ``{"section.key": value}`` sets the values as given.
    values : mapping, optional -- ``{"section.key": value}`` set as given, after the overrides
        (``load_scene(values={"operation.load": 9000})``).

    Returns the validated scene (see :func:`validate`).  Raises
    :class:`SceneError` on a scene file that is a directory, unreadable, not UTF-8 or starts
    with a byte-order mark, on invalid TOML, a malformed override or an invalid scene;
    FileNotFoundError if the file does not exist.
    """
    check_argument("path", path, (str, bytes, os.PathLike), "a scene TOML file path (str or os.PathLike)")
    check_argument("values", values, Mapping, 'a {"section.key": value} mapping')
    scene = default_scene()
    if path is not None:
        try:
            data = tomllib.loads(_read_scene_text(path))
        except tomllib.TOMLDecodeError as exc:
            raise SceneError(f"{path}: invalid TOML: {exc}") from exc
        for section, table in data.items():
            if isinstance(table, dict) and isinstance(scene.get(section), dict):
                scene[section].update(table)
            else:
                # Unknown sections and non-tables are kept so that validate reports them.
                scene[section] = table
    return validate(_apply(_apply(scene, overrides), values or {}))


def as_scene(scene_or_path=None, overrides=()):
    """The validated scene from a scene dict, a TOML path or None (the paper's scene), then overrides:
    as for :func:`load_scene` ("section.key=value" strings or a ``{"section.key": value}`` mapping).
    A given dict is copied, not modified.
    """
    if isinstance(scene_or_path, Mapping):
        return validate(_apply(copy.deepcopy(dict(scene_or_path)), overrides))
    check_argument("base_scene", scene_or_path, (str, bytes, os.PathLike), "a scene dict or a TOML file path")
    return load_scene(scene_or_path, overrides)


def scene_to_toml(scene):
    """The scene as TOML text, each field commented with its doc; load_scene reads it back unchanged.

    The scene is validated first, so only a usable scene is ever written.  Floats
    are written with repr (exact round trip; inf as ``inf``).
    """
    scene = validate(scene)
    lines = []
    for section, fields in SCHEMA.items():
        lines.append(f"[{section}]")
        for key, field in fields.items():
            lines.append(f"{key} = {_fmt(scene[section][key])}  # {field['doc']}")
        lines.append("")
    return "\n".join(lines)

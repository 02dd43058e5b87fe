"""The shape of the package, checked so that it stays: sizes, layers, and where the scene dict may go.

A module is at most 400 lines (the SCHEMA data table excepted), a function at most 60 (scripts too),
a module of ``skroll/rolling/`` at most 250; nothing in the numerics imports from a layer above it;
below the drivers no function takes a ``scene`` and no code reads a scene section by its name.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "skroll"
SCRIPTS = sorted(p for d in ("benchmarks", "paper_figures", "examples") for p in (ROOT / d).glob("*.py"))
MODULES = sorted(PACKAGE.rglob("*.py"))
DATA_TABLES = {"skroll/schema.py"}  # one SCHEMA row per field: a table, not code
SECTIONS = ("tire", "rubber", "drum", "operation", "contact", "mesh", "static", "solver", "rolling", "thermal")
# the layers below the drivers: they take records (skroll.model), never the scene dict
BELOW_DRIVERS = (
    [p for p in MODULES if p.parent.name in ("numerics", "checks")]
    + [PACKAGE / name for name in ("post.py", "result.py", "output.py")]
    + sorted((PACKAGE / "rolling").glob("*.py"))
)
DRIVERS = {"solve_rolling", "solve_static"}  # entries that resolve a scene dict into a Model


def rel(path):
    return path.relative_to(ROOT).as_posix()


def functions(tree):
    return [n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)]


def long_functions(path, limit=60):
    tree = ast.parse(path.read_text())
    return [f"{rel(path)}:{f.lineno} {f.name} ({f.end_lineno - f.lineno + 1} lines)"
            for f in functions(tree) if f.end_lineno - f.lineno + 1 > limit]  # fmt: skip


def test_no_module_is_over_400_lines():
    over = [f"{rel(p)} ({n} lines)" for p in MODULES if rel(p) not in DATA_TABLES
            for n in [len(p.read_text().splitlines())] if n > 400]  # fmt: skip
    assert not over


def test_every_module_of_the_rolling_package_is_at_most_250_lines():
    over = [rel(p) for p in (PACKAGE / "rolling").glob("*.py") if len(p.read_text().splitlines()) > 250]
    assert not over


@pytest.mark.parametrize("where", ["skroll", "scripts"])
def test_no_function_is_over_60_lines(where):
    paths = MODULES if where == "skroll" else SCRIPTS
    assert not [line for p in paths for line in long_functions(p)]


def imported_modules(path):
    """The skroll modules ``path`` imports, as dotted names (relative imports resolved)."""
    package = ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
    names = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = package.split(".")[: len(package.split(".")) - node.level + 1] if node.level else []
            names.append(".".join(base + ([node.module] if node.module else [])))
        elif isinstance(node, ast.Import):
            names += [a.name for a in node.names]
    return [n for n in names if n.startswith("skroll")]


def test_the_numerics_import_nothing_above_them():
    # skroll.errors is the bottom of the package: the errors every layer raises, importing nothing
    upward = [f"{rel(p)} imports {m}" for p in (PACKAGE / "numerics").glob("*.py")
              for m in imported_modules(p) if not m.startswith(("skroll.numerics", "skroll.errors"))]  # fmt: skip
    assert not upward


def test_below_the_drivers_no_function_takes_the_scene_dict():
    takes = []
    for path in BELOW_DRIVERS:
        for f in functions(ast.parse(path.read_text())):
            args = [a.arg for a in f.args.args + f.args.kwonlyargs]
            if "scene" in args and f.name not in DRIVERS:
                takes.append(f"{rel(path)}:{f.lineno} {f.name}")
    assert not takes


def test_below_the_drivers_no_code_reads_a_scene_section_by_name():
    reads = []
    for path in BELOW_DRIVERS:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant):
                inner = node.value
                if node.slice.value in SECTIONS and not (
                    isinstance(inner, ast.Name) and inner.id in ("summary", "SCHEMA")
                ):
                    reads.append(f"{rel(path)}:{node.lineno} [{node.slice.value!r}]")
    assert not reads

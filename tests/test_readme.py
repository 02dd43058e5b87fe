"""The README and docs/ cannot drift from the code: the scene sections, the module table, the length,
and every relative link are checked against the repository."""

import re
from pathlib import Path
from urllib.parse import unquote

from skroll.scene import SCHEMA

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PACKAGE = ROOT / "skroll"
MAX_README_LINES = 170
CODE_DIRS = ["skroll", "tests", "benchmarks", "examples", "paper_figures"]


def _section(text, heading):
    """The body of the '## heading' section of a Markdown text."""
    return text.split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]


def readme_scene_sections(text):
    """The backticked names of the sentence 'A scene is a TOML file with the sections ...;'."""
    sentence = re.search(r"A scene is a TOML file with the sections(.*?);", text, re.S)
    assert sentence, "README: the sentence listing the scene sections is missing"
    return re.findall(r"`([a-z_]+)`", sentence.group(1))


def readme_modules(text):
    """Paths relative to skroll/ named in the first column of the 'Package layout' table.

    A cell `pkg/` `a.py` `b.py` names the subpackage pkg/ and its modules pkg/a.py, pkg/b.py;
    a cell without a `pkg/` names top-level modules."""
    names = set()
    for row in re.findall(r"^\|([^|\n]*)\|[^\n]*\|$", _section(text, "Package layout"), re.M):
        prefix = ""
        for token in re.findall(r"`([^`]+)`", row):
            if token.endswith("/"):
                prefix = token
                names.add(token)
            else:
                names.add(prefix + token)
    return names


def package_modules():
    """Every module (.py, but a subpackage's __init__.py) and every subpackage under skroll/."""
    names = set()
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE).parts
        if "__pycache__" in parts:
            continue
        names.update("/".join(parts[:i]) + "/" for i in range(1, len(parts)))
        if len(parts) == 1 or parts[-1] != "__init__.py":
            names.add("/".join(parts))
    return names


def relative_links(text):
    """(target, line number) of every Markdown link or image that is not a URL or a bare anchor."""
    links = []
    in_code = False
    for number, line in enumerate(text.splitlines(), 1):
        if line.lstrip().startswith("```"):
            in_code = not in_code
        if in_code:
            continue
        for target in re.findall(r"\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)", re.sub(r"`[^`]*`", "", line)):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
                continue
            links.append((target, number))
    return links


def test_readme_lists_the_scene_sections_of_the_schema():
    assert readme_scene_sections(README.read_text()) == list(SCHEMA)


def test_readme_module_table_names_every_module_and_no_other():
    named, present = readme_modules(README.read_text()), package_modules()
    assert not present - named, f"modules missing from the README's table: {sorted(present - named)}"
    assert not named - present, f"the README's table names modules that do not exist: {sorted(named - present)}"


def test_readme_is_short():
    lines = len(README.read_text().splitlines())
    assert lines <= MAX_README_LINES, f"README.md has {lines} lines, more than {MAX_README_LINES}"


def test_every_relative_link_of_readme_and_docs_points_into_the_repository():
    broken = []
    for doc in [README, *sorted((ROOT / "docs").glob("*.md"))]:
        for target, number in relative_links(doc.read_text()):
            file = unquote(target.split("#", 1)[0])
            resolved = (doc.parent / file).resolve()
            inside = resolved == ROOT or ROOT in resolved.parents
            if not inside or not resolved.exists():
                broken.append(f"{doc.relative_to(ROOT)}:{number}: {target}")
    assert not broken, "links to nothing or outside the repository:\n" + "\n".join(broken)


def heading_anchors(text):
    """GitHub's anchors of a Markdown text's headings: lowercased, punctuation dropped, spaces to dashes."""
    anchors = set()
    for heading in re.findall(r"^#{1,6}\s+(.+?)\s*$", re.sub(r"```.*?```", "", text, flags=re.S), re.M):
        anchors.add(re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-"))
    return anchors


def anchored_references():
    """(document, anchor, where) of every link into a .md file with an anchor: from README.md and
    docs/*.md, and the model.md#... / numerics.md#... references in the code of CODE_DIRS."""
    refs = []
    for doc in [README, *sorted((ROOT / "docs").glob("*.md"))]:
        for target, number in relative_links(doc.read_text()):
            file, _, anchor = target.partition("#")
            if anchor and file.endswith(".md"):
                refs.append(((doc.parent / unquote(file)).resolve(), anchor, f"{doc.relative_to(ROOT)}:{number}"))
            elif anchor and not file:
                refs.append((doc, anchor, f"{doc.relative_to(ROOT)}:{number}"))
    sources = [p for d in CODE_DIRS for p in sorted((ROOT / d).rglob("*.py"))]
    for source in sources:
        for name, anchor in re.findall(r"\b(model|numerics)\.md#([\w-]+)", source.read_text()):
            refs.append((ROOT / "docs" / f"{name}.md", anchor, str(source.relative_to(ROOT))))
    return refs


def test_every_anchor_linked_from_docs_and_code_exists():
    anchors = {}
    missing = []
    for doc, anchor, where in anchored_references():
        if doc not in anchors:
            anchors[doc] = heading_anchors(doc.read_text()) if doc.exists() else set()
        if anchor not in anchors[doc]:
            missing.append(f"{where}: {doc.name}#{anchor}")
    assert not missing, "anchors that no heading makes:\n" + "\n".join(missing)


def test_the_checks_fail_on_drift():
    """The parsers see what they must: a missing section, an extra module, a broken link."""
    text = README.read_text()
    assert readme_scene_sections(text.replace("`thermal`, ", "")) != list(SCHEMA)
    table = _section(text, "Package layout")
    assert "nonexistent.py" in readme_modules(text.replace(table, table + "| `nonexistent.py` | x |\n"))
    assert "the-auto-order" in heading_anchors("### The `auto` order\n")
    assert relative_links("[x](no/such/file.md) [y](https://example.org) [z](#anchor)") == [("no/such/file.md", 1)]

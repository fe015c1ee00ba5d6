"""The layer rule, read from the source: the core imports no unit, a unit imports no other unit, and
only the harness (simulators, closed loops, benchmarks, the CLI) composes them.

    panodock/ (core)  <-  air/, ground/ (units)  <-  panodock/harness/ (composition, CLI)

Imports are read with ``ast`` (``import x``, ``from x import y``, relative imports) and from
string literals passed to ``importlib.import_module`` or written as ``"pkg.module:function"``
targets, so a lazy or string import breaks the rule as surely as a plain one.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GENERATED = {ROOT / "panodock" / "dialect" / "panodock.py"}
# The one file the rule exempts: ``python -m panodock`` starts the harness CLI; nothing imports it.
ENTRY_POINTS = {ROOT / "panodock" / "__main__.py"}

# layer -> the top-level packages (or package prefixes) its modules may not import
FORBIDDEN = {
    "core": ("air", "ground", "panodock.harness"),
    "air": ("ground", "panodock.harness"),
    "ground": ("air", "panodock.harness"),
}
PROJECT_PACKAGES = ("panodock", "air", "ground", "mavlink_dialect")


def layer_of(path: Path) -> str | None:
    rel = path.relative_to(ROOT).parts
    if rel[0] == "panodock":
        return "harness" if len(rel) > 1 and rel[1] == "harness" else "core"
    if rel[0] in ("air", "ground"):
        return rel[0]
    return None


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _looks_like_module(text: str) -> bool:
    name = text.split(":", 1)[0]
    return (name.split(".", 1)[0] in PROJECT_PACKAGES and "." in name
            and all(part.isidentifier() for part in name.split(".")))


def imported_modules(source: str, module: str, is_package: bool) -> set[str]:
    """Every project module ``source`` imports, plainly, relatively or through a string."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".") if is_package else module.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            found.add(prefix)
            found.update(f"{prefix}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and _looks_like_module(node.value):
            found.add(node.value.split(":", 1)[0])
    return found


def violations_in(path: Path, source: str | None = None) -> list[str]:
    layer = layer_of(path)
    if layer not in FORBIDDEN or path in ENTRY_POINTS or path in GENERATED:
        return []
    text = path.read_text(encoding="utf-8") if source is None else source
    names = imported_modules(text, _module_name(path), path.name == "__init__.py")
    bad = sorted(n for n in names for f in FORBIDDEN[layer] if n == f or n.startswith(f + "."))
    return [f"{path.relative_to(ROOT)} ({layer}) imports {name}" for name in bad]


def source_files() -> list[Path]:
    return sorted(p for top in ("panodock", "air", "ground") for p in (ROOT / top).rglob("*.py"))


def test_no_module_breaks_the_layer_rule():
    problems = [v for path in source_files() for v in violations_in(path)]
    assert problems == []


@pytest.mark.parametrize("snippet", [
    "import air.mission\n",
    "from ground.tracking import Tracker\n",
    "from panodock.harness.sim import scenario\n",
    "def f():\n    from air import companion\n",
    "import importlib\nimportlib.import_module('ground.parameters')\n",
    "TARGETS = {'x': 'air.parameters:AIR_PARAMS'}\n",
])
def test_the_rule_fails_when_a_core_module_imports_a_unit(snippet):
    path = ROOT / "panodock" / "frames.py"
    assert violations_in(path, snippet), snippet


def test_relative_imports_resolve_to_their_layer():
    # panodock/harness/sim/x.py: "from .. import cli" is panodock.harness.cli, fine for the harness
    # but not for a core module that climbs into the harness.
    core = ROOT / "panodock" / "params" / "store.py"
    assert violations_in(core, "from ..harness import cli\n") == [
        "panodock/params/store.py (core) imports panodock.harness",
        "panodock/params/store.py (core) imports panodock.harness.cli"]
    assert violations_in(ROOT / "air" / "mission.py", "from .pad_feed import PadStatus\n") == []


def test_units_do_not_import_each_other_or_the_harness():
    assert violations_in(ROOT / "air" / "companion.py", "from ground.broadcaster import PadBroadcaster\n")
    assert violations_in(ROOT / "ground" / "tracking.py", "import air\n")
    assert violations_in(ROOT / "ground" / "cli.py", "from panodock.harness.cli import main\n")
    assert violations_in(ROOT / "panodock" / "harness" / "sim" / "closed_loop.py", "import air, ground\n") == []


def test_no_hand_written_module_is_over_the_size_limit():
    from panodock.harness.module_table import MAX_LINES, module_rows

    too_long = [f"{r.path} ({r.lines} lines)" for r in module_rows() if r.lines > MAX_LINES]
    assert too_long == []


def test_every_module_says_what_it_holds_and_the_readme_lists_it():
    from panodock.harness.module_table import README, module_rows, readme_with_table, table_markdown

    rows = module_rows()
    assert [str(r.path) for r in rows if not r.summary and r.path.name != "__init__.py"] == []
    readme = README.read_text(encoding="utf-8")
    assert readme_with_table(readme, table_markdown(rows)) == readme, \
        "run: python -m panodock.harness.module_table --write"

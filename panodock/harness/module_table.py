"""The README's module table: every hand-written module, its layer, its size and the first line of
its docstring, generated from the source (``python -m panodock.harness.module_table --write``).

A test keeps the README's copy current and holds every hand-written module under
:data:`MAX_LINES` lines (the generated dialect bindings excepted).
"""

from __future__ import annotations

import argparse
import ast
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
PACKAGES = ("panodock", "air", "ground", "mavlink_dialect")
GENERATED = frozenset({Path("panodock/dialect/panodock.py")})
MAX_LINES = 450
BEGIN, END = "<!-- module-table:begin -->", "<!-- module-table:end -->"
LAYERS = (("core", "the core: imports no unit"), ("air", "the air unit"), ("ground", "the ground unit"),
          ("harness", "the harness: composes the units (simulators, loops, judge, benchmarks, CLI)"),
          ("dialect", "the dialect source"))


@dataclass(frozen=True)
class ModuleRow:
    path: Path  # relative to the repository
    layer: str
    lines: int
    summary: str


def layer_of(rel: Path) -> str:
    top = rel.parts[0]
    if top == "panodock":
        return "harness" if len(rel.parts) > 1 and rel.parts[1] == "harness" else "core"
    return "dialect" if top == "mavlink_dialect" else top


def _summary(source: str) -> str:
    doc = ast.get_docstring(ast.parse(source)) or ""
    first = " ".join(doc.strip().split("\n\n", 1)[0].split())
    return first.replace("|", "\\|")


def module_rows(root: Path = ROOT) -> list[ModuleRow]:
    rows = []
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            rel = path.relative_to(root)
            if rel in GENERATED or "__pycache__" in rel.parts:
                continue
            source = path.read_text(encoding="utf-8")
            if rel.name == "__init__.py" and not source.strip():
                continue
            rows.append(ModuleRow(rel, layer_of(rel), source.count("\n"), _summary(source)))
    return rows


def table_markdown(rows: list[ModuleRow]) -> str:
    parts = [BEGIN, ""]
    for layer, title in LAYERS:
        mine = [r for r in rows if r.layer == layer]
        if not mine:
            continue
        parts += [f"**{title}** ({len(mine)} modules)", "", "| module | lines | what it holds |",
                  "| --- | ---: | --- |"]
        parts += [f"| `{r.path.as_posix()}` | {r.lines} | {r.summary or '–'} |" for r in mine]
        parts.append("")
    parts.append(END)
    return "\n".join(parts)


def readme_with_table(readme: str, table: str) -> str:
    """``readme`` with the text between the markers replaced by ``table``."""
    start, end = readme.index(BEGIN), readme.index(END) + len(END)
    return readme[:start] + table + readme[end:]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--write", action="store_true", help="rewrite the table in README.md")
    args = parser.parse_args(argv)
    table = table_markdown(module_rows())
    if args.write:
        README.write_text(readme_with_table(README.read_text(encoding="utf-8"), table), encoding="utf-8")
        print(f"wrote the module table in {README}")
    else:
        print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

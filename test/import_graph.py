"""The import graph of the workspace's Python packages, read from the source (no module is imported).

Every ``import`` and ``from ... import`` statement counts, at module level or inside a function,
so an import hidden in a function cannot hide a cycle. Packages are found by globbing
``src/<package>/<package>/**/*.py``: a new module is in the graph the moment it exists.
"""

from __future__ import annotations

import ast
import sys
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class ImportGraph:
    """First-party modules, the first-party modules each imports, and the third-party top-level names."""

    files: dict[str, Path] = field(default_factory=dict)
    internal: dict[str, set[str]] = field(default_factory=dict)
    external: dict[str, set[str]] = field(default_factory=dict)
    stdlib: dict[str, set[str]] = field(default_factory=dict)

    def cycles(self) -> list[list[str]]:
        """Strongly connected components of more than one module (or a module importing itself)."""
        index: dict[str, int] = {}
        low: dict[str, int] = {}
        stack: list[str] = []
        on_stack: set[str] = set()
        found: list[list[str]] = []
        counter = [0]

        def visit(v: str) -> None:  # Tarjan's algorithm
            index[v] = low[v] = counter[0]
            counter[0] += 1
            stack.append(v)
            on_stack.add(v)
            for w in sorted(self.internal.get(v, ())):
                if w not in index:
                    visit(w)
                    low[v] = min(low[v], low[w])
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
            if low[v] == index[v]:
                component = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    component.append(w)
                    if w == v:
                        break
                if len(component) > 1 or v in self.internal.get(v, ()):
                    found.append(sorted(component))

        for module in sorted(self.files):
            if module not in index:
                visit(module)
        return found


def module_name(package_root: Path, path: Path) -> str:
    parts = list(path.relative_to(package_root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def build_graph(src: Path, first_party: tuple[str, ...] | None = None) -> ImportGraph:
    """The graph of every package ``src/<name>/<name>/`` (``first_party``: those names; default all found)."""
    roots = sorted(p for p in src.glob("*/*") if p.is_dir() and p.name == p.parent.name and (p / "__init__.py").exists())
    names = first_party or tuple(r.name for r in roots)
    graph = ImportGraph()
    for root in roots:
        for path in sorted(root.rglob("*.py")):
            graph.files[module_name(root, path)] = path
    for module, path in graph.files.items():
        internal, external, stdlib = set(), set(), set()
        is_package = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:  # relative: resolve against this module's package
                    package = module.split(".") if is_package else module.split(".")[:-1]
                    package = package[: len(package) - (node.level - 1)]
                    base = ".".join([*package, base] if base else package)
                # "from a.b import c" imports the module a.b.c when there is one, else a name of a.b
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in graph.files else base for a in node.names]
            for target in targets:
                top = target.split(".")[0]
                if top in names:
                    while target not in graph.files and "." in target:
                        target = target.rsplit(".", 1)[0]
                    if target != module:
                        internal.add(target)
                elif top in sys.stdlib_module_names:
                    stdlib.add(top)
                elif top != "__future__":
                    external.add(top)
        graph.internal[module] = internal
        graph.external[module] = external
        graph.stdlib[module] = stdlib
    return graph

"""The import contract: handeye's modules form a DAG that follows the layer order below.

The graph is built from the source with :mod:`ast`, so imports inside functions and under
``if TYPE_CHECKING:`` count like module-level ones: a function-level import may delay an import,
never hide an upward edge or a cycle. ``docs/architecture.md`` draws the same table.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

#: Bottom to top: a module may import modules of its own layer or of layers below, never above.
#: Each name is the first component under ``handeye`` (a subpackage or a module); ``handeye``
#: alone is the package root, whose ``__init__`` re-exports the public API.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("_version", "errors", "geometry", "limits", "parallel", "setup", "stats"),
    ("solvers", "kinematics", "vision", "io"),
    ("calibration", "opencv_compat", "optimizers"),
    ("refine",),
    ("simulation",),
    ("planning", "experiments"),
    ("pipeline",),
    ("report",),
    ("capture",),
    ("handeye",),
    ("cli", "__main__"),
)

#: Known upward edges, each with the reason it is tolerated for now.
ALLOWED_EDGES: Mapping[tuple[str, str], str] = {}


def module_names(src: Path, package: str) -> dict[str, Path]:
    """Every module of ``package`` under ``src``: dotted name -> its file."""
    names = {}
    for path in sorted((src / package).rglob("*.py")):
        parts = path.relative_to(src).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names[".".join(parts)] = path
    return names


def _resolve(target: str, modules: Mapping[str, Path]) -> str | None:
    """The longest known module that ``target`` names or lies in; None outside the package."""
    while target and target not in modules:
        target = target.rpartition(".")[0]
    return target or None


def import_graph(src: Path, package: str) -> dict[str, dict[str, int]]:
    """Module -> {imported module of the package: line of the first such import}.

    Every ``import`` / ``from ... import`` statement counts, wherever it stands (module level, in
    a function, under ``TYPE_CHECKING``); relative forms are resolved; ``from pkg import name``
    points at ``pkg.name`` when that is a module and at ``pkg`` otherwise.
    """
    modules = module_names(src, package)
    graph: dict[str, dict[str, int]] = {}
    for name, path in modules.items():
        is_package = path.name == "__init__.py"
        edges: dict[str, int] = {}
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = name.split(".")
                    anchor = anchor[: len(anchor) - node.level + is_package]
                    base = ".".join(anchor + ([base] if base else []))
                targets = [f"{base}.{alias.name}" for alias in node.names]
            for target in targets:
                resolved = _resolve(target, modules)
                if resolved is not None and resolved != name:
                    edges.setdefault(resolved, node.lineno)
        graph[name] = edges
    return graph


def layer_of(module: str, layers: Sequence[Sequence[str]]) -> int:
    """Index in ``layers`` of the component that holds ``module``."""
    parts = module.split(".")
    component = parts[1] if len(parts) > 1 else parts[0]
    for index, names in enumerate(layers):
        if component in names:
            return index
    raise AssertionError(f"{module}: its component {component!r} is in no layer of the table")


def _cycles(graph: Mapping[str, Mapping[str, int]]) -> list[list[str]]:
    """One cycle (as a closed path) per strongly connected component with more than one module."""
    components = [c for c in _components(graph) if len(c) > 1]
    return [_path_within(sorted(c)[0], set(c), graph) for c in components]


def _components(graph: Mapping[str, Mapping[str, int]]) -> list[list[str]]:
    """The strongly connected components of ``graph`` (Tarjan), in the order they complete."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            components.append(_pop_component(stack, on_stack, v))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return components


def _pop_component(stack: list[str], on_stack: set[str], root: str) -> list[str]:
    """Pop ``stack`` down to ``root``: the component ``root`` closes, in pop order."""
    component = []
    while True:
        w = stack.pop()
        on_stack.discard(w)
        component.append(w)
        if w == root:
            return component


def _path_within(start: str, members: set[str], graph: Mapping[str, Mapping[str, int]]) -> list:
    """A shortest closed path start -> ... -> start through ``members`` (breadth first)."""
    parent = {start: None}
    queue = [start]
    for v in queue:
        for w in sorted(graph[v]):
            if w == start:
                path = [v]
                while path[-1] != start:
                    path.append(parent[path[-1]])
                return [*reversed(path), start]
            if w in members and w not in parent:
                parent[w] = v
                queue.append(w)
    raise AssertionError(f"{start}: no cycle through its component")


def violations(
    graph: Mapping[str, Mapping[str, int]],
    layers: Sequence[Sequence[str]],
    allowed: Mapping[tuple[str, str], str] = ALLOWED_EDGES,
) -> list[str]:
    """One message per upward edge (importer, line, imported, layers) and per import cycle."""
    found = []
    for module in sorted(graph):
        for imported, line in sorted(graph[module].items()):
            low, high = layer_of(module, layers), layer_of(imported, layers)
            if high > low and (module, imported) not in allowed:
                found.append(
                    f"upward import: {module} (layer {low + 1}) line {line} imports "
                    f"{imported} (layer {high + 1})"
                )
    for cycle in _cycles(graph):
        found.append("import cycle: " + " -> ".join(cycle))
    return found


def test_package_imports_follow_the_layers():
    """No handeye module imports a higher layer, and no import cycle exists, function-level too."""
    problems = violations(import_graph(SRC, "handeye"), LAYERS)
    assert not problems, "\n".join(problems)


def test_allowed_edges_exist():
    """Every tolerated upward edge is still in the source (a fixed one leaves the table)."""
    # The graph (a parse of every module, the cost of this test) only when there is an edge.
    graph = import_graph(SRC, "handeye") if ALLOWED_EDGES else {}
    stale = [edge for edge in ALLOWED_EDGES if edge[1] not in graph.get(edge[0], {})]
    assert not stale, f"edges no longer present, drop them from ALLOWED_EDGES: {stale}"


def _write(root: Path, files: Mapping[str, str]) -> None:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_checker_catches_a_cycle_hidden_in_a_function_and_an_upward_edge(tmp_path):
    """A synthetic package with a function-level cycle and an upward import fails the contract."""
    _write(
        tmp_path,
        {
            "pkg/__init__.py": "",
            "pkg/low/__init__.py": "from .a import f\n",
            "pkg/low/a.py": "def f():\n    from pkg.low import b\n    return b\n",
            "pkg/low/b.py": "from . import c\n",
            "pkg/low/c.py": "import pkg.low.a\n",
            "pkg/high.py": "from pkg.low.a import f\n",
            "pkg/bad.py": "def g():\n    from pkg import high\n",
        },
    )
    layers = (("low", "bad"), ("high",), ("pkg",))
    graph = import_graph(tmp_path, "pkg")
    assert graph["pkg.low"] == {"pkg.low.a": 1}
    assert graph["pkg.low.b"] == {"pkg.low.c": 1}
    problems = violations(graph, layers, allowed={})
    assert problems == [
        "upward import: pkg.bad (layer 1) line 2 imports pkg.high (layer 2)",
        "import cycle: pkg.low.a -> pkg.low.b -> pkg.low.c -> pkg.low.a",
    ]


def test_checker_passes_a_layered_package(tmp_path):
    """Downward and same-layer imports, relative or absolute, satisfy the contract."""
    _write(
        tmp_path,
        {
            "pkg/__init__.py": "from pkg.high import h\n",
            "pkg/low.py": "import math\n",
            "pkg/high.py": "from . import low\n\ndef h():\n    from .low import math\n",
        },
    )
    layers = (("low",), ("high",), ("pkg",))
    assert violations(import_graph(tmp_path, "pkg"), layers, allowed={}) == []


DOC = SRC.parent / "docs" / "architecture.md"


def documented_modules(doc: str) -> set[str]:
    """The module files ``docs/architecture.md`` names in its list (backticked paths)."""
    return set(re.findall(r"`([a-z_0-9/]+\.py)`", doc.split("## Modules", 1)[1]))


def test_architecture_doc_lists_every_module():
    """Every module of the package is listed (with its job) in docs/architecture.md, and every
    listed module exists: subpackages' ``__init__.py`` only where they hold more than names."""
    files = {p.relative_to(SRC / "handeye").as_posix() for p in (SRC / "handeye").rglob("*.py")}
    required = {f for f in files if not f.endswith("/__init__.py")}
    listed = documented_modules(DOC.read_text())
    assert not required - listed, f"not in docs/architecture.md: {sorted(required - listed)}"
    assert not listed - files, f"listed but not in the package: {sorted(listed - files)}"


def test_architecture_doc_draws_the_tested_layers():
    """The layer drawing of docs/architecture.md names the same components, layer by layer."""
    drawing = DOC.read_text().split("```", 2)[1]
    rows = {}
    for line in drawing.splitlines():
        m = re.match(r"\s*(\d+)\s+(.*)", line)
        if m:
            words = m.group(2).split()
            rows[int(m.group(1))] = words
    for index, names in enumerate(LAYERS):
        drawn = rows[index + 1]
        assert all(
            n in drawn or (n == "__main__" and "__main__" in " ".join(drawn)) for n in names
        )

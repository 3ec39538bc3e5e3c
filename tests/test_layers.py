"""The layering of the README's "Layout of the code", enforced on the import graph of
``src/biooc``.

Every ``import`` and ``from ... import`` counts, at module level or inside a function: a lazy
import still ties the two modules together. Two rules:

- no cycle: the module graph has no strongly connected component of more than one module;
- no import up: a module of one layer imports only modules of its own layer or of the layers
  before it, in the order of :data:`LAYERS`.

``python tests/test_layers.py`` prints every violation (an empty list when the layering holds).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

#: The layers, lowest first. A module belongs to the layer of its first name below ``biooc``;
#: ``examples`` and ``report`` share a layer (the report draws the examples' pages), as do
#: ``errors``, ``interrupts`` (the signal handling every long computation shares) and
#: ``_threads`` (the thread settings, imported before anything loads numpy).
LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors", "interrupts", "_threads"),
    ("mechanics",),
    ("muscles",),
    ("transcription",),
    ("scenario",),
    ("solve",),
    ("results",),
    ("examples", "report"),
    ("pipeline",),
    ("sweep",),
    ("run",),
    ("cli", "bench", "__main__"),
)


def module_files(src: Path) -> dict[str, Path]:
    """Dotted module name -> file, for every module of the ``biooc`` package under ``src``."""
    modules = {}
    for path in sorted((src / "biooc").rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    return modules


def _imported(module: str, node: ast.AST, is_package: bool, modules: dict) -> set[str]:
    names: set[str] = set()
    if isinstance(node, ast.Import):
        names = {a.name for a in node.names}
    elif isinstance(node, ast.ImportFrom):
        if node.level:
            base = module.split(".") if is_package else module.split(".")[:-1]
            base = base[: len(base) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        for alias in node.names:
            sub = f"{target}.{alias.name}"
            names.add(sub if sub in modules else target)
    found = set()
    for name in names:
        while name not in modules and "." in name:
            name = name.rsplit(".", 1)[0]
        if name in modules and name != module:
            found.add(name)
    return found


def import_graph(src: Path = SRC) -> dict[str, set[str]]:
    """Module -> the ``biooc`` modules it imports (anywhere in its body)."""
    modules = module_files(src)
    graph = {}
    for module, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        deps: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                deps |= _imported(module, node, path.name == "__init__.py", modules)
        graph[module] = deps
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def layer_of(module: str) -> int | None:
    """The index in :data:`LAYERS` of a module, None for the package itself."""
    parts = module.split(".")
    if len(parts) == 1:
        return None
    for i, names in enumerate(LAYERS):
        if parts[1] in names:
            return i
    raise LookupError(f"{module}: belongs to no layer of tests/test_layers.py")


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    """Every import of a module of a higher layer, as 'importer -> imported'."""
    found = []
    for module in sorted(graph):
        low = layer_of(module)
        for dep in sorted(graph[module]):
            high = layer_of(dep)
            if low is not None and high is not None and high > low:
                found.append(f"{module} -> {dep}")
    return found


def violations(src: Path = SRC) -> list[str]:
    graph = import_graph(src)
    found = []
    for module in sorted(graph):
        try:
            layer_of(module)
        except LookupError as exc:
            found.append(str(exc))
    if found:
        return found
    found = [f"cycle: {' <-> '.join(c)}" for c in cycles(graph)]
    found += [f"upward import: {u}" for u in upward_imports(graph)]
    return found


def test_every_module_has_a_layer():
    for module in module_files(SRC):
        layer_of(module)  # raises for a module outside the layers


def test_no_cycle_and_no_upward_import():
    assert violations() == []


def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    for name, text in {"biooc/__init__.py": "", **files}.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return tmp_path


def test_the_check_sees_a_cycle_added_inside_a_function(tmp_path):
    src = _package(
        tmp_path,
        {
            "biooc/mechanics/__init__.py": "",
            "biooc/mechanics/a.py": "from biooc.mechanics import b\n",
            "biooc/mechanics/b.py": "def f():\n    from biooc.mechanics.a import g\n",
        },
    )
    assert violations(src) == ["cycle: biooc.mechanics.a <-> biooc.mechanics.b"]


def test_the_check_sees_an_upward_import(tmp_path):
    src = _package(
        tmp_path,
        {
            "biooc/mechanics/__init__.py": "",
            "biooc/mechanics/chain.py": "from ..muscles import hill\n",
            "biooc/muscles/__init__.py": "",
            "biooc/muscles/hill.py": "import numpy\n",
        },
    )
    assert violations(src) == ["upward import: biooc.mechanics.chain -> biooc.muscles.hill"]


def test_the_check_sees_an_upward_import_added_to_the_real_package(tmp_path):
    """Copy of src/biooc with one import added that runs up the layers: the check fails."""
    import shutil

    shutil.copytree(SRC / "biooc", tmp_path / "biooc")
    chain = tmp_path / "biooc" / "mechanics" / "chain.py"
    chain.write_text(
        chain.read_text() + "\n\ndef _up():\n    from biooc.run.solve import run_solve\n"
    )
    found = violations(tmp_path)
    assert "upward import: biooc.mechanics.chain -> biooc.run.solve" in found
    assert violations() == []  # the package itself is untouched


if __name__ == "__main__":
    print("\n".join(violations()) or "the layering holds")
    sys.exit(1 if violations() else 0)

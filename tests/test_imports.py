"""The import graph of fluidsim: no module imports, however indirectly, one that imports it back
(imports inside functions counted), so the layers run one way (registry below scenes below
plugins below config and the CLI)."""
import ast

from .conftest import ROOT

PACKAGE = ROOT / "fluidsim"


def _modules() -> dict[str, ast.Module]:
    found = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        found[name] = (path.name == "__init__.py", ast.parse(path.read_text()))
    return found


def _imports(name: str, is_package: bool, tree: ast.Module, modules) -> set[str]:
    """The fluidsim modules ``name`` imports anywhere in its source (a package's own parents left
    out: importing a submodule runs them, which is no edge of its own)."""
    package = name if is_package else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = package.split(".")[: len(package.split(".")) - node.level + 1] if node.level else []
            target = ".".join(base + ([node.module] if node.module else [])) if node.level else node.module or ""
            out.update(f"{target}.{a.name}" if f"{target}.{a.name}" in modules else target for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return {t for t in out if t in modules and t != name and not name.startswith(t + ".")}


def test_no_module_imports_one_that_imports_it_back():
    modules = _modules()
    graph = {name: _imports(name, *modules[name], modules) for name in modules}
    assert graph["fluidsim.plugins"] >= {"fluidsim.algorithms"}  # the walk sees imports (top level)
    assert "fluidsim.scenes" in graph["fluidsim.plugins"]  # and inside functions
    circles = []
    for start in graph:  # a path from each module back to itself, depth first
        stack, seen = [(start, (start,))], set()
        while stack:
            node, path = stack.pop()
            for nxt in graph[node]:
                if nxt == start:
                    circles.append(" -> ".join(path + (start,)))
                elif nxt not in seen:
                    seen.add(nxt)
                    stack.append((nxt, path + (nxt,)))
    assert not circles, circles

"""The import graph of fluidsim, imports inside functions counted: the layers below are the house's
one written statement of who may import whom (docs/architecture.md draws them). A module imports
only modules of its own layer or below; no import, however indirect, comes back round; the two
leaves import nothing of fluidsim; kernels/ imports only kernels/, the standard library, numpy,
numba and llvmlite."""
import ast
import sys

from .conftest import ROOT

PACKAGE = ROOT / "fluidsim"

LAYERS = (
    ("leaves", ("fluidsim.strict", "fluidsim.diskfull", "fluidsim.registry", "fluidsim.cpus", "fluidsim.kernels")),
    ("data", ("fluidsim.metrics", "fluidsim.results", "fluidsim.memory", "fluidsim.vtk", "fluidsim.data")),
    ("homes", ("fluidsim.scenes", "fluidsim.algorithms")),
    ("loading", ("fluidsim.plugins", "fluidsim.config")),
    ("running", ("fluidsim.runner", "fluidsim.render")),
    ("reporting", ("fluidsim.report",)),
    ("commands", ("fluidsim.api", "fluidsim.stability", "fluidsim.cli", "fluidsim.__main__", "fluidsim")),
)
"""Bottom first. A package named here stands for its modules (``fluidsim.kernels`` for every
kernel module); ``fluidsim`` itself, the package's __init__, hands the registry its loader."""

LEAVES = ("fluidsim.strict", "fluidsim.diskfull", "fluidsim.registry")
"""Import nothing of fluidsim (the registry never imports a home)."""

APART = {"fluidsim.report": ("fluidsim.runner", "fluidsim.algorithms", "fluidsim.kernels", "fluidsim.scenes"),
         "fluidsim.config": ("fluidsim.algorithms", "fluidsim.scenes", "fluidsim.plugins", "fluidsim.kernels")}
"""Beyond the layers: the report reads results files only (``fluidsim report`` compiles nothing,
and reports a run of an algorithm whose home is not installed); a config reaches each
algorithm's parameters and rules through the registry, never a home."""

KERNEL_IMPORTS = frozenset({"numpy", "numba", "llvmlite"}) | frozenset(sys.stdlib_module_names)


def _modules() -> dict[str, tuple[bool, ast.Module]]:
    found = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        found[name] = (path.name == "__init__.py", ast.parse(path.read_text()))
    return found


def _targets(name: str, is_package: bool, tree: ast.Module, modules) -> set[str]:
    """Every module ``name`` imports anywhere in its source, fluidsim's resolved to the module
    (``from .x import y`` is ``x.y`` where y is a module), others by their top-level name."""
    package = name if is_package else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.update(f"{target}.{a.name}" if f"{target}.{a.name}" in modules else target for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def _graph():
    modules = _modules()
    raw = {name: _targets(name, *modules[name], modules) for name in modules}
    # a package's own parents left out: importing a submodule runs them, which is no edge of its own
    inner = {name: {t for t in out if t in modules and t != name and not name.startswith(t + ".")}
             for name, out in raw.items()}
    return modules, raw, inner


def layer_of(module: str) -> int:
    best = None
    for rank, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if module == prefix or module.startswith(prefix + "."):
                if best is None or len(prefix) > best[1]:
                    best = (rank, len(prefix))
    assert best is not None, f"{module} is in no layer of tests/test_imports.py: give it one"
    return best[0]


def test_the_walk_sees_imports_at_the_top_and_inside_functions():
    _, _, graph = _graph()
    assert "fluidsim.registry" in graph["fluidsim.plugins"]  # top level
    assert "fluidsim.metrics" in graph["fluidsim.scenes"]  # inside a function
    assert layer_of("fluidsim.kernels.quadtree.tree") == 0 and layer_of("fluidsim") == len(LAYERS) - 1


def test_no_module_imports_a_layer_above_its_own():
    _, _, graph = _graph()
    upward = [f"{a} ({LAYERS[layer_of(a)][0]}) imports {b} ({LAYERS[layer_of(b)][0]})"
              for a, targets in graph.items() for b in targets if layer_of(b) > layer_of(a)]
    assert not upward, upward


def test_no_module_imports_one_that_imports_it_back():
    _, _, graph = _graph()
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


def test_the_report_and_the_config_never_import_a_home_nor_the_runner():
    _, _, graph = _graph()
    crossing = [f"{a2} imports {b}" for a, banned in APART.items() for a2, targets in graph.items()
                if a2 == a or a2.startswith(a + ".") for b in targets if b.startswith(banned)]
    assert not crossing, crossing


def test_the_leaves_import_nothing_of_fluidsim_and_the_kernels_only_kernels():
    modules, raw, graph = _graph()
    for leaf in LEAVES:
        assert not graph[leaf], f"{leaf} imports {sorted(graph[leaf])}"
    for name in (m for m in modules if m.startswith("fluidsim.kernels")):
        outside = {t for t in graph[name] if not t.startswith("fluidsim.kernels")}
        foreign = {t.split(".")[0] for t in raw[name] if not t.startswith("fluidsim")} - KERNEL_IMPORTS
        assert not outside and not foreign, f"{name} imports {sorted(outside | foreign)}"

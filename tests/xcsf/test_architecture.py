"""The learner's imports (issue 10): ``xcsf/`` imports nothing of the project outside ``xcsf``,
its modules import one another without a circle, and the file format (``io``) and the checkpoints
build on neither the estimator nor each other the wrong way round. Every import statement counts,
wherever it stands: at the top, inside a function, under ``if TYPE_CHECKING:``."""
from __future__ import annotations

import ast
from pathlib import Path
from typing import Dict, List, Optional, Set

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "xcsf"


def project_names(root: Path, own: str) -> Set[str]:
    """Top-level names the checkout itself provides (its packages and modules), but ``own``."""
    names = {p.name for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")
             and any(p.glob("*.py"))}
    names |= {p.stem for p in root.glob("*.py")}
    return names - {own}


def import_graph(package: Path) -> Dict[str, Dict[str, List[int]]]:
    """``{module: {imported name: [line, ...]}}`` for every ``.py`` file of ``package`` (modules
    named by their dotted path, ``<package>`` for ``__init__.py``). A name inside the package is
    the module it resolves to (``from . import learning`` is ``<package>.learning``, ``from .io
    import X`` is ``<package>.io``); a relative import that leaves the package is ``'..'``."""
    name = package.name
    modules = {f"{name}.{p.stem}" if p.stem != "__init__" else name: p for p in sorted(package.glob("*.py"))}
    graph: Dict[str, Dict[str, List[int]]] = {}
    for module, path in modules.items():
        edges: Dict[str, List[int]] = {}
        current = name if module == name else module.rsplit(".", 1)[0]   # the package it is in
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    if node.level > 1:
                        targets = [".."]
                    else:
                        base = current + (f".{node.module}" if node.module else "")
                        subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in modules]
                        targets = subs if len(subs) == len(node.names) else subs + [base]
                else:
                    base = node.module
                    subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in modules]
                    targets = subs if subs and len(subs) == len(node.names) else subs + [base]
            for target in targets:
                if target.startswith(name + "."):    # xcsf.io.Thing -> xcsf.io
                    parts = target.split(".")
                    target = next((".".join(parts[:i]) for i in range(len(parts), 0, -1)
                                   if ".".join(parts[:i]) in modules), target)
                edges.setdefault(target, []).append(node.lineno)
        graph[module] = edges
    return graph


def find_cycle(graph: Dict[str, Dict[str, List[int]]]) -> Optional[List[str]]:
    """A circle of imports among the graph's own modules (``[a, b, ..., a]``), or None."""
    state: Dict[str, int] = {}      # 1: on the current path, 2: done
    path: List[str] = []

    def visit(module):
        state[module] = 1
        path.append(module)
        for target in sorted(graph[module]):
            if target not in graph:
                continue
            if state.get(target) == 1:
                return path[path.index(target):] + [target]
            if state.get(target) is None:
                found = visit(target)
                if found:
                    return found
        path.pop()
        state[module] = 2
        return None

    for module in sorted(graph):
        if state.get(module) is None:
            found = visit(module)
            if found:
                return found
    return None


def reachable(graph, start: str) -> Set[str]:
    """The package's modules that importing ``start`` imports, directly or not."""
    seen, todo = set(), [start]
    while todo:
        for target in graph[todo.pop()]:
            if target in graph and target not in seen:
                seen.add(target)
                todo.append(target)
    return seen


def test_xcsf_imports_nothing_of_the_project_outside_it():
    outside = project_names(ROOT, "xcsf")
    assert {"tasks", "control", "tests"} <= outside
    offenders = [f"{module} imports {target} (line {lines[0]})"
                 for module, edges in import_graph(PACKAGE).items() for target, lines in edges.items()
                 if target == ".." or target.split(".")[0] in outside]
    assert offenders == []


def test_xcsf_has_no_import_circle():
    graph = import_graph(PACKAGE)
    assert {"xcsf", "xcsf.estimator", "xcsf.io", "xcsf.checkpoint"} <= set(graph)
    cycle = find_cycle(graph)
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_the_file_format_and_the_checkpoints_do_not_build_on_the_estimator():
    graph = import_graph(PACKAGE)
    assert "xcsf.estimator" in reachable(graph, "xcsf")          # the analysis sees the real edges
    assert {"xcsf.io"} <= reachable(graph, "xcsf.checkpoint")
    assert not reachable(graph, "xcsf.io") & {"xcsf", "xcsf.estimator", "xcsf.checkpoint"}
    assert not reachable(graph, "xcsf.checkpoint") & {"xcsf", "xcsf.estimator"}


def test_the_analysis_finds_circles_through_function_level_and_type_checking_imports(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("from .a import f\n")
    (pkg / "a.py").write_text("def f():\n    from .b import g\n    return g()\n")
    (pkg / "b.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                              "    from pkg.c import h\n\ndef g():\n    return 1\n")
    (pkg / "c.py").write_text("import os\nfrom . import a\n")
    (pkg / "d.py").write_text("from tasks import arm\nfrom .. import other\n")
    graph = import_graph(pkg)
    assert find_cycle(graph) == ["pkg.a", "pkg.b", "pkg.c", "pkg.a"]
    assert graph["pkg.d"].keys() == {"tasks", ".."}
    (pkg / "c.py").write_text("import os\n")
    assert find_cycle(graph := import_graph(pkg)) is None
    assert reachable(graph, "pkg") == {"pkg.a", "pkg.b", "pkg.c"}

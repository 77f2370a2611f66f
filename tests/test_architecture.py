"""The layering of ../shared/DESIGN.md, checked on the source: every import statement (module level
and inside functions) of xcsf/, control/ and tasks/ is read with ``ast``, and

- ``xcsf`` imports nothing of the project outside ``xcsf``, and its file format (``io``) and
  checkpoints (``checkpoint``) do not build on the estimator;
- ``control`` imports neither ``xcsf`` nor MuJoCo / dm_control, nor ``tasks``;
- ``tasks.plots`` imports no MuJoCo, no XCSF estimator and nothing of ``tasks`` outside itself (the
  one file writer ``xcsf._files`` is allowed);
- nothing imports in a circle: the graph of project modules is acyclic;
- no source file of those packages is over 600 lines (none is generated), the numpydoc sections of
  its docstrings aside (reference that tests/test_public_api.py asks of the public API).
"""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("xcsf", "control", "tasks")
MAX_LINES = 600


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _sources():
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            yield _module_name(path), path


def _imports(name: str, path: Path) -> set[str]:
    """Absolute names of every module ``path`` imports (relative imports resolved)."""
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                stem = base[:len(base) - node.level + 1]
                mod = ".".join(stem + ([node.module] if node.module else []))
            else:
                mod = node.module
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)  # "from pkg import module"
    return out


def graph() -> dict[str, set[str]]:
    modules = dict(_sources())
    return {name: {m for m in _imports(name, path) if m in modules and m != name}
            for name, path in modules.items()}


def _all_imports():
    return {name: _imports(name, path) for name, path in _sources()}


def _top(m):
    return m.split(".")[0]


def test_xcsf_imports_nothing_of_the_project():
    bad = {n: sorted(m for m in imps if _top(m) in ("tasks", "control"))
           for n, imps in _all_imports().items() if n.startswith("xcsf")}
    assert {n: v for n, v in bad.items() if v} == {}


def test_control_imports_neither_xcsf_nor_mujoco():
    bad = {n: sorted(m for m in imps if _top(m) in ("xcsf", "tasks", "mujoco", "dm_control", "dm_env"))
           for n, imps in _all_imports().items() if n.startswith("control")}
    assert {n: v for n, v in bad.items() if v} == {}


def test_plots_draw_only_what_they_are_given():
    allowed = {"xcsf._files", "xcsf._files.atomic_path", "xcsf"}
    bad = {n: sorted(m for m in imps if (_top(m) in ("mujoco", "dm_control", "control")
                                         or (_top(m) == "xcsf" and m not in allowed)
                                         or (_top(m) == "tasks" and not m.startswith("tasks.plots"))))
           for n, imps in _all_imports().items() if n.startswith("tasks.plots")}
    assert {n: v for n, v in bad.items() if v} == {}


def reachable(g: dict[str, set[str]], start: str) -> set[str]:
    """The project modules that importing ``start`` imports, directly or not."""
    seen, todo = set(), [start]
    while todo:
        for m in g.get(todo.pop(), ()):
            if m not in seen:
                seen.add(m)
                todo.append(m)
    return seen


def test_the_file_format_and_the_checkpoints_do_not_build_on_the_estimator():
    g = graph()
    assert "xcsf.estimator" in reachable(g, "xcsf")  # the analysis sees the real edges
    assert "xcsf.io" in reachable(g, "xcsf.checkpoint")
    assert not reachable(g, "xcsf.io") & {"xcsf", "xcsf.estimator", "xcsf.checkpoint"}
    assert not reachable(g, "xcsf.checkpoint") & {"xcsf", "xcsf.estimator"}


def find_cycle(g: dict[str, set[str]]):
    """A list of modules that import each other in a circle, or None (depth-first search)."""
    state, stack = {}, []

    def visit(n):
        state[n] = "open"
        stack.append(n)
        for m in sorted(g.get(n, ())):
            if state.get(m) == "open":
                return stack[stack.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        state[n] = "done"
        return None

    for n in sorted(g):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def _without_package_reexports(g):
    """A package's ``__init__`` that re-exports its submodules is not a circle with them: drop the
    edge submodule -> its own parent package (importing ``tasks.render.frames`` runs
    ``tasks/render/__init__`` first anyway, which is the same dependency seen from the other side)."""
    return {n: {m for m in deps if not n.startswith(m + ".")} for n, deps in g.items()}


def test_no_import_circle():
    assert find_cycle(_without_package_reexports(graph())) is None


def test_cycle_finder_finds_a_planted_circle():
    g = _without_package_reexports(graph())
    g["xcsf.io"] = set(g["xcsf.io"]) | {"tasks.closed_loop"}
    g["tasks.closed_loop"] = set(g["tasks.closed_loop"]) | {"xcsf.io"}
    cycle = find_cycle(g)
    assert cycle is not None and cycle[0] == cycle[-1] and {"xcsf.io", "tasks.closed_loop"} <= set(cycle)


#: The section titles of numpydoc's docstring format.
_DOC_SECTIONS = ("Parameters", "Returns", "Yields", "Receives", "Other Parameters", "Raises", "Warns", "Warnings",
                 "See Also", "Notes", "References", "Examples", "Attributes", "Methods")


def _numpydoc_section_lines(source: str) -> int:
    """The lines of the docstrings' numpydoc sections in ``source``: in each docstring that has one,
    from the blank line before its first section title to the closing quotes."""
    lines, n = source.splitlines(), 0
    for node in ast.walk(ast.parse(source)):
        if not (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body):
            continue
        doc = node.body[0]
        if not (isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant) and isinstance(doc.value.value, str)):
            continue
        for i in range(doc.lineno - 1, doc.end_lineno - 1):
            title = lines[i].strip()
            if title in _DOC_SECTIONS and lines[i + 1].strip() == "-" * len(title):
                n += doc.end_lineno - (i - 1 if not lines[i - 1].strip() else i)
                break
    return n


@pytest.mark.parametrize("name, path", list(_sources()), ids=[n for n, _ in _sources()])
def test_source_files_stay_short(name, path):
    """Code and prose count; a docstring's numpydoc sections (Parameters, Returns, Raises, ...) do not."""
    source = path.read_text()
    n = len(source.splitlines()) - _numpydoc_section_lines(source)
    assert n <= MAX_LINES, f"{path.name}: {n} lines (numpydoc sections aside)"


def test_numpydoc_section_lines_counts_the_sections_only():
    source = ('def f(x):\n    """Summary.\n\n    More.\n\n    Parameters\n    ----------\n    x : int\n'
              '        The x.\n    """\n    return x\n\n\ndef g():\n    """No sections."""\n')
    assert _numpydoc_section_lines(source) == 6   # the blank line, title, dashes, entry, description, quotes


def _calls(path: Path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call):
            yield node


def test_controllers_and_models_are_used_through_their_interfaces():
    """One factory signature builds every controller and a model is used through its type, so the
    testbed and control never look into a signature (``inspect``) or probe an object for a method
    (``callable(getattr(...))``)."""
    bad = []
    for name, path in _sources():
        if not name.startswith(("tasks", "control")):
            continue
        if "inspect" in _imports(name, path):
            bad.append(f"{name}: imports inspect")
        for call in _calls(path):
            if (isinstance(call.func, ast.Name) and call.func.id == "callable" and call.args
                    and isinstance(call.args[0], ast.Call) and getattr(call.args[0].func, "id", "") == "getattr"):
                bad.append(f"{name}:{call.lineno}: callable(getattr(...))")
    assert bad == []


def _is_gymnasium_register(call) -> bool:
    return (isinstance(call.func, ast.Attribute) and call.func.attr == "register"
            and isinstance(call.func.value, ast.Name) and call.func.value.id == "gymnasium")


def test_no_module_registers_into_another_ones_list():
    """The method lists are assembled where they are defined (``control.methods``, ``tasks.methods``):
    no ``register`` call or function anywhere (importing a module changes no other module's state).
    The one exception is Gymnasium's own convention, an environment package registering its ids when
    it is imported (``import tasks.gym``, as ``ale_py`` and ``gymnasium_robotics`` do); no other module
    imports ``tasks.gym`` (the next test)."""
    bad = [f"{name}:{call.lineno}" for name, path in _sources() for call in _calls(path)
           if getattr(call.func, "attr", getattr(call.func, "id", None)) == "register"
           and not (name == "tasks.gym" and _is_gymnasium_register(call))]
    assert bad == []


def test_only_importing_tasks_gym_registers_the_gymnasium_environment():
    users = [name for name, path in _sources() if name != "tasks.gym" and "tasks.gym" in _imports(name, path)]
    assert users == []

"""Across the layers: library code logs instead of printing, the public API has type hints, and
docs/API.md documents it."""
from __future__ import annotations

import ast
import inspect
import textwrap

from tests._helpers import ROOT
from xcsf import XCSF

LIBRARY = [p for d in ("xcsf", "control", "tasks") for p in sorted((ROOT / d).rglob("*.py"))]
CLI_PACKAGE = ROOT / "tasks" / "cli"


def _is_main_guard(node) -> bool:
    return (isinstance(node, ast.If) and isinstance(node.test, ast.Compare)
            and isinstance(node.test.left, ast.Name) and node.test.left.id == "__name__")


def test_library_code_logs_instead_of_printing():
    """No print() in library code: the command-line front ends (and a module's own
    ``if __name__ == "__main__":`` block) print their tables and results on purpose."""
    offenders = []
    for path in LIBRARY:
        if path.is_relative_to(CLI_PACKAGE):
            continue
        tree = ast.parse(path.read_text())
        tree.body = [n for n in tree.body if not _is_main_guard(n)]
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "print":
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert offenders == []


def _public_callables():
    from control import context, inverse
    from tasks import closed_loop, methods, reach_tests, reachability, reaching, results, training
    from tasks.learned import forward, loader
    from xcsf import checkpoint, io

    out = [getattr(XCSF, n) for n in ("__init__", "fit", "partial_fit", "predict", "score", "match_set",
                                       "local_models", "classifiers", "summary", "save", "set_params")]
    out.append(XCSF.load.__func__)
    out += [io.write_model_file, io.read_model_file]
    out += [getattr(checkpoint, n) for n in checkpoint.__all__ if inspect.isfunction(getattr(checkpoint, n))]
    out += [getattr(m, n) for m in (loader, training, reachability, reach_tests) for n in m.__all__
            if inspect.isfunction(getattr(m, n))]
    out += [f for n, f in vars(forward.ArmForwardModel).items()
            if inspect.isfunction(f) and not n.startswith("_")]
    out += [getattr(m, n) for m in (closed_loop, results) for n in m.__all__ if inspect.isfunction(getattr(m, n))]
    out += [getattr(reaching, n) for n in reaching.__all__ if inspect.isfunction(getattr(reaching, n))]
    out += [methods.get_method, methods.needs_model_message, inverse.step_direction, inverse.rescale,
            context.ArmContext.damping_or]
    return out


def test_public_api_has_type_hints():
    missing = []
    for fn in _public_callables():
        sig = inspect.signature(fn)
        for name, p in sig.parameters.items():
            if name in ("self", "cls") or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                continue
            if p.annotation is inspect.Parameter.empty:
                missing.append(f"{fn.__qualname__}({name})")
        if sig.return_annotation is inspect.Signature.empty and fn.__name__ != "__init__":
            missing.append(f"{fn.__qualname__} -> ?")
    assert missing == []


def test_api_page_documents_the_public_api():
    text = (ROOT / "docs" / "API.md").read_text()
    for word in ("XCSF(", "fit(", "partial_fit(", "predict(", "score(", "save(", "load(", "match_set(",
                 "local_models(", "classifiers(", "summary(", "checkpoint", "xcsf-model", "version",
                 "train_arm_model(", "ArmForwardModel", "run_suite(", "ArmContext", "xcsf-arm train",
                 "xcsf-arm reach", "ModelFileError", "CheckpointMismatch"):
        assert word in text, word


# --------------------------------------------------------------------------------------------------
# numpydoc sections: a small parser of the format (numpydoc itself is not a dependency)

#: The section titles of numpydoc's format.
_SECTIONS = ("Parameters", "Returns", "Yields", "Receives", "Other Parameters", "Raises", "Warns", "Warnings",
             "See Also", "Notes", "References", "Examples", "Attributes", "Methods")


def _numpydoc_sections(doc: str) -> tuple[dict[str, list[tuple[list[str], str]]], list[str]]:
    """The sections of a numpydoc docstring (as ``inspect.getdoc`` gives it) and what breaks the format.

    A section is a title line, a line of dashes of the same length, then entries: a head line at the
    left margin (``name : type``, ``a, b : type``, ``*args`` or ``**kwargs`` with or without a type, a
    type alone in Returns, an exception in Raises)
    and its description indented 4 spaces. Returns {title: [(names, type), ...]} and the problems."""
    lines = doc.splitlines()
    sections: dict[str, list[tuple[list[str], str]]] = {}
    problems: list[str] = []
    current = None
    for i, line in enumerate(lines):
        under = lines[i + 1] if i + 1 < len(lines) else ""
        if line.strip() and set(line.strip()) == {"-"} and (i == 0 or lines[i - 1].strip() not in _SECTIONS):
            problems.append(f"a line of dashes under {lines[i - 1].strip()!r}, not a numpydoc section title")
            continue
        if line.strip() in _SECTIONS and under.strip() and set(under.strip()) == {"-"}:
            current = line.strip()
            if line != current or under != "-" * len(current):
                problems.append(f"section {current!r}: its title and underline must be at the margin, of one length")
            if current in sections:
                problems.append(f"section {current!r} twice")
            sections[current] = []
            continue
        if current is None or not line.strip() or set(line.strip()) == {"-"}:
            continue
        if not line.startswith(" "):
            names, sep, kind = line.partition(" : ")
            if current in ("Parameters", "Other Parameters", "Attributes") and not sep and not names.startswith("*"):
                problems.append(f"{current}: {line!r} is not 'name : type'")
            sections[current].append(([n.strip() for n in names.split(",")], kind.strip()))
        elif not line.startswith("    "):
            problems.append(f"{current}: {line!r} is indented less than 4 spaces")
        elif not sections[current]:
            problems.append(f"{current}: a description before any entry: {line.strip()!r}")
    return sections, problems


def _docstring_of(fn) -> str:
    """The docstring that documents ``fn``: a constructor's parameters are its class's (numpydoc's
    convention: ``__init__`` keeps no docstring of its own)."""
    if fn.__name__ == "__init__":
        owner = inspect.getmodule(fn)
        for part in fn.__qualname__.split(".")[:-1]:
            owner = getattr(owner, part)
        return inspect.getdoc(owner) or ""
    return inspect.getdoc(fn) or ""


def _exception_classes() -> dict[str, type]:
    """The exception classes a Raises section may name, by name: the project's and the builtins."""
    import builtins
    import sys

    import sklearn.exceptions

    found = {n: v for n, v in vars(builtins).items() if isinstance(v, type) and issubclass(v, BaseException)}
    for name, module in list(sys.modules.items()):
        if module is not None and (name.split(".")[0] in ("xcsf", "control", "tasks")
                                   or module is sklearn.exceptions):
            found.update({n: v for n, v in vars(module).items()
                          if isinstance(v, type) and issubclass(v, BaseException) and not n.startswith("_")})
    return found


def _raised_here(fn, known: dict[str, type]) -> set[type]:
    """The exception classes ``fn``'s own code raises by name (``raise X(...)``; a re-raise, an error
    a helper makes and ``NotImplementedError`` aside)."""
    func = ast.parse(textwrap.dedent(inspect.getsource(fn))).body[0]
    out = set()
    for node in ast.walk(func):
        if isinstance(node, ast.Raise) and node.exc is not None:
            exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
            name = exc.attr if isinstance(exc, ast.Attribute) else getattr(exc, "id", None)
            cls = fn.__globals__.get(name, known.get(name))
            if isinstance(cls, type) and issubclass(cls, BaseException) and cls is not NotImplementedError:
                out.add(cls)
    return out


def _numpydoc_problems(fn, known: dict[str, type]) -> list[str]:
    sections, problems = _numpydoc_sections(_docstring_of(fn))
    sig = inspect.signature(fn)
    wanted = [("*" if p.kind is p.VAR_POSITIONAL else "**" if p.kind is p.VAR_KEYWORD else "") + name
              for name, p in sig.parameters.items() if name not in ("self", "cls")]
    documented = [n for names, _ in sections.get("Parameters", []) for n in names]
    if wanted and "Parameters" not in sections:
        problems.append("no Parameters section")
    problems += [f"parameter {n} is not documented" for n in wanted if n not in documented]
    problems += [f"documents {n}, which is not a parameter" for n in documented if n not in wanted]
    problems += [f"documents {n} twice" for n in sorted(set(documented)) if documented.count(n) > 1]
    if set(documented) == set(wanted) and len(documented) == len(wanted) and documented != wanted:
        problems.append(f"documents its parameters in another order than the signature's: {documented}")
    returns = "Yields" if inspect.isgeneratorfunction(fn) else "Returns"
    gives = sig.return_annotation not in (inspect.Signature.empty, None, "None")
    if gives and not sections.get(returns):
        problems.append(f"returns {sig.return_annotation}, but no {returns} section")
    if not gives and (sections.get("Returns") or sections.get("Yields")):
        problems.append("a Returns section, but it returns None")
    named = [n for names, _ in sections.get("Raises", []) for n in names]
    problems += [f"Raises names {n}, which is no exception class" for n in named if n not in known]
    classes = tuple(known[n] for n in named if n in known)
    problems += [f"raises {c.__name__}, which Raises does not name (nor a base of it)"
                 for c in sorted(_raised_here(fn, known), key=lambda c: c.__name__) if not issubclass(c, classes)]
    return problems


def test_public_api_has_numpydoc_sections():
    """Every public callable's docstring has numpydoc sections, in the format: Parameters naming
    exactly the signature's parameters in its order (``*args``, ``**kwargs`` so written; a
    constructor's in its class's docstring), Returns (Yields for a generator) unless it returns None, and Raises naming
    the exceptions its own code raises by name (or a base class of each)."""
    callables = _public_callables()   # (imports the modules whose exception classes Raises may name)
    known = _exception_classes()
    seen, problems = set(), []
    for fn in callables:
        if fn in seen:
            continue
        seen.add(fn)
        problems += [f"{fn.__module__}.{fn.__qualname__}: {p}" for p in _numpydoc_problems(fn, known)]
    assert problems == []


def test_the_numpydoc_parser_reads_the_format():
    doc = ("Summary.\n\nParameters\n----------\nx, y : float\n    Two.\n*args : int\n\n"
           "Returns\n-------\nint\n    One.\n\nRaises\n------\nValueError\n    If.\n")
    sections, problems = _numpydoc_sections(doc)
    assert problems == []
    assert sections == {"Parameters": [(["x", "y"], "float"), (["*args"], "int")], "Returns": [(["int"], "")],
                        "Raises": [(["ValueError"], "")]}
    _, problems = _numpydoc_sections("S.\n\nParameters\n---------\nx: float\n  short\n")
    assert len(problems) == 3, problems   # the underline's length, 'x: float', the 2-space description

"""Across the layers: library code logs instead of printing, the public API has type hints, and
docs/API.md documents it."""
from __future__ import annotations

import ast
import inspect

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

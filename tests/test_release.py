"""What research software carries, kept consistent: the version in one place (``xcsf.__version__``,
which the package's metadata takes), the citation file and the changelog name it, and the typed
packages carry their PEP 561 marker."""
import re
from pathlib import Path

import tomllib

import xcsf

ROOT = Path(__file__).resolve().parent.parent


def test_the_version_has_one_home():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in meta["project"] and "version" in meta["project"]["dynamic"]
    assert meta["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "xcsf.__version__"}
    assert re.fullmatch(r"\d+\.\d+\.\d+", xcsf.__version__)


def test_the_citation_and_the_changelog_name_the_version():
    cff = (ROOT / "CITATION.cff").read_text()
    assert re.search(rf"^version: {re.escape(xcsf.__version__)}$", cff, re.M), "CITATION.cff's version"
    assert "Butz" in cff and "Context-Dependent Predictions" in cff  # the paper it implements
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert "## [Unreleased]" in changelog and f"## [{xcsf.__version__}]" in changelog


def test_typed_packages_carry_their_marker():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    data = meta["tool"]["setuptools"]["package-data"]
    for pkg in ("xcsf", "control", "tasks"):
        assert (ROOT / pkg / "py.typed").is_file() and "py.typed" in data[pkg]

"""The package as a user installs it: a wheel in a fresh virtual environment outside the checkout.

The wheel is built from a copy of this checkout's sources (so setuptools' build/ folder lands there,
not in the checkout; no build isolation: the dev environment has setuptools) and
installed with ``--no-deps`` into a new venv that sees the dev environment's third-party packages
through a ``.pth`` line (no network, no second download of MuJoCo and numba); the dev environment's
editable install is not seen there (its finder is only activated by the dev venv's own site-packages).
Then the installed ``xcsf-arm`` runs from a folder with nothing of the checkout in it, as plain
Python (``NUMBA_DISABLE_JIT=1``, the very code the kernels compile from): the installed copy has a
numba cache of its own, and filling it would compile every kernel a second time (a minute and a
half), while the compiled path is the checkout's, which every other test runs.
"""
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(cmd, cwd, timeout=900, **extra_env):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(MUJOCO_GL="disable", **extra_env)
    return subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    work = tmp_path_factory.mktemp("wheel")
    src = work / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".git", ".venv", "build", "results", "*.egg-info",
                                                             "__pycache__", ".pytest_cache", "dist"))
    build = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                  "--disable-pip-version-check", "-q", "-w", work / "dist", src], cwd=work)
    assert build.returncode == 0, build.stderr[-3000:]
    wheels = list((work / "dist").glob("xcsf_arm-*.whl"))
    assert len(wheels) == 1, wheels
    venv = work / "venv"
    made = _run([sys.executable, "-m", "venv", venv], cwd=work)
    assert made.returncode == 0, made.stderr
    py = venv / "bin" / "python"
    purelib = _run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=work).stdout.strip()
    deps = [p for p in site.getsitepackages() if Path(p).is_dir()] or [sysconfig.get_paths()["purelib"]]
    (Path(purelib) / "_dev_dependencies.pth").write_text("\n".join(deps) + "\n")
    inst = _run([py, "-m", "pip", "install", "--no-deps", "--no-index", "--disable-pip-version-check", "-q",
                 wheels[0]], cwd=work)
    assert inst.returncode == 0, inst.stderr[-3000:]
    return {"wheel": wheels[0], "venv": venv, "py": py, "bin": venv / "bin", "purelib": Path(purelib)}


def test_wheel_ships_the_models_and_the_packages(installed):
    names = zipfile.ZipFile(installed["wheel"]).namelist()
    for model in ("planar_arm.xml", "arm_4dof.xml", "arm_7dof.xml", "scene_3d.xml"):
        assert f"tasks/models/{model}" in names, model
    for pkg in ("xcsf", "control", "tasks", "tasks/cli", "tasks/experiments", "tasks/render", "tasks/plots"):
        assert f"{pkg}/__init__.py" in names, pkg
    assert not any(n.startswith(("tests/", "benchmarks/", "models/")) for n in names)
    meta = next(n for n in names if n.endswith(".dist-info/METADATA"))
    text = zipfile.ZipFile(installed["wheel"]).read(meta).decode()
    assert "License-Expression: MIT" in text


def test_installed_package_is_the_wheel_not_the_checkout(installed, tmp_path):
    proc = _run([installed["py"], "-c", "import tasks, xcsf, control, tasks.paper_arm as a; "
                 "print(tasks.__file__); print(a.MODEL_PATH)"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    for line in proc.stdout.split():
        assert Path(line).resolve().is_relative_to(installed["purelib"].resolve()), line


def test_installed_commands_reach_and_train_from_another_folder(installed, tmp_path):
    from tasks.reaching import save_tests, suite_tests

    save_tests(suite_tests(0.3)[::39], tmp_path / "two.json")      # two of the 78 tests
    xcsf_arm = installed["bin"] / "xcsf-arm"
    plain = {"NUMBA_DISABLE_JIT": "1"}
    oracle = _run([xcsf_arm, "reach", "--method", "oracle", "--tests", "two.json", "--out", "r.json"],
                  cwd=tmp_path, **plain)
    assert oracle.returncode == 0, oracle.stderr
    assert "2/2" in oracle.stdout and (tmp_path / "r.json").is_file()
    train = _run([xcsf_arm, "train", "--iterations", "500", "--no-progress", "--out", "m.npz"], cwd=tmp_path,
                 **plain)
    assert train.returncode == 0, train.stderr
    reach = _run([xcsf_arm, "reach", "--model", "m.npz", "--method", "pinv", "--tests", "two.json",
                  "--out", "p.json"], cwd=tmp_path, **plain)
    assert reach.returncode == 0, reach.stderr
    assert "pinv" in reach.stdout and (tmp_path / "p.json").is_file()

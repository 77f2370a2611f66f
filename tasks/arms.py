"""The arms the testbed knows by name: the shipped ones (the MJCF files of ``models/``, installed as
the package data ``tasks.models``) and other projects' arms straight from their installed packages
(dm_control's suite, Gymnasium's MuJoCo assets), each with the choices it is read with where
``tasks.arm_spec``'s defaults do not find its arm."""
from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

__all__ = ["SHIPPED_ARMS", "FOREIGN_ARMS", "model_path", "named_arm", "find_arm", "arm_name_of"]


#: The shipped arms by short name (``planar`` is the paper's): MJCF files of the package data.
SHIPPED_ARMS = {"planar": "planar_arm.xml", "4dof": "arm_4dof.xml", "7dof": "arm_7dof.xml"}


def model_path(name: str) -> Path:
    """Where a shipped MJCF file is: ``models/<name>`` of the checkout, installed as the package
    data ``tasks.models`` (so it is found the same way in a wheel, an editable install or a checkout)."""
    return Path(os.fspath(resources.files("tasks.models").joinpath(name)))


#: Arms of other projects by name, straight from their installed packages: (package, file inside it,
#: the choices the testbed reads them with where its defaults do not find the arm).
FOREIGN_ARMS = {
    "dm_control:reacher": ("dm_control", "suite/reacher.xml", {}),
    "dm_control:manipulator": ("dm_control", "suite/manipulator.xml", {"hand": "pinch"}),
    "gymnasium:reacher": ("gymnasium", "envs/mujoco/assets/reacher.xml", {}),
    "gymnasium:pusher": ("gymnasium", "envs/mujoco/assets/pusher_v5.xml", {}),
}


def named_arm(text: str | os.PathLike) -> tuple[Path, dict]:
    """(the MJCF file, the default choices) an ``--arm`` argument names: a path; a shipped arm by its
    file name (``arm_7dof.xml``), its stem (``arm_7dof``) or its short name (``7dof``); or an arm of
    another project (``FOREIGN_ARMS``: ``dm_control:reacher``, ``gymnasium:pusher``, ...).
    ``ArmFileError`` listing what there is otherwise."""
    from tasks.arm_spec import ArmFileError  # here: the commands read FOREIGN_ARMS before MuJoCo is imported

    path = Path(text)
    if path.is_file():
        return path, {}
    text = os.fspath(text)
    if text in FOREIGN_ARMS:
        package, inside, choices = FOREIGN_ARMS[text]
        try:
            found = Path(os.fspath(resources.files(package).joinpath(inside)))
        except ModuleNotFoundError:
            extra = " (pip install 'xcsf-arm[gym]')" if package == "gymnasium" else ""
            raise ArmFileError(f"arm {text!r}: the package {package} is not installed{extra}") from None
        if not found.is_file():
            raise ArmFileError(f"arm {text!r}: {inside} is not in the installed {package}")
        return found, dict(choices)
    name = SHIPPED_ARMS.get(text, text)
    name = name if name.endswith(".xml") else name + ".xml"
    shipped = model_path(name)
    if "/" in text or not shipped.is_file():
        known = ", ".join([f"{short} ({file})" for short, file in SHIPPED_ARMS.items()] + list(FOREIGN_ARMS))
        raise ArmFileError(f"arm {text!r}: no such file, and not a shipped or known arm ({known})")
    return shipped, {}


def find_arm(text: str | os.PathLike) -> Path:
    """The MJCF file an ``--arm`` argument names (``named_arm``)."""
    return named_arm(text)[0]


def arm_name_of(path: str | os.PathLike) -> str:
    """How a record names an arm's file: a shipped arm by its file name, another project's by its
    ``FOREIGN_ARMS`` name, any other by its absolute path."""
    from tasks.arm_spec import ArmFileError

    path = Path(path).resolve()
    if model_path(path.name).is_file() and model_path(path.name).resolve() == path:
        return path.name
    for name in FOREIGN_ARMS:
        try:
            if named_arm(name)[0].resolve() == path:
                return name
        except ArmFileError:
            continue
    return str(path)

"""An arm is an MJCF file: what the testbed reads from it, and the convention it checks.

The convention (README, "Bring your own arm"): a kinematic chain of hinge joints (each one on the
body of the one before it or on a body further out), every hinge ``limited`` with a ``range``
(degrees or radians, as the file's ``compiler angle`` says: MuJoCo converts), and a site named
``hand`` on the last joint's body or further out. Free, ball and slide joints, unlimited hinges,
branches and a missing ``hand`` site are refused with one line that says what is wrong
(``ArmFileError``).

From the file (never from code): the joint names and ranges, each joint's axis and anchor at the
zero posture, the limb lengths (anchor to anchor, the last one to the hand) and the hand space: the
plane (goals ``[x, y]``, ``hand_dims == 2``) when every joint axis is parallel to z, otherwise 3-D
(``hand_dims == 3``).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np

__all__ = ["ArmFileError", "ArmSpec", "HAND_SITE", "PAPER_REACH", "SHIPPED_ARMS", "model_path", "find_arm"]

HAND_SITE = "hand"
#: The paper's arm stretched (1.4 + 1.4 + 0.8): the length the defaults of other arms scale from.
PAPER_REACH = 3.6
#: The name of the optional custom numeric that sets the controllers' damping for this arm.
CONTROLLER_DAMPING = "controller_damping"
#: Axes within this angle (radians) of z count as parallel to it.
_PARALLEL_TOL = 1e-9

_JOINT_KINDS = {int(mujoco.mjtJoint.mjJNT_FREE): "free", int(mujoco.mjtJoint.mjJNT_BALL): "ball",
                int(mujoco.mjtJoint.mjJNT_SLIDE): "slide", int(mujoco.mjtJoint.mjJNT_HINGE): "hinge"}


class ArmFileError(ValueError):
    """An MJCF file that cannot be read or breaks the arm convention (the message names the file)."""


#: The shipped arms by short name (``planar`` is the paper's): MJCF files of the package data.
SHIPPED_ARMS = {"planar": "planar_arm.xml", "4dof": "arm_4dof.xml", "7dof": "arm_7dof.xml"}


def model_path(name: str) -> Path:
    """Where a shipped MJCF file is: ``models/<name>`` of the checkout, installed as the package
    data ``tasks.models`` (so it is found the same way in a wheel, an editable install or a checkout)."""
    return Path(os.fspath(resources.files("tasks.models").joinpath(name)))


def find_arm(text: str | os.PathLike) -> Path:
    """The MJCF file an ``--arm`` argument names: a path, or a shipped arm by its file name
    (``arm_7dof.xml``), its stem (``arm_7dof``) or its short name (``7dof``); ``ArmFileError``
    listing the shipped arms otherwise."""
    path = Path(text)
    if path.is_file():
        return path
    text = os.fspath(text)
    name = SHIPPED_ARMS.get(text, text)
    name = name if name.endswith(".xml") else name + ".xml"
    shipped = model_path(name)
    if "/" in text or not shipped.is_file():
        known = ", ".join(f"{short} ({file})" for short, file in SHIPPED_ARMS.items())
        raise ArmFileError(f"arm {text!r}: no such file, and not a shipped arm ({known})")
    return shipped


@dataclass(frozen=True, eq=False)
class ArmSpec:
    """What the testbed knows of an arm, all of it read from its MJCF file."""

    path: Path
    joint_names: tuple[str, ...]
    #: (n, 2) low and high end of each joint's range, degrees.
    ranges_deg: np.ndarray
    #: (n, 3) joint axes and anchors in world coordinates at the zero posture.
    axes: np.ndarray
    anchors: np.ndarray
    #: (n,) distance in the hand space from each joint's anchor to the next one's, the last one's to
    #: the hand, at the zero posture (0 between joints on one body).
    limb_lengths: np.ndarray
    #: 2: the arm moves in the xy plane (goals [x, y]); 3: in space (goals [x, y, z]).
    hand_dims: int
    #: The pseudo-inverse damping (hand units per radian) the file asks for, ``<custom><numeric
    #: name="controller_damping" data="..."/></custom>``; None: the controllers' own defaults.
    controller_damping: float | None = None

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def reach(self) -> float:
        """The hand's largest distance from the first joint's anchor: the sum of the limb lengths."""
        return float(self.limb_lengths.sum())

    def scaled(self, paper_length: float) -> float:
        """A length of the paper's arm (a success radius, an error threshold) scaled to this arm by
        ``reach / PAPER_REACH``, to two significant digits, so that the paper's arm keeps its numbers
        exactly (0.05 stays 0.05) and a human-sized arm in metres gets the same proportions."""
        return float(f"{paper_length * self.reach / PAPER_REACH:.2g}")

    def describe(self) -> str:
        """One line for messages: file name, joints, hand space."""
        return (f"{self.path.name} ({self.n_joints} joints: {', '.join(self.joint_names)}; "
                f"{'planar' if self.hand_dims == 2 else '3-D'} hand)")

    @classmethod
    def from_mjcf(cls, path: str | os.PathLike) -> "ArmSpec":
        path = Path(path)
        if not path.is_file():
            raise ArmFileError(f"arm model not found: {path}" + (" (a folder)" if path.is_dir() else ""))
        try:
            model = mujoco.MjModel.from_xml_path(str(path))
        except Exception as e:  # noqa: BLE001 - MuJoCo's parse and compile errors
            raise ArmFileError(f"cannot load the arm model {path}: {' '.join(str(e).split())}") from None
        return cls.from_model(model, path)

    @classmethod
    def from_model(cls, model: mujoco.MjModel, path: str | os.PathLike = "<model>") -> "ArmSpec":
        """The spec of a compiled model (``path`` only names it in messages)."""
        path = Path(path)

        def refuse(problem):
            raise ArmFileError(f"{path}: not an arm of the testbed's convention: {problem}")

        if model.njnt == 0:
            refuse("it has no joints (the convention: a chain of limited hinge joints)")
        names = []
        for j in range(model.njnt):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"#{j}"
            kind = _JOINT_KINDS.get(int(model.jnt_type[j]), "unknown")
            if kind != "hinge":
                refuse(f"joint {name!r} is a {kind} joint; only hinge joints are allowed")
            lo, hi = model.jnt_range[j]
            if not model.jnt_limited[j] or not hi > lo:
                refuse(f"hinge {name!r} has no range; every hinge must be limited with a range")
            names.append(name)
        bodies = model.jnt_bodyid
        for j in range(1, model.njnt):
            if not _is_within(model, int(bodies[j]), int(bodies[j - 1])):
                refuse(f"joint {names[j]!r} is not on the body of {names[j - 1]!r} or further out: the "
                       f"joints must form one chain")
        hand = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, HAND_SITE)
        if hand < 0:
            refuse(f"it has no site named {HAND_SITE!r} (the point the tasks steer)")
        if not _is_within(model, int(model.site_bodyid[hand]), int(bodies[-1])):
            refuse(f"the {HAND_SITE!r} site is not on the last joint's body or further out")
        data = mujoco.MjData(model)
        data.qpos[:] = 0.0
        mujoco.mj_kinematics(model, data)
        axes = data.xaxis.copy()
        anchors = data.xanchor.copy()
        planar = bool(np.all(np.abs(axes[:, :2]) <= _PARALLEL_TOL))
        points = np.vstack([anchors, data.site_xpos[hand]])[:, :2 if planar else 3]  # in the hand space
        limbs = np.linalg.norm(np.diff(points, axis=0), axis=1)
        ranges = np.degrees(model.jnt_range.copy())
        for a in (ranges, axes, anchors, limbs):
            a.setflags(write=False)
        damping = None
        k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, CONTROLLER_DAMPING)
        if k >= 0:
            value = model.numeric_data[model.numeric_adr[k]]
            if model.numeric_size[k] != 1 or not (np.isfinite(value) and value >= 0):
                refuse(f"the custom numeric {CONTROLLER_DAMPING!r} must be one number >= 0")
            damping = float(value)
        return cls(path, tuple(names), ranges, axes, anchors, limbs, 2 if planar else 3, damping)


def _is_within(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    """Whether ``body`` is ``ancestor`` or lies in its subtree."""
    while True:
        if body == ancestor:
            return True
        if body == 0:
            return False
        body = int(model.body_parentid[body])

"""An arm is an MJCF file, as its authors wrote it: what the testbed reads from it (the arm's joints,
their ranges, the hand point, the plane it moves in) and what the user chose of it.

What is the arm (``ArmSpec.from_mjcf(path, hand=..., joints=..., joint_ranges=...)``):

- **The hand** (the point the tasks steer) is a site or a body of the file (a body: its frame
  origin), named by ``hand``; a site is taken before a body of the same name. Without a name: a
  site named ``hand``; else the end of the arm's chain (below), where the one site on its last body
  or on the jointless bodies below it is the hand, or, with no site there, the one jointless leaf
  body below it (dm_control's reacher: its ``finger``); several candidates, or none, are refused
  with the names to choose from.
- **The chain**: from the world's child with the longest chain of hinge joints (a path of hinges only:
  objects on slide or free joints, targets, never start one; two as long are refused), body after
  body as long as exactly one child leads on to more hinges; it ends where it branches (fingers)
  or where no hinge follows. With a hand named, the chain is the path from the world to the hand's
  body.
- **The joints**: ``joints`` (names), or every hinge on the bodies from the world down to the hand,
  root first, but for a hinge whose axis runs through the hand (it cannot move it). A slide or ball joint on that path
  is refused by name unless ``joints`` leaves it
  out (then it is held). Every other degree of freedom of the file (fingers, objects, targets) is
  not part of the arm: it stays at its reference position (``qpos0``) in the kinematic plant and is
  left to the physics in the dynamic one, and never enters a model's input.
- **Ranges**: each hinge's own; an unlimited hinge gets [-180, 180] degrees (a one-line notice), and
  ``joint_ranges`` ({name: (low, high)}, degrees) overrides any joint's.
- **The hand space**: planar when every joint's axis is parallel (any direction): goals are then 2-D
  coordinates in the plane, the other two world coordinates in order for an axis along a world axis
  (``[x, y]`` for hinges about z, ``[x, z]`` about y, ``[y, z]`` about x), or the plane's basis
  ``plane_basis`` (two orthonormal rows, stated by ``describe``) for an oblique axis. Otherwise 3-D
  ``[x, y, z]``.

Every problem of a file is found before any is reported: ``ArmFileError`` lists them all. The
joint count is limited (``MAX_ARM_JOINTS``), checked before anything is built for the arm. What the
file lacks for the tasks (a goal marker, a camera, a light) the testbed adds at load time
(``tasks.loaded_arm``), never in the file; the arms known by name are ``tasks.arms``.
"""
from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import mujoco
import numpy as np

__all__ = ["ArmFileError", "ArmSpec", "HandPoint", "HAND_SITE", "PAPER_REACH", "MAX_ARM_JOINTS", "UNLIMITED_RANGE_DEG",
           "parse_joint_range"]

HAND_SITE = "hand"
#: The paper's arm stretched (1.4 + 1.4 + 0.8): the length the defaults of other arms scale from.
PAPER_REACH = 3.6
#: The name of the optional custom numeric that sets the controllers' damping for this arm.
CONTROLLER_DAMPING = "controller_damping"
#: Axes within this angle (radians) of each other count as parallel.
_PARALLEL_TOL = 1e-9
#: An arm has at most this many joints: beyond it a learned model's inputs outgrow what XCSF is
#: measured on, and no arm of the field has more (the 7-DOF arm is the largest shipped).
MAX_ARM_JOINTS = 32
#: The range of a hinge its file leaves unlimited, degrees.
UNLIMITED_RANGE_DEG = (-180.0, 180.0)

_JOINT_KINDS = {int(mujoco.mjtJoint.mjJNT_FREE): "free", int(mujoco.mjtJoint.mjJNT_BALL): "ball",
                int(mujoco.mjtJoint.mjJNT_SLIDE): "slide", int(mujoco.mjtJoint.mjJNT_HINGE): "hinge"}
_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)


class ArmFileError(ValueError):
    """An MJCF file that cannot be read, or whose arm cannot be: the message names the file and every problem."""


def parse_joint_range(text: str) -> tuple[str, tuple[float, float]]:
    """``NAME=LO:HI`` (degrees) -> (name, (lo, hi)); ValueError naming what is wrong."""
    name, sep, rest = text.partition("=")
    lo, sep2, hi = rest.partition(":")
    try:
        low, high = float(lo), float(hi)
    except ValueError:
        low = high = math.nan
    if not (sep and sep2 and name and math.isfinite(low) and math.isfinite(high) and low < high):
        raise ValueError(f"a joint range is NAME=LOW:HIGH in degrees with LOW < HIGH, got {text!r}")
    return name, (low, high)


@dataclass(frozen=True)
class HandPoint:
    """The point the tasks steer: a site or a body (its frame origin) of the model, by name."""

    kind: str  # 'site' or 'body'
    name: str

    def __str__(self) -> str:
        return f"{self.kind} {self.name!r}"


@dataclass(frozen=True, eq=False)
class ArmSpec:
    """What the testbed knows of an arm: read from its MJCF file, with the user's choices (module
    docstring). Built by ``from_mjcf`` (or ``from_model``), never by hand."""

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
    #: 2: the arm moves in a plane (goals its 2 coordinates); 3: in space (goals [x, y, z]).
    hand_dims: int
    #: The pseudo-inverse damping (hand units per radian) the file asks for, ``<custom><numeric
    #: name="controller_damping" data="..."/></custom>``; None: the controllers' own defaults.
    controller_damping: float | None = None
    hand: HandPoint = HandPoint("site", HAND_SITE)
    #: The world coordinates a planar arm's goals are, (0, 1) for hinges about z; None for an arm in
    #: space or in an oblique plane.
    plane_axes: tuple[int, ...] | None = (0, 1)
    #: (2, 3) orthonormal rows spanning a planar arm's plane (goal = rows @ world point); None in space.
    plane_basis: np.ndarray | None = None
    #: The SHA-256 of the file's bytes (what a model file records, to refuse an edited arm).
    digest: str = ""
    #: Joints the file leaves unlimited (they got ``UNLIMITED_RANGE_DEG`` unless ``joint_ranges`` says).
    unlimited: tuple[str, ...] = ()
    #: The user's choices as given (None: the defaults), so that a model file can name them again.
    chosen_hand: str | None = None
    chosen_joints: tuple[str, ...] | None = None
    joint_ranges: tuple = ()
    #: The file's other joints, not part of the arm (held at their reference positions).
    held_joints: tuple[str, ...] = ()
    #: Per arm joint, the file's actuator on it: ('position' | 'motor' | 'other', name, index in the
    #: file's actuators), or None; an actuator without a name is called ``actuator<index>``.
    actuators: tuple = field(default=())

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def reach(self) -> float:
        """The hand's largest distance from the first joint's anchor: the sum of the limb lengths."""
        return float(self.limb_lengths.sum())

    @property
    def key(self) -> tuple:
        """What identifies the arm (the file, its contents and the choices): for caches and comparisons."""
        return (str(self.path.resolve()), self.digest, self.hand, self.joint_names,
                tuple(map(tuple, np.round(self.ranges_deg, 9).tolist())))

    def scaled(self, paper_length: float) -> float:
        """A length of the paper's arm (a success radius, an error threshold) scaled to this arm by
        ``reach / PAPER_REACH``, to two significant digits, so that the paper's arm keeps its numbers
        exactly (0.05 stays 0.05) and a human-sized arm in metres gets the same proportions."""
        return float(f"{paper_length * self.reach / PAPER_REACH:.2g}")

    def goal_names(self) -> str:
        """How goals are written: ``[x, y]``, ``[x, z]``, ``[u, v]`` (an oblique plane) or ``[x, y, z]``."""
        if self.hand_dims == 3:
            return "[x, y, z]"
        if self.plane_axes is None:
            return "[u, v]"
        return "[" + ", ".join("xyz"[a] for a in self.plane_axes) + "]"

    def describe(self) -> str:
        """One line for messages: file name, joints, hand space."""
        space = f"planar hand {self.goal_names()}" if self.hand_dims == 2 else "3-D hand"
        hand = "" if self.hand == HandPoint("site", HAND_SITE) else f"; hand: {self.hand}"
        return f"{self.path.name} ({self.n_joints} joints: {', '.join(self.joint_names)}; {space}{hand})"

    def project(self, points: np.ndarray) -> np.ndarray:
        """World points (..., 3) in the hand space (..., d)."""
        return _project(points, self.plane_axes, self.plane_basis)

    # ----------------------------------------------------------------------------------- reading
    @classmethod
    def from_mjcf(cls, path: str | os.PathLike, hand: str | None = None, joints: Sequence[str] | None = None,
                  joint_ranges: Mapping[str, tuple[float, float]] | None = None) -> "ArmSpec":
        """The arm of the MJCF file ``path`` with the user's choices (module docstring).

        Raises
        ------
        ArmFileError
            The file is missing or MuJoCo cannot load it, or its arm cannot be read (every problem
            named at once).
        """
        path = Path(path)
        if not path.is_file():
            raise ArmFileError(f"arm model not found: {path}" + (" (a folder)" if path.is_dir() else ""))
        try:
            digest = hashlib.sha256(path.read_bytes()).hexdigest()
            model = mujoco.MjModel.from_xml_path(str(path))
        except Exception as e:  # noqa: BLE001 - MuJoCo's parse and compile errors, unreadable files
            raise ArmFileError(f"cannot load the arm model {path}: {' '.join(str(e).split())}") from None
        return cls.from_model(model, path, hand, joints, joint_ranges, digest)

    @classmethod
    def from_model(cls, model: mujoco.MjModel, path: str | os.PathLike = "<model>", hand: str | None = None,
                   joints: Sequence[str] | None = None, joint_ranges: Mapping[str, tuple[float, float]] | None = None,
                   digest: str = "") -> "ArmSpec":
        """The arm of a compiled model (``path`` names it in messages); ``from_mjcf``'s choices."""
        path = Path(path)
        problems: list[str] = []
        ranges_given = dict(joint_ranges or {})
        tree = _Tree(model)
        point = tree.hand_point(hand, problems)
        chain_joints = tree.path_joints(point) if point is not None else []
        on_axis = tree.joints_through(point, chain_joints) if point is not None else []
        if joints is None:  # a hinge whose axis runs through the hand cannot move it: not part of the arm
            chain_joints = [j for j in chain_joints if j not in on_axis]
        else:
            problems += [f"joint {tree.joint_name[j]!r} cannot move the hand ({point} lies on its axis)"
                         for j in on_axis if tree.joint_name[j] in joints]
        names = _joint_selection(tree, chain_joints, joints, problems)
        for name in ranges_given:
            if name not in names:
                problems.append(f"--joint-range names {name!r}, which is not a joint of the arm "
                                f"({', '.join(names) or 'none'})")
        if len(names) > MAX_ARM_JOINTS:
            problems.append(f"the arm has {len(names)} joints; the testbed takes at most {MAX_ARM_JOINTS}")
        if point is not None and not names and not problems:
            problems.append(f"no hinge joint moves the hand ({point})")
        if problems:
            raise ArmFileError(f"{path}: cannot read the arm: " + "; ".join(problems))
        ids = [tree.joint_id[n] for n in names]
        ranges, unlimited = [], []
        for j, name in zip(ids, names):
            if name in ranges_given:
                ranges.append(ranges_given[name])
            elif model.jnt_limited[j] and model.jnt_range[j, 1] > model.jnt_range[j, 0]:
                ranges.append(np.degrees(model.jnt_range[j]))
            else:
                ranges.append(UNLIMITED_RANGE_DEG)
                unlimited.append(name)
        data = mujoco.MjData(model)
        data.qpos[:] = model.qpos0
        data.qpos[model.jnt_qposadr[ids]] = 0.0
        mujoco.mj_kinematics(model, data)
        axes = data.xaxis[ids].copy()
        anchors = data.xanchor[ids].copy()
        plane_axes, basis, dims = _plane(axes)
        hand_xyz = data.site_xpos[tree.site_id[point.name]] if point.kind == "site" else data.xpos[
            tree.body_id[point.name]]
        limbs = np.linalg.norm(np.diff(_project(np.vstack([anchors, hand_xyz]), plane_axes, basis), axis=0), axis=1)
        ranges = np.array(ranges, dtype=float)
        for a in (ranges, axes, anchors, limbs) + (() if basis is None else (basis,)):
            a.setflags(write=False)
        held = tuple(tree.joint_name[j] for j in range(model.njnt) if tree.joint_name[j] not in names)
        return cls(path, tuple(names), ranges, axes, anchors, limbs, dims, _damping(model, path), point, plane_axes,
                   basis, digest, tuple(unlimited), hand, None if joints is None else tuple(joints),
                   tuple(sorted((k, tuple(map(float, v))) for k, v in ranges_given.items())), held,
                   tuple(_actuator_of(model, j) for j in ids))


# --------------------------------------------------------------------------------------------------
# the model's tree


class _Tree:
    """The body tree of a model with its joints and sites by name (what the reading walks)."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        name = lambda kind, i, stem: mujoco.mj_id2name(model, kind, i) or f"{stem}{i}"  # noqa: E731
        self.joint_name = [name(mujoco.mjtObj.mjOBJ_JOINT, j, "joint") for j in range(model.njnt)]
        self.body_name = [name(mujoco.mjtObj.mjOBJ_BODY, b, "body") for b in range(model.nbody)]
        self.site_name = [name(mujoco.mjtObj.mjOBJ_SITE, s, "site") for s in range(model.nsite)]
        self.joint_id = {n: j for j, n in enumerate(self.joint_name)}
        self.body_id = {n: b for b, n in enumerate(self.body_name)}
        self.site_id = {n: s for s, n in enumerate(self.site_name)}
        self.children = [[] for _ in range(model.nbody)]
        for b in range(1, model.nbody):
            self.children[int(model.body_parentid[b])].append(b)
        self.joints_of = [[] for _ in range(model.nbody)]
        for j in range(model.njnt):
            self.joints_of[int(model.jnt_bodyid[j])].append(j)
        self.sites_of = [[] for _ in range(model.nbody)]
        for s in range(model.nsite):
            self.sites_of[int(model.site_bodyid[s])].append(s)

    def kind(self, j: int) -> str:
        return _JOINT_KINDS.get(int(self.model.jnt_type[j]), "unknown")

    def hinges_below(self, b: int) -> bool:
        """Whether a hinge joint lies in the subtree of ``b`` along a path of hinge joints only."""
        if any(self.kind(j) != "hinge" for j in self.joints_of[b]):
            return False
        return bool(self.joints_of[b]) or any(self.hinges_below(c) for c in self.children[b])

    def jointless_below(self, b: int) -> list[int]:
        """The bodies below ``b`` reached without a joint (``b`` excluded)."""
        out = []
        for c in self.children[b]:
            if not self.joints_of[c]:
                out += [c] + self.jointless_below(c)
        return out

    def hinge_depth(self, b: int) -> int:
        """The most hinge joints on a path of hinge joints only from ``b`` (its own included) down."""
        if any(self.kind(j) != "hinge" for j in self.joints_of[b]):
            return 0
        return len(self.joints_of[b]) + max((self.hinge_depth(c) for c in self.children[b]), default=0)

    def chain_end(self) -> int:
        """The last body of the arm's chain (module docstring), 0 (the world) if there is none: the
        world's child with the longest chain of hinges (several as long: none), then on while one
        child alone leads on to more hinges."""
        depths = [(self.hinge_depth(c), c) for c in self.children[0]]
        best = max((d for d, _ in depths), default=0)
        top = [c for d, c in depths if d == best]
        if best == 0 or len(top) != 1:
            return 0
        b = top[0]
        while True:
            on = [c for c in self.children[b] if self.hinges_below(c)]
            if len(on) != 1:
                return b
            b = on[0]

    def hand_point(self, hand: str | None, problems: list[str]) -> HandPoint | None:
        if hand is not None:
            if hand in self.site_id:
                return HandPoint("site", hand)
            if hand in self.body_id and self.body_id[hand] != 0:
                return HandPoint("body", hand)
            problems.append(f"--hand {hand!r} is neither a site nor a body of the file (sites: "
                            f"{_listed(self.site_name)}; bodies: {_listed(self.body_name[1:])})")
            return None
        if HAND_SITE in self.site_id:
            return HandPoint("site", HAND_SITE)
        end = self.chain_end()
        if end == 0:
            problems.append("no one chain of hinge joints starts at the world body (an arm's joints are hinges; "
                            "with several as long, give the hand with --hand)")
            return None
        below = [end] + self.jointless_below(end)
        sites = [s for b in below for s in self.sites_of[b]]
        if len(sites) == 1:
            return HandPoint("site", self.site_name[sites[0]])
        if len(sites) > 1:
            problems.append(f"no site named {HAND_SITE!r}, and the end of the arm's chain (body "
                            f"{self.body_name[end]!r}) has several sites: give the hand with --hand, one of "
                            f"{_listed([self.site_name[s] for s in sites])}")
            return None
        leaves = [b for b in below[1:] if not self.children[b]]
        if len(leaves) == 1:
            return HandPoint("body", self.body_name[leaves[0]])
        problems.append(f"no site named {HAND_SITE!r}, and the end of the arm's chain (body {self.body_name[end]!r}) "
                        "has no site and no one jointless body below it to take as the hand: give the hand with "
                        f"--hand (a site or a body; bodies there: {_listed([self.body_name[b] for b in below])})")
        return None

    def joints_through(self, point: HandPoint, joints: list[int]) -> list[int]:
        """The hinges of the path's last jointed body (no joint between them and the hand, so their
        geometry to the hand never changes) whose axis runs through the hand point."""
        if not joints:
            return []
        m, d = self.model, mujoco.MjData(self.model)
        d.qpos[:] = m.qpos0
        mujoco.mj_kinematics(m, d)
        hand = d.site_xpos[self.site_id[point.name]] if point.kind == "site" else d.xpos[self.body_id[point.name]]
        last = int(m.jnt_bodyid[joints[-1]])
        out = []
        for j in (j for j in joints if int(m.jnt_bodyid[j]) == last):
            if self.kind(j) == "hinge":
                offset = hand - d.xanchor[j]
                if np.linalg.norm(np.cross(d.xaxis[j], offset)) <= 1e-9 * max(1.0, np.linalg.norm(offset)):
                    out.append(j)
        return out

    def path_joints(self, point: HandPoint) -> list[int]:
        """The joints on the bodies from the world down to the hand's body, root first."""
        b = self.body_id[point.name] if point.kind == "body" else int(self.model.site_bodyid[self.site_id[point.name]])
        path = []
        while b != 0:
            path.append(b)
            b = int(self.model.body_parentid[b])
        return [j for b in reversed(path) for j in self.joints_of[b]]


def _joint_selection(tree: _Tree, chain: list[int], chosen: Sequence[str] | None, problems: list[str]) -> list[str]:
    """The arm's joint names, root first: ``chosen`` (checked) or the chain's hinges."""
    if chosen is None:
        bad = [j for j in chain if tree.kind(j) != "hinge"]
        for j in bad:
            problems.append(f"joint {tree.joint_name[j]!r} on the chain to the hand is a {tree.kind(j)} joint; an "
                            "arm's joints are hinges (leave it out with --joints to hold it still)")
        return [tree.joint_name[j] for j in chain if tree.kind(j) == "hinge"]
    on_chain = {tree.joint_name[j]: j for j in chain}
    out = []
    for name in chosen:
        if name not in tree.joint_id:
            problems.append(f"--joints names {name!r}, which is not a joint of the file (joints: "
                            f"{_listed(tree.joint_name)})")
        elif name not in on_chain:
            problems.append(f"--joints names {name!r}, which is not on the chain from the world to the hand "
                            f"(the chain: {_listed(list(on_chain))})")
        elif tree.kind(on_chain[name]) != "hinge":
            problems.append(f"joint {name!r} is a {tree.kind(on_chain[name])} joint; an arm's joints are hinges")
        elif name in out:
            problems.append(f"--joints names {name!r} twice")
        else:
            out.append(name)
    return sorted(out, key=lambda n: chain.index(on_chain[n]))


def _plane(axes: np.ndarray) -> tuple[tuple[int, ...] | None, np.ndarray | None, int]:
    """(world coordinates of the plane, the plane's basis, hand dims) of joints with these axes."""
    n = axes[0] / np.linalg.norm(axes[0])
    if not all(np.linalg.norm(np.cross(n, a / np.linalg.norm(a))) <= _PARALLEL_TOL for a in axes):
        return None, None, 3
    along = int(np.argmax(np.abs(n)))
    if np.all(np.abs(np.delete(n, along)) <= _PARALLEL_TOL):  # along a world axis: the other two, in order
        coords = tuple(c for c in range(3) if c != along)
        basis = np.eye(3)[list(coords)]
        return coords, basis, 2
    e = np.eye(3)[int(np.argmin(np.abs(n)))]  # the world axis least along the normal
    u = e - (e @ n) * n
    u /= np.linalg.norm(u)
    return None, np.stack([u, np.cross(n, u)]), 2


def _project(points, plane_axes, basis) -> np.ndarray:
    """World points (..., 3) in a hand space, a new array (never a view of ``points``): the plane's
    world coordinates, its basis, or all three."""
    p = np.asarray(points, dtype=float)
    if plane_axes is not None:
        return p[..., list(plane_axes)]
    if basis is not None:
        return p @ basis.T
    return p.copy()


def _damping(model: mujoco.MjModel, path: Path) -> float | None:
    k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, CONTROLLER_DAMPING)
    if k < 0:
        return None
    value = model.numeric_data[model.numeric_adr[k]]
    if model.numeric_size[k] != 1 or not (np.isfinite(value) and value >= 0):
        raise ArmFileError(f"{path}: cannot read the arm: the custom numeric {CONTROLLER_DAMPING!r} must be one "
                           "number >= 0")
    return float(value)


def _actuator_of(model: mujoco.MjModel, joint: int) -> tuple | None:
    """('position' | 'motor' | 'other', name, index) of the file's actuator on ``joint`` (the first), or None."""
    for a in range(model.nu):
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and int(model.actuator_trnid[a, 0]) == joint:
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or f"actuator{a}"
            gain, bias = model.actuator_gaintype[a], model.actuator_biastype[a]
            fixed = gain == mujoco.mjtGain.mjGAIN_FIXED
            if fixed and bias == mujoco.mjtBias.mjBIAS_AFFINE and model.actuator_biasprm[a, 1] < 0:
                return ("position", name, a)
            if fixed and bias == mujoco.mjtBias.mjBIAS_NONE and model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE:
                return ("motor", name, a)
            return ("other", name, a)
    return None


def _listed(names: Sequence[str], most: int = 12) -> str:
    names = list(names)
    if not names:
        return "none"
    shown = ", ".join(names[:most])
    return shown + (f", ... ({len(names)} in all)" if len(names) > most else "")

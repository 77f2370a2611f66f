"""A changed body: an arm's MJCF file rewritten with a limb longer or shorter, a tool in the hand,
or a joint's range narrowed (issue 14, item 2: the arm changes during use).

A change is written as text, the way the command line takes it (``parse_change``):

- ``limb:LIMB:+20%`` / ``limb:LIMB:-20%`` / ``limb:LIMB:x1.2``: the limb from joint LIMB outward
  (LIMB: a joint name, or its 1-based position: ``limb:2`` is the paper's forearm, elbow to wrist;
  the last joint's limb ends at the hand) scaled by the factor: every offset along the chain from
  that joint's anchor to the next joint (or the hand site) is scaled, and so is the limb's drawing;
- ``tool:LENGTH``: a rigid tool of LENGTH (the arm's units: arm units for the paper's arm, metres
  for the 3-D arms) held in the hand, pointing on along the hand limb (from the last joint's anchor
  to the hand, in the hand space at the zero posture): the ``hand`` site moves to the tool's tip;
- ``range:JOINT:FACTOR``: the joint's range narrowed about its centre to FACTOR (0 < FACTOR <= 1)
  of its width (``range:elbow:0.5``: 0..150 becomes 37.5..112.5 degrees), the joint's servo's
  control range with it.

``write_changed_arm(arm_path, changes, out_path)`` applies changes in order to a copy of the file
(an XML edit: the rest of the file and its defaults stay as they are, its comments are dropped, a
first line names the change; numbers are written with full precision; included and asset files are
referred to by absolute path) and checks the
result is an arm of the testbed's convention with the same joints (``ArmSpec.from_mjcf``). Joint
names stay; a bad change is refused with a ValueError that says what is wrong.
"""
from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import mujoco
import numpy as np

from tasks.arm_spec import HAND_SITE, ArmSpec

__all__ = ["CHANGE_KINDS", "BodyChange", "parse_change", "write_changed_arm"]

CHANGE_KINDS = ("limb", "tool", "range")
_USAGE = "limb:LIMB:+20% (or -20%, x1.2), tool:LENGTH, or range:JOINT:FACTOR"
#: Scale factors a limb may take (a limb shrunk to nothing, or grown 10-fold, is no longer that arm).
LIMB_FACTOR_BOUNDS = (0.1, 10.0)


@dataclass(frozen=True)
class BodyChange:
    """One change of the body: ``kind`` in ``CHANGE_KINDS``; ``target`` the limb or joint (a name or
    a 1-based position as given; None for a tool); ``amount`` the limb's scale factor, the tool's
    length, or the range's factor."""

    kind: str
    target: str | None
    amount: float
    text: str

    def __str__(self) -> str:
        return self.text


def _number(text: str, what: str, change: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"change {change!r}: {what} must be a number, got {text!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"change {change!r}: {what} must be finite, got {text!r}")
    return v


def parse_change(text: str) -> BodyChange:
    """A change from its text (module docstring); ValueError naming the problem otherwise."""
    if not isinstance(text, str):
        raise ValueError(f"a change must be text ({_USAGE}), got {text!r}")
    parts = text.strip().split(":")
    kind = parts[0].lower()
    if kind not in CHANGE_KINDS:
        raise ValueError(f"change {text!r}: unknown kind {parts[0]!r}; a change is {_USAGE}")
    if kind == "tool":
        if len(parts) != 2:
            raise ValueError(f"change {text!r}: a tool is tool:LENGTH (e.g. tool:0.3)")
        length = _number(parts[1], "the tool's length", text)
        if length <= 0:
            raise ValueError(f"change {text!r}: the tool's length must be > 0, got {length:g}")
        return BodyChange("tool", None, length, text)
    if len(parts) != 3 or not parts[1]:
        example = "limb:2:+20%" if kind == "limb" else "range:elbow:0.5"
        raise ValueError(f"change {text!r}: a {kind} change is {kind}:{'LIMB' if kind == 'limb' else 'JOINT'}:"
                         f"{'AMOUNT' if kind == 'limb' else 'FACTOR'} (e.g. {example})")
    target, amount = parts[1], parts[2].strip()
    if kind == "limb":
        m = re.fullmatch(r"([+-])\s*([0-9.eE+-]+)\s*%", amount)
        if m:
            factor = 1.0 + (1 if m.group(1) == "+" else -1) * _number(m.group(2), "the percentage", text) / 100
        elif amount[:1] in "xX*":
            factor = _number(amount[1:], "the factor", text)
        else:
            raise ValueError(f"change {text!r}: a limb's amount is +P% or -P% (its length changes by P "
                             f"percent) or xF (scaled by F), got {amount!r}")
        lo, hi = LIMB_FACTOR_BOUNDS
        if not lo <= factor <= hi:
            raise ValueError(f"change {text!r}: the limb's scale factor {factor:g} is outside [{lo:g}, {hi:g}]")
        return BodyChange("limb", target, factor, text)
    factor = _number(amount, "the range's factor", text)
    if not 0.0 < factor <= 1.0:
        raise ValueError(f"change {text!r}: the range's factor must be in (0, 1] (the range is narrowed "
                         f"about its centre), got {factor:g}")
    return BodyChange("range", target, factor, text)


def write_changed_arm(arm_path: str | os.PathLike, changes: Sequence[BodyChange | str],
                      out_path: str | os.PathLike) -> Path:
    """Writes ``arm_path`` with ``changes`` applied one after another to ``out_path``; returns it.
    The result is checked (``ArmSpec.from_mjcf``: the convention, the same joint names)."""
    arm_path, out_path = Path(arm_path), Path(out_path)
    changes = [c if isinstance(c, BodyChange) else parse_change(c) for c in changes]
    if not changes:
        raise ValueError("write_changed_arm needs at least one change")
    original = ArmSpec.from_mjcf(arm_path)
    if out_path.resolve() == arm_path.resolve():
        raise ValueError(f"the changed arm must be written to another file than the arm {arm_path}")
    tree = ET.parse(arm_path)
    _absolute_references(tree, arm_path.parent.resolve())
    text = ET.tostring(tree.getroot(), encoding="unicode")
    for change in changes:
        model = _compile(text, arm_path)
        root = ET.fromstring(text)
        edit = {"limb": _scale_limb, "tool": _add_tool, "range": _narrow_range}[change.kind]
        edit(root, model, ArmSpec.from_model(model, arm_path), change)
        text = ET.tostring(root, encoding="unicode")
    out_path.parent.mkdir(parents=True, exist_ok=True)
    from xcsf._files import atomic_write

    data = (f"<!-- {arm_path.name} changed: {', '.join(map(str, changes))} (tasks.body_change) -->\n"
            + text + "\n").encode()
    atomic_write(out_path, lambda fh: fh.write(data))
    changed = ArmSpec.from_mjcf(out_path)
    if changed.joint_names != original.joint_names:  # (no edit renames; a check that none does)
        raise ValueError(f"the changed arm {out_path} lost the joints of {original.describe()}")
    return out_path


# --------------------------------------------------------------------------------------------------
# the edits


def _compile(text: str, where: Path) -> mujoco.MjModel:
    try:
        return mujoco.MjModel.from_xml_string(text)
    except Exception as e:  # noqa: BLE001 - MuJoCo's parse and compile errors
        raise ValueError(f"cannot compile the changed arm from {where}: {' '.join(str(e).split())}") from None


def _absolute_references(tree: ET.ElementTree, folder: Path) -> None:
    """Makes the file's references to other files (includes, asset folders and files) absolute, so
    the changed file works from any folder."""
    root = tree.getroot()
    for el in root.iter("compiler"):
        for key in ("meshdir", "texturedir", "assetdir"):
            if key in el.attrib and not Path(el.attrib[key]).is_absolute():
                el.attrib[key] = str(folder / el.attrib[key])
    has_dirs = any(k in el.attrib for el in root.iter("compiler") for k in ("meshdir", "texturedir", "assetdir"))
    for el in root.iter():
        file = el.attrib.get("file")
        if file is None or Path(file).is_absolute():
            continue
        if el.tag == "include" or not has_dirs:
            el.attrib["file"] = str(folder / file)


def _element(root: ET.Element, tag: str, name: str) -> ET.Element:
    found = [el for el in root.iter(tag) if el.attrib.get("name") == name]
    if len(found) != 1:
        raise ValueError(f"the arm file has {len(found)} <{tag}> elements named {name!r}: cannot edit it "
                         "(the changes edit elements by name)")
    return found[0]


def _name(model, kind, i) -> str:
    name = mujoco.mj_id2name(model, kind, i)
    if not name:
        what = {mujoco.mjtObj.mjOBJ_BODY: "body", mujoco.mjtObj.mjOBJ_GEOM: "geom"}.get(kind, "element")
        raise ValueError(f"a {what} on the changed limb has no name: the changes edit elements by name")
    return name


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _joint_index(spec: ArmSpec, target: str, change: BodyChange) -> int:
    if target in spec.joint_names:
        return spec.joint_names.index(target)
    if target.isdigit() and 1 <= int(target) <= spec.n_joints:
        return int(target) - 1
    raise ValueError(f"change {change}: {target!r} is neither a joint of {spec.describe()} nor a limb "
                     f"number 1..{spec.n_joints}")


def _chain(model, top: int, bottom: int) -> list[int]:
    """Bodies from ``top``'s child down to ``bottom`` (empty when they are the same body)."""
    path = []
    while bottom != top:
        path.append(bottom)
        bottom = int(model.body_parentid[bottom])
        if bottom == 0 and top != 0:
            raise ValueError("the limb's end is not inside its joint's body")
    return path[::-1]


def _scale_limb(root, model, spec: ArmSpec, change: BodyChange) -> None:
    """Scales every offset from joint j's anchor to the next joint's anchor (or the hand site)."""
    j = _joint_index(spec, change.target, change)
    if spec.limb_lengths[j] <= 1e-12:
        raise ValueError(f"change {change}: limb {j + 1} ({spec.joint_names[j]} to the next joint) has length 0 "
                         f"(the joints share one place): there is nothing to scale")
    f = change.amount
    top = int(model.jnt_bodyid[j])
    anchor = model.jnt_pos[j].copy()  # in the joint's body frame
    if j + 1 < spec.n_joints:
        end_body, end_pos, end = int(model.jnt_bodyid[j + 1]), model.jnt_pos[j + 1], ("joint", j + 1)
    else:
        hand = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, HAND_SITE)
        end_body, end_pos, end = int(model.site_bodyid[hand]), model.site_pos[hand], ("site", hand)
    chain = _chain(model, top, end_body)
    for k, b in enumerate(chain):
        el = _element(root, "body", _name(model, mujoco.mjtObj.mjOBJ_BODY, b))
        pos = model.body_pos[b]
        el.attrib["pos"] = _fmt(anchor + f * (pos - anchor) if k == 0 else f * pos)
    # the end point inside its body (offset from the body's origin; from the anchor on the joint's body)
    base = anchor if not chain else np.zeros(3)
    if np.any(end_pos != 0.0) or not chain:
        name = (spec.joint_names[end[1]] if end[0] == "joint" else HAND_SITE)
        el = _element(root, end[0], name)
        new = base + f * (end_pos - base)
        if end[0] == "site":
            _move_site(el, new)
        else:
            el.attrib["pos"] = _fmt(new)
    # the limb's drawing: the geoms of the joint's body (about the anchor) and of the bodies between
    for b in [top] + chain[:-1]:
        centre = anchor if b == top else np.zeros(3)
        for g in np.flatnonzero(model.geom_bodyid == b):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(g))
            if not name:
                continue  # an unnamed decoration stays as it is (kinematics do not depend on it)
            _scale_geom(_element(root, "geom", name), centre, f)


def _move_site(el: ET.Element, pos) -> None:
    el.attrib["pos"] = _fmt(pos)


def _scale_geom(el: ET.Element, centre, f: float) -> None:
    """A limb's geom drawn ``f`` times as long about ``centre`` (its fromto, or its position and
    its half-length along the limb for a capsule or box given by pos/size)."""
    if "fromto" in el.attrib:
        a = np.array(el.attrib["fromto"].split(), dtype=float).reshape(2, 3)
        el.attrib["fromto"] = _fmt((centre + f * (a - centre)).ravel())
    elif "pos" in el.attrib:
        el.attrib["pos"] = _fmt(centre + f * (np.array(el.attrib["pos"].split(), dtype=float) - centre))


def _add_tool(root, model, spec: ArmSpec, change: BodyChange) -> None:
    """Moves the hand site on by the tool's length along the hand limb and draws the tool."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    hand = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, HAND_SITE)
    direction = data.site_xpos[hand] - data.xanchor[spec.n_joints - 1]
    if spec.hand_dims == 2:
        direction[2] = 0.0  # along the plane the hand moves in
    norm = np.linalg.norm(direction)
    if norm <= 1e-12:
        raise ValueError(f"change {change}: the hand sits on the last joint's axis: no direction to hold a tool in")
    body = int(model.site_bodyid[hand])
    local = data.xmat[body].reshape(3, 3).T @ (direction / norm)  # in the site's body frame
    old = model.site_pos[hand].copy()
    new = old + change.amount * local
    site = _element(root, "site", HAND_SITE)
    _move_site(site, new)
    parent = _parent(root, site)
    tool = ET.SubElement(parent, "geom", {"name": _free_name(root, "tool"), "type": "capsule",
                                          "fromto": _fmt(np.concatenate([old, new])),
                                          "size": repr(float(_tool_radius(model))), "mass": "0",
                                          "contype": "0", "conaffinity": "0", "rgba": "0.85 0.65 0.2 1"})
    tool.tail = "\n"


def _tool_radius(model) -> float:
    """Half the thinnest capsule's radius: a tool thinner than the limbs."""
    capsules = model.geom_size[model.geom_type == mujoco.mjtGeom.mjGEOM_CAPSULE, 0]
    return 0.5 * float(capsules.min()) if capsules.size else 0.01


def _parent(root: ET.Element, child: ET.Element) -> ET.Element:
    for el in root.iter():
        if child in list(el):
            return el
    raise ValueError("the hand site has no parent element")


def _free_name(root: ET.Element, stem: str) -> str:
    names = {el.attrib.get("name") for el in root.iter()}
    k, name = 1, stem
    while name in names:
        k += 1
        name = f"{stem}{k}"
    return name


def _narrow_range(root, model, spec: ArmSpec, change: BodyChange) -> None:
    """The joint's range narrowed about its centre (in the file's angle unit), its servo's control
    range with it."""
    j = _joint_index(spec, change.target, change)
    lo, hi = model.jnt_range[j]  # radians
    centre, half = (lo + hi) / 2, (hi - lo) / 2 * change.amount
    new = np.array([centre - half, centre + half])
    degree = _angle_unit_degree(root)
    shown = np.degrees(new) if degree else new
    name = spec.joint_names[j]
    _element(root, "joint", name).attrib["range"] = _fmt(shown)
    for a in range(model.nu):
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and int(model.actuator_trnid[a, 0]) == j:
            act_name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a)
            if not act_name:
                raise ValueError(f"the servo of joint {name!r} has no name: the changes edit elements by name")
            el = next((e for e in root.iter() if e.attrib.get("name") == act_name
                       and e.tag in ("position", "general", "motor", "velocity", "intvelocity")), None)
            if el is not None:
                el.attrib["ctrlrange"] = _fmt(new)  # (actuator ranges are radians for a hinge servo)
                el.attrib["ctrllimited"] = "true"
                el.attrib.pop("inheritrange", None)


def _angle_unit_degree(root: ET.Element) -> bool:
    """Whether the file gives angles in degrees (MJCF's default) or radians."""
    unit = "degree"
    for el in root.iter("compiler"):
        unit = el.attrib.get("angle", unit)
    return unit == "degree"

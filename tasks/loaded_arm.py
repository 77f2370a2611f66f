"""The arm as loaded: its compiled model, with what the tasks need and the file lacks (a goal marker,
a camera that frames the arm's reach, a light) added through MuJoCo's model editing
(``mujoco.MjSpec``), never by changing the file; each addition is named in ``LoadedArm.added``."""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from tasks.arm_spec import ArmFileError, ArmSpec

__all__ = ["GOAL_MARKER", "VIEW_CAMERAS", "LoadedArm", "load_arm"]


#: The convention's goal marker (the shipped arms'): a mocap body with a site, both of this name.
GOAL_MARKER = "target"
#: The camera a frame looks through by hand space (``tasks.render.scene.DEFAULT_CAMERAS``).
VIEW_CAMERAS = {2: "overhead", 3: "perspective"}


@dataclass(frozen=True, eq=False)
class LoadedArm:
    """An arm's compiled model with what the testbed added to the file (never to the file itself):
    ``goal`` the mocap body and site of the goal marker, ``added`` a line per addition."""

    spec: ArmSpec
    model: mujoco.MjModel
    goal: tuple[str, str]
    added: tuple[str, ...]


def load_arm(spec: ArmSpec) -> LoadedArm:
    """The arm's model as the tasks need it: the file's, plus a goal marker (a mocap body and site
    under a name the file does not use), a camera that frames the arm's reach and a light, each only
    where the file has none. Built with ``mujoco.MjSpec``; the file is never written."""
    try:
        edit = mujoco.MjSpec.from_file(str(spec.path))
        model = edit.compile()
    except Exception as e:  # noqa: BLE001 - MuJoCo's parse and compile errors
        raise ArmFileError(f"cannot load the arm model {spec.path}: {' '.join(str(e).split())}") from None
    added = []
    goal = _goal_marker(model)
    taken = _names(model)
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    mujoco.mj_kinematics(model, data)
    base = data.xanchor[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, spec.joint_names[0])]
    size = max(spec.scaled(0.05), 1e-3 * max(spec.reach, 1e-3))
    if goal is None:
        name = _free_name("goal", taken)
        body = edit.worldbody.add_body(name=name, mocap=True, pos=base)
        body.add_site(name=name, size=[size, size, size], rgba=[0.9, 0.2, 0.2, 0.6])
        goal = (name, name)
        added.append(f"goal marker: mocap body and site {name!r}")
    wanted = VIEW_CAMERAS[spec.hand_dims]
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, wanted) < 0:
        name = _free_name(wanted, taken)
        pos, xyaxes = _view(spec, base)
        edit.worldbody.add_camera(name=name, pos=pos, xyaxes=xyaxes, fovy=45)
        added.append(f"camera {name!r} framing the arm's reach ({spec.reach:.3g})")
    if model.nlight == 0:
        name = _free_name("light", taken)
        edit.worldbody.add_light(name=name, pos=base + np.array([0.0, 0.0, 3.0 * spec.reach]), dir=[0, 0, -1],
                                 type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
        added.append(f"light {name!r}")
    if added:
        try:
            model = edit.compile()
        except Exception as e:  # noqa: BLE001 - MuJoCo's compile errors
            raise ArmFileError(f"cannot load the arm model {spec.path} with the goal marker, camera and light the "
                               f"testbed adds: {' '.join(str(e).split())}") from None
    return LoadedArm(spec, model, goal, tuple(added))


def _goal_marker(model: mujoco.MjModel) -> tuple[str, str] | None:
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, GOAL_MARKER)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, GOAL_MARKER)
    if body >= 0 and site >= 0 and model.body_mocapid[body] >= 0 and model.site_bodyid[site] == body:
        return GOAL_MARKER, GOAL_MARKER
    return None


def _names(model: mujoco.MjModel) -> set[str]:
    """Every name the model uses (an added element must not share one)."""
    out = set()
    for kind, count in ((mujoco.mjtObj.mjOBJ_BODY, model.nbody), (mujoco.mjtObj.mjOBJ_SITE, model.nsite),
                        (mujoco.mjtObj.mjOBJ_GEOM, model.ngeom), (mujoco.mjtObj.mjOBJ_CAMERA, model.ncam),
                        (mujoco.mjtObj.mjOBJ_LIGHT, model.nlight), (mujoco.mjtObj.mjOBJ_JOINT, model.njnt)):
        out.update(filter(None, (mujoco.mj_id2name(model, kind, i) for i in range(count))))
    return out


def _free_name(stem: str, taken: set[str]) -> str:
    name = stem if stem not in taken else next(f"xcsf_{stem}_{i}" for i in range(1000)
                                                if f"xcsf_{stem}_{i}" not in taken)
    taken.add(name)
    return name


def _view(spec: ArmSpec, base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position, xyaxes) of a camera that frames the arm's reach: along the hinges' axis onto a
    planar arm's plane, from a raised three-quarter angle onto an arm in space."""
    if spec.hand_dims == 2:
        u, v = spec.plane_basis
        normal = np.cross(u, v)
        return base + normal * 3.0 * spec.reach, np.concatenate([u, v])
    away = np.array([1.0, -1.0, 0.8]) / np.linalg.norm([1.0, -1.0, 0.8])
    z = away  # a camera looks along its -z
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    return base + away * 3.0 * spec.reach, np.concatenate([x, np.cross(z, x)])

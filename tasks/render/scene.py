"""What a frame needs to know of the arm it draws, read from its model: which arm (``arm_physics``),
the camera to look through unless told (``default_camera``), the success radius the goal ring and the
captions use unless told (``default_success_radius``), the floor the 3-D goal marks stand on.

An arm is anything of the testbed's convention (``tasks.arm_spec``): the paper's planar arm (hand
space the xy plane, ``hand_dims == 2``) or a 3-D one (``hand_dims == 3``). Like the rest of
``tasks.render`` this module imports MuJoCo (through ``tasks.arm``) only inside its functions.
"""

from __future__ import annotations

import os

__all__ = ["DEFAULT_CAMERAS", "PAPER_SUCCESS_RADIUS", "arm_physics", "default_camera", "default_success_radius",
           "floor_height"]

#: The camera a frame looks through, by hand space, when the model has it (``default_camera``):
#: straight down on the planar arm (planar_arm.xml), a three-quarter view of a 3-D one (scene_3d.xml).
DEFAULT_CAMERAS = {2: "overhead", 3: "perspective"}

#: The paper's success radius (tasks.reaching.SUCCESS_RADIUS, arm units); not imported, to keep this
#: module free of MuJoCo until it renders.
PAPER_SUCCESS_RADIUS = 0.05


def arm_physics(arm=None):
    """A physics of ``arm`` to render with: an ``ArmPhysics`` as it is, else a fresh one of the MJCF
    path (None: the paper's arm) by ``tasks.physics.load_physics`` (a renderer moves its arm, so it gets
    its own, never the cached one of ``tasks.physics.arm_physics``)."""
    from tasks import paper_arm
    from tasks.arm_spec import ArmSpec
    from tasks.physics import ArmPhysics, load_physics

    if isinstance(arm, ArmPhysics):
        return arm
    if arm is not None and not isinstance(arm, (str, os.PathLike, ArmSpec)):
        raise TypeError(f"arm must be an ArmPhysics (tasks.physics.load_physics), an ArmSpec, a path to an MJCF "
                        f"file or None, got {type(arm).__name__}")
    return load_physics(paper_arm.MODEL_PATH if arm is None else arm)


def default_camera(arm=None) -> str | None:
    """The camera a frame of ``arm`` (see ``arm_physics``) looks through unless told: ``overhead`` for a
    planar arm, ``perspective`` for a 3-D one (``DEFAULT_CAMERAS``) when the model has that camera, else
    the model's first camera, else None (MuJoCo's free camera, which frames the whole model)."""
    import mujoco

    physics = arm_physics(arm)
    m = physics.model.ptr
    wanted = DEFAULT_CAMERAS[physics.spec.hand_dims]
    if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, wanted) >= 0:
        return wanted
    if m.ncam:
        return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_CAMERA, 0) or 0
    return None


def default_success_radius(arm=None) -> float:
    """The success radius drawn (goal ring) and captioned unless told: the arm's
    (``tasks.reaching.success_radius``: 0.05 for the paper's arm, 0.0092 m for the shipped 3-D arms)."""
    from tasks import reaching

    return reaching.success_radius(arm)


def floor_height(physics) -> float:
    """The height of the model's floor (its highest plane geom facing up), 0 without one: where the 3-D
    goal's ring is drawn."""
    import mujoco

    m, d = physics.model.ptr, physics.data.ptr
    heights = [float(d.geom_xpos[g, 2]) for g in range(m.ngeom)
               if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE and d.geom_xmat[g, 8] > 0.99]
    return max(heights) if heights else 0.0

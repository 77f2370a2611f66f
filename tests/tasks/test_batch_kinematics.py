"""MuJoCo's kinematics for many postures in one compiled call (``tasks.batch_kinematics``): every
hand position and Jacobian is what one call of MuJoCo's Python bindings per posture gives, to the
bit, on every arm the testbed names; the plant's batch step and the learned inverse model's batch
of maps are each row's own call."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from tasks import batch_kinematics, paper_arm
from tasks.arm_spec import ArmSpec
from tasks.arms import named_arm
from tasks.physics import load_physics
from tasks.plant import Plant

ARMS = ("planar", "arm_4dof", "arm_7dof", "dm_control:reacher", "dm_control:manipulator", "gymnasium:reacher",
        "gymnasium:pusher")


def _physics(arm):
    if arm == "planar":
        return load_physics(paper_arm.MODEL_PATH)
    path, choices = named_arm(arm)
    return load_physics(ArmSpec.from_mjcf(path, **choices))


def _angles(physics, k=40, seed=0):
    ranges = physics.joint_ranges_deg()
    return np.radians(np.random.default_rng(seed).uniform(ranges[:, 0], ranges[:, 1], size=(k, len(ranges))))


def _one_by_one(physics, angles):
    """Hand points and Jacobians (world frame) by the Python bindings, one posture at a time."""
    m, d = physics.model.ptr, physics.data.ptr
    site = physics.spec.hand.kind == "site"
    points, jacs = [], []
    for q in angles:
        d.qpos[physics._qadr] = q
        mujoco.mj_kinematics(m, d)
        points.append((d.site_xpos if site else d.xpos)[physics._hand_id].copy())
        mujoco.mj_comPos(m, d)
        jacp = np.zeros((3, m.nv))
        (mujoco.mj_jacSite if site else mujoco.mj_jacBody)(m, d, jacp, None, physics._hand_id)
        jacs.append(jacp[:, physics._dofadr])
    return np.array(points), np.array(jacs)


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "bindings"])
@pytest.mark.parametrize("arm", ARMS)
def test_hand_points_and_jacobians_are_mujocos_to_the_bit(arm, compiled, monkeypatch):
    if compiled and not batch_kinematics.COMPILED:
        pytest.skip("MuJoCo's C library is not beside its bindings here")
    monkeypatch.setattr(batch_kinematics, "COMPILED", compiled)
    physics = _physics(arm)
    m, d = physics.model.ptr, physics.data.ptr
    site = physics.spec.hand.kind == "site"
    angles = _angles(physics)
    points = batch_kinematics.hand_points(m, d, physics._qadr, site, physics._hand_id, angles)
    jacobians = batch_kinematics.hand_jacobians(m, d, physics._qadr, physics._dofadr, site, physics._hand_id, angles)
    want_points, want_jacobians = _one_by_one(physics, angles)
    np.testing.assert_array_equal(points, want_points)
    np.testing.assert_array_equal(jacobians, want_jacobians)
    assert np.ptp(points, axis=0).max() > 0.01 and np.abs(jacobians).max() > 0.01  # real, varied values


@pytest.mark.parametrize("arm", ARMS)
def test_the_plants_batch_step_and_jacobians_are_one_step_and_one_jacobian_per_posture(arm):
    physics = _physics(arm)
    ranges = physics.joint_ranges_deg()
    rng = np.random.default_rng(1)
    starts = rng.uniform(ranges[:, 0], ranges[:, 1], size=(12, len(ranges)))
    changes = rng.uniform(-1.8, 1.8, size=starts.shape)
    changes[0] = ranges[:, 1] - starts[0] + 5.0  # past the upper limits: clipped
    one = load_physics(physics.spec)
    observed = []  # the postures a step starts from: MuJoCo's angles in degrees, as the task observes them
    for q in starts:
        one.set_posture(q)
        observed.append(one.posture())
    postures, hands, angles = Plant("kinematic", physics).step_many(np.array(observed), changes, angles=True)
    jacobians = physics.hand_jacobians(angles)
    assert jacobians.shape == (12, physics.spec.hand_dims, len(ranges))
    for a in range(len(starts)):
        one.set_posture(starts[a])
        one.move(changes[a], "kinematic")
        np.testing.assert_array_equal(angles[a], one.joint_angles())
        np.testing.assert_array_equal(postures[a], one.posture())
        np.testing.assert_array_equal(hands[a], one.hand_position())
        np.testing.assert_array_equal(jacobians[a], one.hand_jacobian())
    np.testing.assert_array_equal(postures[0], ranges[:, 1])


def test_bad_angles_are_refused_by_name():
    physics = _physics("planar")
    m, d = physics.model.ptr, physics.data.ptr
    with pytest.raises(ValueError, match=r"angles must have shape \(k, 3\)"):
        batch_kinematics.hand_points(m, d, physics._qadr, True, physics._hand_id, np.zeros((2, 4)))
    with pytest.raises(ValueError, match="angles must be finite"):
        physics.hand_jacobians(np.array([[0.0, np.nan, 0.0]]))


@pytest.mark.parametrize("context", ["posture", "posture+direction"])
def test_the_inverse_models_batch_of_maps_is_each_postures_own(context):
    from tasks.training import train_arm_model

    model = train_arm_model(2500, seed=2, n_max=300, inverse=True, inverse_context=context)
    rng = np.random.default_rng(3)
    P = rng.uniform(paper_arm.JOINT_RANGES_DEG[:, 0], paper_arm.JOINT_RANGES_DEG[:, 1], size=(9, 3))
    D = rng.normal(size=(9, 2))
    B, num, fit, offsets = model.inverse_maps_batch(P, D)
    assert offsets[-1] == len(B) > 9
    for r in range(9):
        rows = slice(offsets[r], offsets[r + 1])
        for got, want in zip((B[rows], num[rows], fit[rows]), model.inverse_maps(P[r], D[r])):
            np.testing.assert_array_equal(got, want)
    if context == "posture+direction":
        with pytest.raises(ValueError, match="give directions=goals - hands"):
            model.inverse_maps_batch(P)
        with pytest.raises(ValueError, match=r"directions must have shape \(9, 2\)"):
            model.inverse_maps_batch(P, D[:3])
    with pytest.raises(ValueError, match=r"postures_deg must have shape \(k, 3\)"):
        model.inverse_maps_batch(P[0], D[0])

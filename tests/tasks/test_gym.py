"""The Gymnasium interface (issue 25): registered, checked by Gymnasium's own env checker, the same
episodes as the dm_control task (it wraps it: one action sequence through both gives the same
steps), frames in rgb_array mode, and the testbed's controllers as policies."""
import os
import subprocess
import sys
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import tasks.gym  # noqa: F401 - registers the environment
from tasks import reaching
from tasks.gym import ENV_ID, ControllerPolicy, ReachEnv
from tasks.physics import load_physics

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("kwargs", [{}, {"plant": "continuous"}, {"arm": "dm_control:reacher", "plant": "continuous"},
                                    {"arm": "arm_4dof", "plant": "dynamic"}])
def test_gymnasiums_env_checker_passes(kwargs):
    env = gymnasium.make(ENV_ID, **kwargs)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs) and info["outcome"] == ""
    assert ("joint_speeds" in obs) == (kwargs.get("plant") == "continuous")


def test_make_without_the_import_names_the_module():
    code = ("import gymnasium; env = gymnasium.make('tasks.gym:xcsf_arm/Reach-v0', arm='arm_7dof'); "
            "print(env.action_space.shape)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env={**os.environ, "MUJOCO_GL": "disable", "PYTHONPATH": str(ROOT)}, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "(7,)"


@pytest.mark.parametrize("plant, limits, ending", [("kinematic", {"max_steps": 150}, "timeout"),
                                                   ("continuous", {"time_limit_s": 4.0}, "stalled")])
def test_an_action_sequence_gives_the_dm_control_tasks_steps(plant, limits, ending):
    """One definition of an episode: the same actions through the dm_control task and through the
    Gymnasium environment give the same observations, rewards and ending, step for step (random
    actions, then, in the continuous plant, an all-zero one: 'stalled')."""
    rng = np.random.default_rng(4)
    actions = rng.uniform(-1.8, 1.8, size=(300, 3))
    if plant == "continuous":
        actions[60] = 0.0
    test = reaching.suite_tests(0.3)[13]
    env = reaching.environment(test, plant_mode=plant, physics=load_physics(), **limits)
    gym_env = ReachEnv(plant=plant, tests=[test], **limits)
    ts = env.reset()
    obs, _ = gym_env.reset(seed=0)
    for k in ts.observation:
        np.testing.assert_array_equal(obs[k], ts.observation[k])
    for a in actions:
        ts = env.step(a)
        obs, reward, terminated, truncated, info = gym_env.step(a)
        for k in ts.observation:
            np.testing.assert_array_equal(obs[k], ts.observation[k])
        assert reward == ts.reward
        if ts.last():
            assert terminated != truncated and truncated == (ts.discount == 1.0)
            assert info["outcome"] == env.task.outcome == ending
            break
        assert not (terminated or truncated)
    else:
        pytest.fail("the episode did not end")
    with pytest.raises(RuntimeError, match="call reset"):
        gym_env.step(actions[0])


def test_the_oracle_as_a_policy_reaches_through_the_interface():
    env = ReachEnv(tests=reaching.suite_tests(0.3)[::13])
    policy = ControllerPolicy(env, "oracle")
    reached = 0
    for i in range(len(env.tests)):
        obs, _ = env.reset(options={"test": i})
        policy.reset()
        done = False
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            done = terminated or truncated
        reached += info["outcome"] == "reached" and reward == 1.0
    assert reached == len(env.tests)


def test_bad_arguments_are_refused_by_name():
    with pytest.raises(ValueError, match="plant must be one of"):
        ReachEnv(plant="hovering")
    with pytest.raises(ValueError, match="render_mode must be None or one of"):
        ReachEnv(render_mode="human")
    env = ReachEnv()
    with pytest.raises(ValueError, match=r"options\['test'\] must be an index 0..77"):
        env.reset(options={"test": 78})
    with pytest.raises(RuntimeError, match="call reset"):
        ReachEnv().step(np.zeros(3))


@pytest.mark.skipif(os.environ.get("MUJOCO_GL") != "egl", reason="renders need EGL (MUJOCO_GL=egl)")
def test_rgb_array_frames():
    env = ReachEnv(render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 0

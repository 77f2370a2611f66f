"""The reaching task as a Gymnasium environment, for RL agents on the testbed's arms and rules.

``import tasks.gym`` registers ``xcsf_arm/Reach-v0`` (``gymnasium.make("xcsf_arm/Reach-v0", arm=...)``;
``gymnasium.make("tasks.gym:xcsf_arm/Reach-v0")`` imports this module itself). An episode is one
episode of the dm_control task (``tasks.reaching.environment``), which the environment wraps: the
same start, goal, action limits, plant and outcomes (one definition of an episode, not a copy).

- ``arm``: a shipped arm's name, another project's (``dm_control:reacher``, ``gymnasium:pusher``, ...)
  or an MJCF path, read with ``hand``, ``joints`` (``tasks.arm_spec``); None: the paper's arm.
- ``plant``: 'kinematic', 'dynamic' or 'continuous' (at ``control_rate`` Hz, ``time_limit_s``).
- ``tests``: the tests an episode is drawn from (a list of ``ReachTest``, or a tests JSON file);
  default the arm's suite at ``test_border``. ``reset(seed=..., options={"test": i})`` picks one.
- Action: the joint change of one step in degrees, (n,), each joint within +-1.8 (the task's
  ``MAX_ACTION_DEG``). Observation: a dict of ``posture`` (degrees), ``hand``, ``target``,
  ``to_target`` (hand units) and, in the continuous plant, ``joint_speeds`` (degrees per second).
- Reward 1 within the success radius, else 0 (the dm_control task's); ``terminated`` when the task
  ends the episode (reached, stalled, unreachable), ``truncated`` at its step budget or time limit;
  ``info``: the outcome, the distance, the steps.
- ``render_mode="rgb_array"``: frames (uint8 (height, width, 3)) of the arm's view camera, the goal
  marker shown (MuJoCo's off-screen renderer: set ``MUJOCO_GL=egl`` where there is no display).

``ControllerPolicy`` puts one of the testbed's methods (with a learned model where it needs one)
behind the same interface an agent has: observation in, action out.
"""
from __future__ import annotations

import os
from typing import Any, Sequence

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
except ModuleNotFoundError as e:  # an optional dependency
    raise ModuleNotFoundError("tasks.gym needs Gymnasium: pip install 'xcsf-arm[gym]'") from e

from tasks import reaching
from tasks.arm_spec import ArmSpec
from tasks.arms import named_arm
from tasks.physics import ArmPhysics, load_physics
from tasks.plant_modes import DEFAULT_CONTROL_RATE_HZ, PLANT_MODES, SIMULATED_MODES
from tasks.postures import PLANT_SLACK_DEG
from tasks.reach_tests import DEFAULT_TEST_BORDER, ReachTest

__all__ = ["ENV_ID", "ReachEnv", "ControllerPolicy"]

ENV_ID = "xcsf_arm/Reach-v0"


class ReachEnv(gymnasium.Env):
    """Reaching with an arm (module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, arm: str | os.PathLike | ArmSpec | None = None, hand: str | None = None,
                 joints: Sequence[str] | None = None, plant: str = "kinematic",
                 test_border: float = DEFAULT_TEST_BORDER, tests: Sequence[ReachTest] | str | os.PathLike | None = None,
                 control_rate: float = DEFAULT_CONTROL_RATE_HZ, time_limit_s: float = reaching.DEFAULT_TIME_LIMIT_S,
                 max_steps: int = reaching.DEFAULT_MAX_STEPS, render_mode: str | None = None, width: int = 480,
                 height: int = 480, camera: str | None = None):
        if plant not in PLANT_MODES:
            raise ValueError(f"plant must be one of {PLANT_MODES}, got {plant!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        #: the arm (``tasks.arm_spec.ArmSpec``; ``spec`` is Gymnasium's, the registration's)
        self.arm_spec = _arm_spec(arm, hand, joints)
        self.physics: ArmPhysics = load_physics(self.arm_spec)
        if plant != "kinematic":
            self.physics.check_plant(plant)
        self.plant, self.control_rate, self.time_limit_s, self.max_steps = plant, control_rate, time_limit_s, max_steps
        if plant == "continuous":
            self.physics.set_control_rate(control_rate)
            self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.physics.control_period))}
        suite_arm = None if arm is None and hand is None and joints is None else self.arm_spec
        if tests is None:
            tests = reaching.suite_tests(test_border, suite_arm)
        elif isinstance(tests, (str, os.PathLike)):
            tests = reaching.load_tests(tests, arm=self.arm_spec)
        self.tests = list(tests)
        if not self.tests or not all(isinstance(t, ReachTest) for t in self.tests):
            raise ValueError("tests must be a non-empty list of ReachTest (or a tests JSON file)")
        for t in self.tests:
            reaching.check_test(t, self.arm_spec)
        self.render_mode, self.width, self.height = render_mode, int(width), int(height)
        if camera is None:
            from tasks.render.scene import default_camera

            camera = default_camera(self.physics)
        self.camera = camera
        n, d = self.arm_spec.n_joints, self.arm_spec.hand_dims
        ranges = self.physics.joint_ranges_deg()
        margin = PLANT_SLACK_DEG if plant in SIMULATED_MODES else 0.0  # past a limit, as the models accept it
        centre, reach = self._base(), 1.05 * self.arm_spec.reach  # the hand never leaves its reach of the base
        around = spaces.Box(centre - reach, centre + reach, dtype=np.float64)
        observation = {"posture": spaces.Box(ranges[:, 0] - margin, ranges[:, 1] + margin, dtype=np.float64),
                       "hand": around, "target": around,
                       "to_target": spaces.Box(-2 * reach, 2 * reach, (d,), np.float64)}
        if plant == "continuous":
            observation["joint_speeds"] = spaces.Box(-np.inf, np.inf, (n,), np.float64)
        self.observation_space = spaces.Dict(observation)
        m = reaching.MAX_ACTION_DEG
        self.action_space = spaces.Box(-m, m, (n,), np.float64)
        self._env = None
        self._done = True
        self.test: ReachTest | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "test" in options:
            i = int(options["test"])
            if not 0 <= i < len(self.tests):
                raise ValueError(f"options['test'] must be an index 0..{len(self.tests) - 1}, got {options['test']!r}")
        else:
            i = int(self.np_random.integers(len(self.tests)))
        self.test = self.tests[i]
        self._env = reaching.environment(self.test, plant_mode=self.plant, max_steps=self.max_steps,
                                         physics=self.physics, control_rate=self.control_rate,
                                         time_limit_s=self.time_limit_s)
        ts = self._env.reset()
        self._done = bool(self._env.task.outcome)
        return self._observation(ts.observation), self._info(i)

    def step(self, action):
        if self._env is None:
            raise RuntimeError("call reset() before step()")
        if self._done:
            raise RuntimeError("the episode has ended: call reset()")
        ts = self._env.step(np.asarray(action, dtype=float))
        task = self._env.task
        terminated = truncated = False
        if ts.last() or task.outcome:
            self._done = True
            truncated = task.outcome == "timeout"
            terminated = not truncated
        return (self._observation(ts.observation), float(ts.reward or 0.0), terminated, truncated,
                self._info(self.test.index))

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self.physics.render(self.height, self.width, camera_id=self.camera if self.camera is not None else -1)

    def close(self):
        self._env = None

    def _base(self) -> np.ndarray:
        """Where the arm's first joint is, in the hand space (the centre of its reach)."""
        import mujoco

        m, d = self.physics.model.ptr, self.physics.data.ptr
        mujoco.mj_kinematics(m, d)
        return self.arm_spec.project(d.xanchor[self.physics._joint_ids[0]].copy())

    def _observation(self, obs: dict) -> dict:
        return {k: np.asarray(obs[k], dtype=np.float64) for k in self.observation_space.spaces}

    def _info(self, index: int) -> dict:
        task = self._env.task
        return {"test": int(index), "outcome": task.outcome, "distance": task.distance, "steps": task.steps,
                "success_radius": task.success_radius}


def _arm_spec(arm, hand, joints) -> ArmSpec:
    if isinstance(arm, ArmSpec):
        if hand is not None or joints is not None:
            raise ValueError("give hand= and joints= with an arm's file or name, not with an ArmSpec")
        return arm
    from tasks import paper_arm

    path, defaults = (paper_arm.MODEL_PATH, {}) if arm is None else named_arm(arm)
    choices = {**defaults, **({"hand": hand} if hand is not None else {}),
               **({"joints": tuple(joints)} if joints is not None else {})}
    return ArmSpec.from_mjcf(path, **choices)


class ControllerPolicy:
    """One of the testbed's methods as a policy of ``ReachEnv``: ``policy(observation) -> action``.
    ``model``: the learned model the method needs (None for one on the true Jacobian). Call
    ``reset()`` at every episode's start (the zero-joint method's turn, a planner's plan)."""

    def __init__(self, env: ReachEnv, method: str, model: Any = None, **options):
        from tasks.closed_loop import arm_context, build_controller, continuous_options, drive_bandwidth
        from tasks.feeds import feed_for
        from tasks.methods import get_method

        env = getattr(env, "unwrapped", env)
        m = get_method(method)
        context = arm_context(env.physics)
        self._feed = feed_for(m, model, env.physics, context.kinematics)
        if env.plant == "continuous":
            options = continuous_options(m, env.physics.control_period, options, drive_bandwidth(env.physics))
        self._controller = build_controller(m, context, model, options)

    def reset(self) -> None:
        self._controller.reset()

    def __call__(self, observation: dict) -> np.ndarray:
        from control.inverse import NoLocalModel

        posture, hand, target = observation["posture"], observation["hand"], observation["target"]
        try:
            J, num, fit = self._feed.at(posture, hand, target)
            return self._controller(J, num, fit, posture, hand, target)
        except NoLocalModel:  # no classifier here: no command (the task ends the episode 'stalled')
            return np.zeros(len(posture))


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="tasks.gym:ReachEnv")

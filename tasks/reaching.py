"""Reaching with an arm as a dm_control task (SPEC section 3), for any arm the testbed reads
(``arm``: None for the paper's planar arm, an MJCF path, or an ``ArmPhysics``).

- The tests: ``tasks.reach_tests`` (``ReachTest``, ``random_tests``,
  ``success_radius``: 0.05 for the paper's arm, scaled by reach for others), each arm's suite
  ``tasks.suites`` (``suite_tests``) and the tests file format
  ``tasks.tests_file`` (``load_tests``, ``save_tests``), re-exported here as the suite's domains do.
- The rules of an episode: ``tasks.episodes`` (``EpisodeRules``, ``Episodes``, ``OUTCOMES``; one
  home, shared with the batched engine of ``tasks.closed_loop``), re-exported here.
- ``ReachTask``: a ``dm_control.suite.base.Task`` in the style of the suite's ``reacher.py``, reward
  1 within the success radius; it keeps the episode's trajectory (``postures``, ``hands``).
- ``environment(test, arm=...)``: the ``control.Environment`` of one test of any arm; ``SUITE`` /
  ``load``: a tagged registry of the shipped arms' tasks (``load('planar', test=3)``), each test
  index into the arm's suite.

Choice where the paper is silent: the step budget (1000 steps; with 1.8 degree steps even the longest
straight joint-space path between two postures takes under 200).
"""

from __future__ import annotations

import collections
import math
import os

import numpy as np
from dm_control.rl import control
from dm_control.suite import base
from dm_control.utils import containers, rewards
from dm_env import specs

from tasks import paper_arm
from tasks.arms import SHIPPED_ARMS, model_path
from tasks.episodes import (
    DEFAULT_MAX_STEPS,
    DEFAULT_TIME_LIMIT_S,
    HOLD_S,
    MAX_ACTION_DEG,
    OUTCOMES,
    STALL_S,
    STALL_STEPS,
    STILL_DEG,
    STILL_SPEED_DEG_S,
    EpisodeRules,
    Episodes,
    decide_outcomes,
    hand_distances,
    locked_joint_indices,
    locked_unreachable,
    unreachable_rows,
)
from tasks.physics import ArmPhysics, JointRefs, load_physics
from tasks.plant_modes import DEFAULT_CONTROL_RATE_HZ, PLANT_MODES
from tasks.postures import finite_vector
from tasks.reach_tests import (
    DEFAULT_TEST_BORDER,
    SUCCESS_RADIUS,
    ReachTest,
    check_test,
    closest_distances,
    level_tests,
    random_tests,
    success_radius,
    success_radius_or_default,
)
from tasks.suites import SUITE_SEED, SUITE_SIZE, suite_file, suite_tests, write_suite
from tasks.tests_file import TestList, check_tests, load_tests, save_tests

__all__ = [
    "SUCCESS_RADIUS",
    "MAX_ACTION_DEG",
    "DEFAULT_MAX_STEPS",
    "DEFAULT_TEST_BORDER",
    "STALL_STEPS",
    "STILL_DEG",
    "OUTCOMES",
    "DEFAULT_TIME_LIMIT_S",
    "HOLD_S",
    "STALL_S",
    "STILL_SPEED_DEG_S",
    "success_radius",
    "success_radius_or_default",
    "hand_distances",
    "locked_joint_indices",
    "locked_unreachable",
    "check_test",
    "check_tests",
    "TestList",
    "decide_outcomes",
    "EpisodeRules",
    "Episodes",
    "unreachable_rows",
    "ReachTest",
    "suite_tests",
    "level_tests",
    "load_tests",
    "save_tests",
    "random_tests",
    "suite_file",
    "write_suite",
    "closest_distances",
    "SUITE_SEED",
    "SUITE_SIZE",
    "ReachTask",
    "SUITE",
    "environment",
    "load",
]

# --------------------------------------------------------------------------------------------------
# the dm_control task


class ReachTask(base.Task):
    """Move the hand from the test's start posture to within ``success_radius`` of its goal, by the
    rules of ``EpisodeRules`` (module docstring). After an episode: ``outcome``, ``steps``,
    ``postures`` and ``hands`` (the trajectory, row 0 the start), ``distance``, ``min_distance``.
    """

    def __init__(self, test: ReachTest, plant_mode: str = "kinematic", max_steps: int = DEFAULT_MAX_STEPS,
                 success_radius: float | None = None, max_action_deg: float = MAX_ACTION_DEG,
                 locked_joints=(), random=None, time_limit_s: float = DEFAULT_TIME_LIMIT_S):
        if plant_mode not in PLANT_MODES:
            raise ValueError(f"plant_mode must be one of {PLANT_MODES}, got {plant_mode!r}")
        if not isinstance(test, ReachTest):
            raise TypeError(f"test must be a ReachTest, got {type(test).__name__}")
        EpisodeRules(0.0 if success_radius is None else success_radius, max_steps, max_action_deg,
                     control_period=1.0 if plant_mode == "continuous" else None, time_limit_s=time_limit_s)  # checks
        self.time_limit_s = float(time_limit_s)
        self.test = test
        self.plant_mode = plant_mode
        self.max_steps = int(max_steps)
        #: None until the first episode: then the arm's default (``success_radius(arm)``)
        self.success_radius = None if success_radius is None else float(success_radius)
        self.max_action_deg = float(max_action_deg)
        self.locked_joints = tuple(locked_joints or ())  # names or indices; indices once the arm is known
        self._goal = np.asarray(test.goal, dtype=float)[None]
        self._episodes = None
        self.postures, self.hands = [], []
        self._moved = False
        super().__init__(random=random)

    # the episode's state, as the rules keep it
    @property
    def outcome(self) -> str:
        return "" if self._episodes is None else self._episodes.outcome[0]

    @property
    def steps(self) -> int:
        return 0 if self._episodes is None else int(self._episodes.steps[0])

    @property
    def distance(self) -> float:
        return math.inf if self._episodes is None else float(self._episodes.distance[0])

    @property
    def min_distance(self) -> float:
        return math.inf if self._episodes is None else float(self._episodes.min_distance[0])

    def initialize_episode(self, physics: ArmPhysics):
        check_test(self.test, physics.spec)
        if self.success_radius is None:
            self.success_radius = success_radius(physics)
        locked = locked_joint_indices(self.locked_joints, physics.spec)
        continuous = self.plant_mode == "continuous"
        physics.moved_by_task = not continuous  # the continuous plant: dm_control's steps are MuJoCo's
        physics.set_posture(self.test.start)
        physics.set_target(self.test.goal)
        rules = EpisodeRules(self.success_radius, self.max_steps, self.max_action_deg, locked,
                             control_period=physics.control_period if continuous else None,
                             time_limit_s=self.time_limit_s)
        self._episodes = Episodes(rules, self._goal)
        self.postures, self.hands = [physics.posture()], [physics.hand_position()]
        self._episodes.begin(self.hands[0][None])
        self._episodes.stop(unreachable_rows(physics, self._episodes, [self.test.start]), "unreachable")
        self._moved = False
        super().initialize_episode(physics)

    def action_spec(self, physics):
        m = self.max_action_deg
        return specs.BoundedArray(shape=(physics.spec.n_joints,), dtype=np.float64, minimum=-m, maximum=m,
                                  name="joint_change_deg")

    def before_step(self, action, physics: ArmPhysics):
        change = finite_vector(action, physics.spec.n_joints, "action")
        self._moved = False
        if self.outcome:  # decided at the start (at its goal, or unreachable) or at the last step
            return
        rows, change = self._episodes.actions(np.zeros(1, np.int64), change[None])
        if not rows.size:
            return
        self._before = physics.posture()
        if self.plant_mode == "continuous":
            physics.begin_period(change[0])  # the environment's physics steps are the period's
        else:
            physics.move(change[0], self.plant_mode)
        self._moved = True

    def after_step(self, physics: ArmPhysics):
        if self._moved:
            self.postures.append(physics.posture())
            self.hands.append(physics.hand_position())
            speeds = physics.joint_speeds()[None] if self.plant_mode == "continuous" else None
            self._episodes.moved(np.zeros(1, np.int64), self._before[None], self.postures[-1][None],
                                 self.hands[-1][None], speeds)
            self._moved = False
        super().after_step(physics)

    def timing(self, physics: ArmPhysics) -> dict:
        """The continuous plant's record entries of the episode (``Episodes.timing``; the effort where
        the arm is driven through torque motors); {} in the other plant modes."""
        if self._episodes is None or self.plant_mode != "continuous":
            return {}
        out = self._episodes.timing(0)
        out["effort"] = physics.effort if physics.drive.counts_effort else None
        return out

    def get_observation(self, physics: ArmPhysics):
        obs = collections.OrderedDict()
        obs["posture"] = physics.posture()
        obs["hand"] = physics.hand_position()
        obs["target"] = physics.target_position()
        obs["to_target"] = physics.hand_to_target()
        if self.plant_mode == "continuous":
            obs["joint_speeds"] = physics.joint_speeds()
        return obs

    def get_reward(self, physics):
        return float(rewards.tolerance(self.distance, bounds=(0.0, self.success_radius)))

    def get_termination(self, physics):
        if self.outcome == "timeout":
            return 1.0
        if self.outcome:
            return 0.0
        return None


# --------------------------------------------------------------------------------------------------
# the environments


def environment(test: ReachTest | int | None = None, plant_mode: str = "kinematic",
                max_steps: int = DEFAULT_MAX_STEPS, success_radius: float | None = None,
                physics: ArmPhysics | None = None, arm: str | os.PathLike | None = None,
                locked_joints: JointRefs = (), random: int | np.random.RandomState | None = None,
                environment_kwargs: dict | None = None, control_rate: float = DEFAULT_CONTROL_RATE_HZ,
                time_limit_s: float = DEFAULT_TIME_LIMIT_S) -> control.Environment:
    """The reaching environment of one test of an arm (``arm``: an MJCF path; None: the paper's).

    ``test``: a ReachTest, or an index into the arm's ``suite_tests(DEFAULT_TEST_BORDER)``, or None
    for its first. ``plant_mode``: 'kinematic' or 'dynamic' (``ArmPhysics.move``); either way one
    environment step is one control step. ``physics``: reuse one (e.g. across the tests of a suite;
    it is the arm then). ``success_radius``: default the arm's. ``locked_joints``: joint names or
    indices the task never moves (goals they put out of reach end 'unreachable'). The continuous plant
    (``plant_mode='continuous'``): one environment step is one control period at ``control_rate`` Hz
    (the physics' steps of it, ``ArmPhysics.set_control_rate``), and ``time_limit_s`` the time limit.

    Parameters
    ----------
    test : ReachTest | int | None, optional
        The test, or an index into the arm's suite; None: its first.
    plant_mode : str, default 'kinematic'
        'kinematic', 'dynamic' or 'continuous'.
    max_steps : int, default 1000
        The step budget (``DEFAULT_MAX_STEPS``).
    success_radius : float, optional
        None: the arm's.
    physics : ArmPhysics, optional
        A physics to reuse (it is the arm then).
    arm : str | os.PathLike, optional
        The arm's MJCF file without ``physics``; None: the paper's arm.
    locked_joints : JointRefs, default ()
        Joint names or indices the task never moves.
    random : int | numpy.random.RandomState, optional
        dm_control's task random state (``base.Task``).
    environment_kwargs : dict, optional
        Keywords for ``control.Environment``.
    control_rate : float, default 50
        The continuous plant's control rate (Hz).
    time_limit_s : float, default 10
        The continuous plant's time limit (simulated seconds).

    Returns
    -------
    dm_control.rl.control.Environment

    Raises
    ------
    ValueError
        An unknown plant mode or one that cannot drive the arm (``DriveError``), a step budget,
        radius, control rate or time limit out of range, or an unknown or repeated locked joint.
    TypeError
        ``test`` is neither a ReachTest nor an index.
    IndexError
        A test index beyond the arm's suite.
    FileNotFoundError
        No MJCF file at ``arm``.
    ArmFileError
        An MJCF file whose arm cannot be read (a ValueError).
    """
    physics = physics if physics is not None else load_physics(paper_arm.MODEL_PATH if arm is None else arm)
    kwargs = dict(environment_kwargs or {})
    if plant_mode == "continuous":
        physics.check_plant(plant_mode)
        physics.set_control_rate(control_rate)
        kwargs.setdefault("n_sub_steps", physics.period_steps)
    if test is None or isinstance(test, (int, np.integer)):
        paper = paper_arm.is_paper_arm(physics.spec)
        test = suite_tests(DEFAULT_TEST_BORDER, None if paper else physics)[int(test or 0)]
    task = ReachTask(test, plant_mode=plant_mode, max_steps=max_steps, success_radius=success_radius,
                     locked_joints=locked_joints, random=random, time_limit_s=time_limit_s)
    return control.Environment(physics, task, **kwargs)


#: The shipped arms' tasks, one per arm, named as ``--arm`` names them (``planar``, ``4dof``, ``7dof``).
SUITE = containers.TaggedTasks()


def _shipped_arm_task(name: str, file_name: str):
    def task(test: ReachTest | int | None = None, **kwargs) -> control.Environment:
        return environment(test, arm=model_path(file_name), **kwargs)
    task.__name__ = task.__qualname__ = name
    task.__doc__ = (f"``environment`` on models/{file_name} (a test index: into its suite at test border "
                    f"{DEFAULT_TEST_BORDER}).")
    return task


for _name, _file in SHIPPED_ARMS.items():
    SUITE.add("paper" if _name == "planar" else "3d")(_shipped_arm_task(_name, _file))


def load(task_name: str, **kwargs) -> control.Environment:
    """Like ``dm_control.suite.load``: the environment of a registered task (``SUITE``), keyword
    arguments passed on (``test``, ``plant_mode``, ...).

    Parameters
    ----------
    task_name : str
        A task of ``SUITE`` (``planar``, ``4dof``, ``7dof``).
    **kwargs
        ``environment``'s keywords (``arm`` aside).

    Returns
    -------
    dm_control.rl.control.Environment

    Raises
    ------
    ValueError
        An unknown task name (and what ``environment`` refuses).
    """
    if task_name not in SUITE:
        raise ValueError(f"unknown task {task_name!r}; known: {sorted(SUITE)}")
    return SUITE[task_name](**kwargs)

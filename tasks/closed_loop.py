"""The closed reaching loop (paper section 4, SPEC section 3): a method's controller steers the arm
through the reaching task, test after test or many side by side.

Per step: take the local maps at the current posture (``tasks.feeds``: a learned model's match set,
or the plant's true Jacobian: what the method needs), let the controller turn them into a joint
command of 1.8 degrees (``control.inverse``), apply it. The rules of an episode (start, goal, action
limits, success radius, outcomes) are ``tasks.reaching.EpisodeRules``, applied by
``tasks.reaching.Episodes`` in both engines; every outcome is a record
(``tasks.results.make_record``), never an exception.

Two engines give the same records, bit for bit (tested):

- ``run_episode`` (the sequential engine): a plain dm_env loop over ``tasks.reaching.environment``;
  any method, plant mode and controller;
- ``run_batched``: many tests side by side, each step one call to the feed's ``batch`` for all
  running tests (the true Jacobian's: ``TrueFeed.at_angles``), one to ``Controller.commands`` and
  one to ``Plant.step_many``, so the per-call overhead is paid once per step, not once per test; for
  a kinematic plant and a controller with batched commands: every method of ``tasks.methods``
  (the built-in controllers in one compiled loop over the tests; mink, the planners and the direct
  inverse one call per test, each test with its own state, ``Controller.commands_each``).

A controller is built by ``build_controller``: the method's factory (``tasks.methods``) on the arm's
``control.context.ArmContext`` (``arm_context``). ``run_suite`` runs a list of tests with one method
and picks the engine.
"""

from __future__ import annotations

import logging
import sys
import time
from typing import IO, Any, Callable, Iterator, Sequence

import mujoco
import numpy as np

from control.context import ArmContext
from control.inverse import Controller, NoLocalModel
from control.methods import Method
from tasks import paper_arm, reaching
from tasks.episodes import DEFAULT_MAX_STEPS, DEFAULT_TIME_LIMIT_S, EpisodeRules, Episodes, unreachable_rows
from tasks.feeds import Feed, TrueFeed, feed_for
from tasks.fleet import ArmFleet
from tasks.learned.base import ArmModel
from tasks.methods import get_method
from tasks.physics import (
    ArmLike,
    ArmPhysics,
    JointRefs,
    TrueKinematics,
    control_ranges,
    load_physics,
    true_kinematics,
)
from tasks.plant import Plant
from tasks.plant_modes import DEFAULT_CONTROL_RATE_HZ, PLANT_MODES
from tasks.reach_tests import ReachTest
from tasks.results import SuiteSummary, format_table, make_record

__all__ = ["ENGINES", "arm_context", "build_controller", "continuous_options", "drive_bandwidth", "check_model_arm",
           "run_episode", "run_test", "run_batched", "run_suite", "BATCH", "TRAJECTORY_KEYS", "APPROACH_TIME_S",
           "DRIVE_TIME_CONSTANTS"]

log = logging.getLogger(__name__)

#: How ``run_suite`` runs the tests: 'auto' picks 'batched' where it applies, else 'sequential'.
ENGINES = ("auto", "batched", "sequential")
#: Tests the batched engine runs side by side at most (``run_suite``'s ``block``).
BATCH = 2048
#: The record entries ``trajectories=False`` leaves out.
TRAJECTORY_KEYS = ("postures", "hand_path")
#: The continuous plant's controllers close the distance to the goal with this time constant (s)
#: once a full step would pass it, or with this many of the drive's own where that is longer
#: (``continuous_options``).
APPROACH_TIME_S = 0.1
DRIVE_TIME_CONSTANTS = 4.0


def arm_context(physics: ArmPhysics, locked_joints: JointRefs = (), success_radius: float | None = None) -> ArmContext:
    """The ``ArmContext`` of the arm of ``physics``: its joints, the ranges the controllers use
    (``control_ranges``), the damping its file asks for, the joints locked, the success radius
    (default the arm's) and its true kinematics (on a private physics of the arm, so that a method
    asking them never moves the episode's).

    Parameters
    ----------
    physics : ArmPhysics
        The arm.
    locked_joints : JointRefs, default ()
        Joint names or indices the controllers never move.
    success_radius : float, optional
        None: the arm's.

    Returns
    -------
    ArmContext

    Raises
    ------
    ValueError
        An unknown or repeated locked joint, every joint locked, or a radius that is not positive.
    """
    spec = physics.spec
    kinematics = (true_kinematics(spec) if spec.digest  # one per arm (file and choices), cached
                  else TrueKinematics(physics.copy(share_model=True)))  # a model built in memory
    return ArmContext(spec.joint_names, control_ranges(physics), spec.hand_dims, spec.reach,
                      reaching.success_radius_or_default(success_radius, physics), spec.controller_damping,
                      reaching.locked_joint_indices(locked_joints, spec), kinematics)


def build_controller(method: Method, context: ArmContext, model: Any = None, options: dict | None = None) -> Controller:
    """``method``'s controller for the arm of ``context`` (``Method.build``).

    Parameters
    ----------
    method : Method
        The method (``tasks.methods.get_method``).
    context : ArmContext
        The arm (``arm_context``).
    model : Any, optional
        The learned model a method on one needs (None for the true Jacobian's).
    options : dict, optional
        The method's options (``Method.options``).

    Returns
    -------
    Controller

    Raises
    ------
    TypeError
        ``context`` is not an ``ArmContext``.
    ValueError
        An option the method does not take, or a bad value.
    """
    return method.build(context, model, **(options or {}))


def continuous_options(method: Method, control_period: float, options: dict | None = None,
                       bandwidth: float | None = None) -> dict:
    """The method's options for the continuous plant: ``approach`` = the control period over the
    approach's time constant (0.2 at 50 Hz), so the arm slows down near the goal and comes to rest
    there (``control.inverse.Controller``), unless ``options`` give one (None: full steps, the
    paper's). The time constant: ``APPROACH_TIME_S``, or ``DRIVE_TIME_CONSTANTS`` of the arm's
    drive where that is longer (``bandwidth``, rad/s: ``tasks.drive.Drive.bandwidth``), so the
    outer loop stays slower than the one that moves the arm (Gymnasium's pusher: 25 rad/s, 0.16 s;
    approach 0.2 left it circling the goal in 39 of 100 tests).

    Parameters
    ----------
    method : Method
        The method (only one with an ``approach`` option gets one).
    control_period : float
        Seconds per control step.
    options : dict, optional
        The options given (copied, not changed).
    bandwidth : float, optional
        The arm's drive's bandwidth (rad/s); None: ``APPROACH_TIME_S`` alone.

    Returns
    -------
    dict
        ``options`` with ``approach`` added where the method takes it and none was given.
    """
    options = dict(options or {})
    if "approach" in method.options and "approach" not in options:
        tau = APPROACH_TIME_S if bandwidth is None else max(APPROACH_TIME_S, DRIVE_TIME_CONSTANTS / bandwidth)
        options["approach"] = min(1.0, control_period / tau)
    return options


def drive_bandwidth(physics: ArmPhysics) -> float:
    """The arm's drive's bandwidth at its file's reference posture (``tasks.drive.Drive.bandwidth``).

    Parameters
    ----------
    physics : ArmPhysics
        An arm that has a drive (servos or motors).

    Returns
    -------
    float
        rad/s.
    """
    m = physics.model.ptr
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    return physics.drive.bandwidth(m, data)


def check_model_arm(model: Any, physics: ArmPhysics) -> None:
    """ValueError unless a learned model was trained on an arm with this arm's joints, ranges and
    hand space (a stand-in ``Feed`` is not checked).

    Parameters
    ----------
    model : Any
        A learned model (``ArmModel``) or anything else (not checked).
    physics : ArmPhysics
        The arm.

    Raises
    ------
    ValueError
        The model was trained on another arm.
    """
    if isinstance(model, ArmModel):
        model.check_arm(physics.spec)


def run_episode(env: Any, feed: Feed, controller: Controller,
                observe: Callable[[dict, dict], None] | None = None) -> dict:
    """Runs one episode of a reaching environment (``tasks.reaching.environment``) in a plain dm_env
    loop; returns its record. The agent: the feed's local maps at the observed posture, the
    controller's command toward the observed target. The controller is ``reset()`` first.
    ``observe(before, after)``, where given, sees the observations before and after every step taken
    (how an agent learns while acting: ``tasks.adapt``).

    Parameters
    ----------
    env : Any
        A reaching environment (``tasks.reaching.environment``).
    feed : Feed
        The local maps (``tasks.feeds.feed_for``).
    controller : Controller
        The method's controller.
    observe : callable, optional
        ``observe(before, after)`` after every step.

    Returns
    -------
    dict
        The episode's record (``tasks.results.make_record``; an empty population: 'no_model').
    """
    task = env.task
    controller.reset()
    ts = env.reset()
    outcome = None
    while not ts.last():
        obs = ts.observation
        try:
            J, num, fit = feed.at(obs["posture"], obs["hand"], obs["target"])
            u = controller(J, num, fit, obs["posture"], obs["hand"], obs["target"])
        except NoLocalModel:
            outcome = "no_model"
            break
        ts = env.step(u)
        if observe is not None:
            observe(obs, ts.observation)
    record = make_record(task.test, outcome or task.outcome, task.steps, task.distance, task.min_distance,
                         np.array(task.postures), np.array(task.hands), task.success_radius)
    record.update(task.timing(env.physics))
    info = controller.episode_info()
    if info is not None:  # a planner's cost of the episode (planning time, plans)
        record["controller"] = info
    return record


def run_test(model: Any, test: ReachTest, method: str, plant_mode: str = "kinematic",
             max_steps: int = DEFAULT_MAX_STEPS, radius: float | None = None, *,
             controller: Controller | None = None, physics: ArmPhysics | None = None,
             arm: ArmLike = None, locked_joints: JointRefs = (), controller_kwargs: dict | None = None) -> dict:
    """Runs one test in the closed loop (``run_episode`` on ``reaching.environment(test, ...)``);
    returns its record. ``model``: the learned model (ignored, may be None, for a method on the true
    Jacobian). ``arm``: the arm's MJCF (default the paper's); ``radius``: default the arm's success
    radius. ``controller`` and ``physics`` may be passed in to reuse them across tests.

    Parameters
    ----------
    model : Any
        The learned model (or a ``Feed``); None for a method on the true Jacobian.
    test : ReachTest
        The test.
    method : str
        A name of ``tasks.methods.METHODS``.
    plant_mode : str, default 'kinematic'
        'kinematic', 'dynamic' or 'continuous'.
    max_steps : int, default 1000
        The step budget.
    radius : float, optional
        The success radius; None: the arm's.
    controller : Controller, optional
        A controller to reuse; None: built for the method.
    physics : ArmPhysics, optional
        A physics to reuse (it is the arm then).
    arm : ArmLike, optional
        The arm without ``physics``; None: the paper's arm.
    locked_joints : JointRefs, default ()
        Joint names or indices neither the task nor the controller moves.
    controller_kwargs : dict, optional
        The method's options, where the controller is built.

    Returns
    -------
    dict
        The test's record (``tasks.results.make_record``).

    Raises
    ------
    ValueError
        An unknown method or plant mode, a step budget or radius out of range, a method on a
        learned model without one (or with one of the other kind), a bad locked joint or option.
    TypeError
        ``test`` is not a ``ReachTest``, or a model of neither of the testbed's kinds.
    FileNotFoundError
        No MJCF file at ``arm``.
    ArmFileError
        An MJCF file whose arm cannot be read (a ValueError).
    """
    m = get_method(method)
    if not isinstance(test, ReachTest):
        raise TypeError(f"test must be a ReachTest, got {type(test).__name__}")
    EpisodeRules(0.0 if radius is None else radius, max_steps)  # checks them before any work
    physics = physics if physics is not None else load_physics(arm or paper_arm.MODEL_PATH)
    context = arm_context(physics, locked_joints, radius)
    feed = feed_for(m, model, physics, context.kinematics)
    controller = controller if controller is not None else build_controller(m, context, model, controller_kwargs)
    env = reaching.environment(test, plant_mode=plant_mode, max_steps=max_steps, success_radius=radius,
                               physics=physics, locked_joints=locked_joints)
    return run_episode(env, feed, controller)


def run_batched(feed: Feed, tests: Sequence[ReachTest], controller: Controller, plant: Plant | ArmPhysics,
                rules: EpisodeRules) -> list[dict]:
    """The tests side by side, step by step, under ``rules`` (module docstring); ``plant``: a
    kinematic ``Plant``, or for the continuous plant the ``ArmPhysics`` (at its control rate) each
    test gets a copy of (``tasks.fleet.ArmFleet``); ``controller`` must have batched commands. Same
    records as ``run_episode``, bit for bit (what a controller adds, ``episode_info``, included; its
    timings aside): each test's arithmetic is the same, only the order in which tests take their
    steps differs. A ``TrueFeed`` is asked at the joint angles the kinematic plant holds (radians,
    ``at_angles``), as the sequential engine asks it at its physics' own.

    Parameters
    ----------
    feed : Feed
        The local maps (``tasks.feeds.feed_for``).
    tests : Sequence[ReachTest]
        The tests, side by side.
    controller : Controller
        A controller with batched commands.
    plant : Plant | ArmPhysics
        A kinematic ``Plant``, or the continuous plant's ``ArmPhysics``.
    rules : EpisodeRules
        The rules of every episode.

    Returns
    -------
    list of dict
        One record per test, in their order.

    Raises
    ------
    TypeError
        A test that is not a ``ReachTest``, or ``rules`` not an ``EpisodeRules``.
    ValueError
        A test that does not fit the arm (``check_test``).
    """
    return list(_batched_records(feed, tests, controller, plant, rules))


def _batched_records(feed: Feed, tests: Sequence[ReachTest], controller: Controller, plant: Plant | ArmPhysics,
                     rules: EpisodeRules) -> Iterator[dict]:
    """``run_batched``'s records, each made when it is taken (the trajectories stay in the block's
    arrays until then, so that a block's records never exist all at once)."""
    tests = list(tests)
    if not all(isinstance(t, ReachTest) for t in tests):
        raise TypeError("tests must be ReachTest objects")
    if not isinstance(rules, EpisodeRules):
        raise TypeError(f"rules must be an EpisodeRules, got {type(rules).__name__}")
    continuous = isinstance(plant, ArmPhysics)
    physics = plant if continuous else plant.physics
    spec = physics.spec
    for t in tests:
        reaching.check_test(t, spec)
    n = len(tests)
    goals = np.array([np.asarray(t.goal, dtype=float) for t in tests]).reshape(n, spec.hand_dims)
    room = min(rules.max_steps, 255) + 1  # trajectory rows kept; doubled when a test runs longer
    P = np.zeros((n, room, spec.n_joints))
    H = np.zeros((n, room, spec.hand_dims))
    angles = np.zeros((n, spec.n_joints))  # radians, as MuJoCo holds them (the kinematic plant's)
    if continuous:
        fleet = ArmFleet(physics, n)
        P[:, 0], H[:, 0] = fleet.reset([t.start for t in tests], goals)
    else:
        for i, t in enumerate(tests):
            P[i, 0], H[i, 0] = plant.reset(t.start)
            angles[i] = physics.joint_angles()
    posture, hand = P[:, 0].copy(), H[:, 0].copy()
    episodes = Episodes(rules, goals)
    episodes.begin(hand)
    episodes.stop(unreachable_rows(physics, episodes, [t.start for t in tests]), "unreachable")
    controller.reset_episodes(n)
    true_maps = isinstance(feed, TrueFeed)
    active = episodes.running()
    k = 0  # every running test has taken k steps
    while active.size:
        if true_maps:
            J, num, fit, offsets = feed.at_angles(angles[active])
        else:
            J, num, fit, offsets = feed.batch(posture[active], hand[active], goals[active])
        u, has_model = controller.commands(J, num, fit, offsets, posture[active], hand[active], goals[active],
                                           episodes=active)
        episodes.stop(active[~has_model], "no_model")
        idx, u = episodes.actions(active[has_model], u[has_model])
        if continuous:
            (new_posture, new_hand, speeds), new_angles = fleet.step(idx, u), None
        else:
            (new_posture, new_hand, new_angles), speeds = plant.step_many(posture[idx], u, angles=True), None
        k += 1
        if k == P.shape[1]:
            P = np.concatenate([P, np.zeros_like(P)], axis=1)
            H = np.concatenate([H, np.zeros_like(H)], axis=1)
        episodes.moved(idx, posture[idx], new_posture, new_hand, speeds)
        posture[idx], hand[idx] = new_posture, new_hand
        if not continuous:
            angles[idx] = new_angles
        P[idx, k], H[idx, k] = new_posture, new_hand
        active = idx[episodes.outcome[idx] == ""]
    steps = episodes.steps
    for i, t in enumerate(tests):
        record = make_record(t, episodes.outcome[i], steps[i], episodes.distance[i], episodes.min_distance[i],
                             P[i, :steps[i] + 1], H[i, :steps[i] + 1], rules.success_radius)
        if continuous:
            record.update(episodes.timing(i), effort=fleet.effort(i))
        info = controller.episode_info(i)
        if info is not None:  # as run_episode adds it
            record["controller"] = info
        yield record


def _without_trajectory(record: dict) -> dict:
    for key in TRAJECTORY_KEYS:
        record.pop(key, None)
    return record


def run_suite(model: Any, method: str, tests: Sequence[ReachTest], plant_mode: str = "kinematic",
              max_steps: int = DEFAULT_MAX_STEPS,
              radius: float | None = None, controller_kwargs: dict | None = None,
              stream: IO[str] | None = None, verbose: bool = False,
              title: str | None = None, engine: str = "auto", trajectories: bool = True,
              progress: bool = False, block: int | None = None, arm: ArmLike = None,
              locked_joints: JointRefs = (), control_rate: float = DEFAULT_CONTROL_RATE_HZ,
              time_limit_s: float = DEFAULT_TIME_LIMIT_S,
              sink: Callable[[dict], None] | None = None) -> tuple[dict, list[dict]]:
    """Runs every test with one method (one controller, one MuJoCo physics); returns (summary, records).

    Parameters
    ----------
    model : ArmForwardModel, ArmInverseModel, Feed or None
        The learned model the method needs (None for a method on the true Jacobian); it must have
        been trained on an arm of the same joints (``check_model_arm``).
    method : str
        A name of ``tasks.methods.METHODS``.
    tests : sequence of ReachTest
    plant_mode : {'kinematic', 'dynamic', 'continuous'}
    max_steps : int
        The step budget of each test (the continuous plant: ``time_limit_s``).
    radius : float, optional
        The success radius, default the arm's (``reaching.success_radius``).
    controller_kwargs : dict, optional
        The method's options (``Method.options``).
    stream : text file, optional
        Receives the table of ``format_table`` (one row per test only with ``verbose``).
    verbose : bool
        The table has a row per test.
    title : str, optional
        The table's title.
    engine : {'auto', 'batched', 'sequential'}
        'sequential' runs ``run_episode`` test after test; 'batched' runs them side by side
        (``run_batched``: same records, a fraction of the time); 'auto' takes 'batched' where it
        applies (a kinematic plant and a controller with batched commands: every method of
        ``tasks.methods``).
    trajectories : bool
        False leaves the joint and hand trajectories out of the records.
    progress : bool
        A progress bar (tests done) on stderr.
    block : int, optional
        The batched engine takes the tests in blocks of this many side by side (default ``BATCH``),
        so its trajectory buffers stay bounded (2048 tests of up to 1000 steps: at most 84 MB).
    arm : path-like or None
        The arm's MJCF file (default the paper's arm).
    locked_joints : joint names or indices
        Joints neither the task nor the controller moves; goals out of reach without them end
        'unreachable'.
    control_rate, time_limit_s : float
        The continuous plant's control rate (Hz) and time limit (simulated seconds). Its controllers
        slow down near the goal (``approach``, ``continuous_options``) unless the options say otherwise.
    sink : callable, optional
        Receives each record as soon as it is made, in the order of the tests (a
        ``tasks.results.ResultsWriter``'s ``add``); the records are then not kept (``records`` is
        empty), so a run of any number of tests holds one block's records at most. The summary is
        the same.

    Returns
    -------
    summary : dict
        method, n_tests, n_success, n_failed, success_rate, mean_path_efficiency (over the successful
        tests), mean_steps, mean_steps_success, outcomes (count per outcome), wall_time_s.
    records : list of dict
        One per test (``tasks.results.make_record``).

    Raises
    ------
    ValueError
        No tests, an unknown method, engine or plant mode, a step budget, radius or time limit out
        of range, tests of another arm, a plant mode that cannot drive the arm (``DriveError``), a
        method on a learned model without one (or with one of the other kind or arm), engine
        'batched' where it does not apply, ``block`` < 1, or an option the method does not take.
    TypeError
        A model of neither of the testbed's kinds.
    FileNotFoundError
        No MJCF file at ``arm``.
    ArmFileError
        An MJCF file whose arm cannot be read (a ValueError).
    """
    m = get_method(method)
    tests = tests if isinstance(tests, Sequence) else list(tests)
    if not len(tests):
        raise ValueError("run_suite needs at least one test")
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    if plant_mode not in PLANT_MODES:
        raise ValueError(f"plant_mode must be one of {PLANT_MODES}, got {plant_mode!r}")
    continuous = plant_mode == "continuous"
    EpisodeRules(0.0 if radius is None else radius, max_steps, control_period=1.0 if continuous else None,
                 time_limit_s=time_limit_s)  # checks them before any work
    physics = load_physics(arm or paper_arm.MODEL_PATH)
    reaching.check_tests(tests, physics.spec)
    if plant_mode != "kinematic":
        physics.check_plant(plant_mode)
    if continuous:
        physics.set_control_rate(control_rate)
    context = arm_context(physics, locked_joints, radius)
    rules = EpisodeRules(context.success_radius, max_steps, locked=context.locked_joints,
                         control_period=physics.control_period if continuous else None, time_limit_s=time_limit_s)
    feed = feed_for(m, model, physics, context.kinematics)  # fail before the first test, not inside it
    if m.needs_model:
        check_model_arm(model, physics)
    options = (continuous_options(m, physics.control_period, controller_kwargs, drive_bandwidth(physics)) if continuous
               else controller_kwargs)
    controller = build_controller(m, context, model, options)
    # the continuous plant's fleet steps episodes of a learned forward model; the true kinematics
    # of a moving arm are asked of the physics itself, test after test (the sequential engine)
    batched = controller.batched and (plant_mode == "kinematic" or (continuous and m.model_kind == "forward"))
    if engine == "batched" and not batched:
        raise ValueError("engine 'batched' needs a kinematic plant and a controller with batched commands (every "
                         "method's), or the continuous plant and a method on a learned forward model (got plant mode "
                         f"{plant_mode!r}, {type(controller).__name__}{'' if controller.batched else ' without them'})")
    block = BATCH if block is None else int(block)
    if block < 1:
        raise ValueError(f"block must be >= 1, got {block}")
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(tests), unit="test", desc=m.name, file=sys.stderr, smoothing=0.1)
    t0 = time.perf_counter()
    records, rows, summaries = [], [], SuiteSummary()

    def take(r):
        r = r if trajectories else _without_trajectory(r)
        summaries.add(r)
        if sink is None:
            records.append(r)
        else:
            sink(r)
            if verbose:  # the table's rows, without the trajectories
                rows.append({k: v for k, v in r.items() if k not in TRAJECTORY_KEYS})
        if bar is not None:
            bar.update(1)
    try:
        if batched and engine != "sequential":
            plant = physics if continuous else Plant("kinematic", physics)
            for b0 in range(0, len(tests), block):
                for r in _batched_records(feed, tests[b0:b0 + block], controller, plant, rules):
                    take(r)
        else:
            for t in tests:
                take(run_episode(reaching.environment(t, plant_mode=plant_mode, max_steps=max_steps,
                                                      success_radius=context.success_radius, physics=physics,
                                                      locked_joints=context.locked_joints, control_rate=control_rate,
                                                      time_limit_s=time_limit_s),
                                 feed, controller))
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    summary = {**summaries.summary(m.name, wall), **summaries.planning()}
    planning = "planning_s" in summary
    log.info("%s: %d/%d reached, path efficiency %s, %.1f s", m.name, summary["n_success"], summary["n_tests"],
             "-" if summary["mean_path_efficiency"] is None else f"{summary['mean_path_efficiency']:.4f}", wall)
    if stream is not None:
        stream.write(format_table([summary], (rows or records) if verbose else None, title=title) + "\n")
        if planning:
            stream.write(f"planning per test: mean {summary['planning_s']['mean']:.3f} s, max "
                         f"{summary['planning_s']['max']:.3f} s; {summary['detours']} of {summary['n_tests']} tests "
                         f"took a planned detour\n")
        stream.flush()
    return summary, records

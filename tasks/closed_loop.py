"""The closed reaching loop (paper section 4, SPEC section 3): a method's controller steers the arm
through the reaching task, test after test or many side by side.

Per step: take the local Jacobians at the current posture (a learned model's match set,
``model.jacobians(posture_deg)``, or the plant's true Jacobian: what the method needs, as
``control.methods`` says), let the controller turn them into a joint command of 1.8 degrees
(``control.inverse``), apply it. The rules of an episode (start, goal, action limits, success radius,
outcomes, what a kinematic or dynamic step is) are those of ``tasks.reaching.ReachTask``; every
outcome is a record (``tasks.results.make_record``), never an exception.

Two engines give the same records, bit for bit (tested):

- ``run_episode``: a plain dm_env loop over ``tasks.reaching.load(...)``; any method, plant mode
  and controller;
- ``reach_lockstep``: many tests side by side, each step one call to ``model.jacobians_batch`` for
  all running tests, one to ``Controller.commands`` and one to ``ArmPhysics.place_many``, so the
  per-call overhead is paid once per step, not once per test. It applies the task's rules through
  the same functions (``reaching.decide_outcomes``, ``reaching.hand_distances``), for a kinematic
  plant, a learned model with ``jacobians_batch`` and a controller with batched commands.

``run_suite`` runs a list of tests with one method and picks the engine.
"""

from __future__ import annotations

import inspect
import logging
import math
import sys
import time
from typing import IO, Any, Callable, Protocol, Sequence

import numpy as np

from control.inverse import Controller, NoLocalModel
from control.methods import Method, get_method
from tasks import arm as arm_model, reaching
from tasks.reaching import DEFAULT_MAX_STEPS, STILL_DEG, ReachTest
from tasks.results import format_table, make_record, summarise_records

__all__ = ["ENGINES", "TrueJacobian", "InverseMaps", "jacobian_source", "arm_controller", "check_model_arm", "run_episode",
           "reach", "reach_lockstep", "run_suite"]

log = logging.getLogger(__name__)

ENGINES = ("auto", "lockstep", "sequential")


class JacobianSource(Protocol):
    """What the loop needs of a model (an ``ArmForwardModel`` is one)."""

    def jacobians(self, posture_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J (M, d, n) per radian, numerosity (M,), fitness (M,)) at a posture in degrees."""


class TrueJacobian:
    """The plant's true Jacobian (MuJoCo's ``mj_jacSite`` of the hand) as a one-classifier match set,
    read from ``physics`` at its current posture."""

    _one = np.ones(1)

    def __init__(self, physics: arm_model.ArmPhysics):
        self.physics = physics

    def jacobians(self, posture_deg):
        return self.physics.hand_jacobian()[None], self._one, self._one


class InverseMaps:
    """A learned inverse model's local maps (``ArmInverseModel.inverse_maps``: joint change per hand
    change, (M, n, d)) served where the loop asks for the local models, for the methods fed INVERSE
    maps (``control.methods``)."""

    def __init__(self, model: Any):
        self.model = model

    def jacobians(self, posture_deg):
        return self.model.inverse_maps(posture_deg)

    def maps_toward(self, posture_deg, hand, goal):
        """The maps at a posture for the wanted hand change ``goal - hand`` (a model whose conditions
        see the wanted direction uses it; ``run_episode`` asks this where a source has it)."""
        return self.model.inverse_maps(posture_deg, np.asarray(goal, dtype=float) - np.asarray(hand, dtype=float))


def jacobian_source(method: Method, model: Any, physics: arm_model.ArmPhysics) -> JacobianSource:
    """What ``method`` is fed: ``model`` (checked) for a forward-model method, its inverse maps
    (``InverseMaps``) for an inverse-model one, the true Jacobian of ``physics`` for a true-Jacobian
    one. A model of the other kind is refused by name."""
    if not method.needs_model:
        return TrueJacobian(physics)
    if model is None:
        raise ValueError(f"method {method.name!r} needs a model (only methods on the true Jacobian, "
                         f"e.g. 'oracle', run without one)")
    kind = getattr(model, "KIND", None)
    if kind is not None and kind != method.model_kind:
        article = {"forward": "a", "inverse": "an"}
        raise ValueError(f"method {method.name!r} needs {article[method.model_kind]} {method.model_kind} model, "
                         f"got {article.get(kind, 'a')} {kind} model "
                         + ("(train one with 'xcsf-arm train --inverse')" if method.model_kind == "inverse"
                            else "(train one with 'xcsf-arm train'; an inverse model serves 'inverse-xcsf' only)"))
    if method.model_kind == "inverse":
        if not callable(getattr(model, "inverse_maps", None)):
            raise TypeError(f"method {method.name!r} needs a model with inverse_maps(posture_deg) (an "
                            f"ArmInverseModel), got {type(model).__name__}")
        return InverseMaps(model)
    if not callable(getattr(model, "jacobians", None)):
        raise TypeError(f"the model must have a jacobians(posture_deg) method (e.g. an ArmForwardModel), "
                        f"got {type(model).__name__}")
    return model


def arm_controller(method: Method, physics: arm_model.ArmPhysics, model: Any = None, **kwargs) -> Controller:
    """``method``'s controller for the arm of ``physics``: the arm's joint ranges go to a controller
    that takes them (``joint_ranges_deg``) unless given, ``arm_model.control_ranges`` (for the paper's arm
    the SPEC constants, the controllers' defaults); so does the damping the arm's file asks for
    (``ArmSpec.controller_damping``), unless given. A method that plans over the whole model
    (``Method.whole_model``) gets ``model`` too."""
    params = inspect.signature(method.controller).parameters
    if method.whole_model:
        kwargs["model"] = model
    if "joint_ranges_deg" in params and "joint_ranges_deg" not in kwargs:
        kwargs["joint_ranges_deg"] = arm_model.control_ranges(physics)
    if "damping" in params and "damping" not in kwargs and physics.spec.controller_damping is not None:
        kwargs["damping"] = physics.spec.controller_damping
    if "arm_path" in params and "arm_path" not in kwargs:
        kwargs["arm_path"] = physics.spec.path
    return method.build(**kwargs)


def check_model_arm(model: Any, physics: arm_model.ArmPhysics) -> None:
    """ValueError unless a learned model (one with ``check_arm``, an ``ArmForwardModel``) was trained
    on an arm with this arm's joints, ranges and hand space."""
    check = getattr(model, "check_arm", None)
    if callable(check):
        check(physics.spec)


def _check_budget(max_steps, radius):
    max_steps = int(max_steps)
    if max_steps < 0:
        raise ValueError(f"max_steps must be >= 0, got {max_steps}")
    if radius is not None and not (math.isfinite(radius) and radius >= 0):
        raise ValueError(f"radius must be a non-negative number, got {radius!r}")
    return max_steps


def run_episode(env: Any, source: JacobianSource, controller: Controller,
                observe: Callable[[dict, dict], None] | None = None) -> dict:
    """Runs one episode of a reaching environment (``tasks.reaching.load``) in a plain dm_env loop;
    returns its record. The agent: the local models at the observed posture (``source``: a model,
    or ``jacobian_source`` of the method), the controller's command toward the observed target.
    The controller is ``reset()`` first. ``observe(before, after)``, where given, sees the
    observations before and after every step taken (how an agent learns while acting:
    ``tasks.adapt``)."""
    task = env.task
    controller.reset()
    ts = env.reset()
    outcome = None
    aim = getattr(source, "maps_toward", None)  # a source whose maps depend on the goal too (InverseMaps)
    while not ts.last():
        obs = ts.observation
        try:
            if aim is None:
                J, num, fit = source.jacobians(obs["posture"])
            else:
                J, num, fit = aim(obs["posture"], obs["hand"], obs["target"])
            u = controller(J, num, fit, obs["posture"], obs["hand"], obs["target"])
        except NoLocalModel:
            outcome = "no_model"
            break
        ts = env.step(u)
        if observe is not None:
            observe(obs, ts.observation)
    record = make_record(task.test, outcome or task.outcome, task.steps, task.distance, task.min_distance,
                         np.array(task.postures), np.array(task.hands), task.success_radius)
    info = getattr(controller, "episode_info", None)
    if callable(info):  # a planner's cost of the episode (planning time, plans); other controllers have none
        record["controller"] = info()
    return record


def reach(model: JacobianSource | None, test: ReachTest, method: str, plant_mode: str = "kinematic",
          max_steps: int = DEFAULT_MAX_STEPS, radius: float | None = None, *,
          controller: Controller | None = None, physics: arm_model.ArmPhysics | None = None,
          arm: arm_model.ArmLike = None, locked_joints: arm_model.JointRefs = (), controller_kwargs: dict | None = None) -> dict:
    """Runs one test in the closed loop (``run_episode`` on ``reaching.load('reach', test, ...)``);
    returns its record. ``model``: anything with ``jacobians(posture_deg)`` (an ``ArmForwardModel``);
    ignored (may be None) for a method on the true Jacobian. ``arm``: the arm's MJCF (default
    the paper's); ``radius``: default the arm's success radius. ``controller`` and ``physics`` may
    be passed in to reuse them across tests (``run_suite`` does)."""
    m = get_method(method)
    if not isinstance(test, ReachTest):
        raise TypeError(f"test must be a ReachTest, got {type(test).__name__}")
    max_steps = _check_budget(max_steps, radius)
    physics = physics if physics is not None else arm_model.load_physics(arm or arm_model.MODEL_PATH)
    source = jacobian_source(m, model, physics)
    controller = controller if controller is not None else arm_controller(m, physics, model,
                                                                           **(controller_kwargs or {}))
    env = reaching.load("reach", test=test, plant_mode=plant_mode, max_steps=max_steps, success_radius=radius,
                        physics=physics, locked_joints=locked_joints)
    return run_episode(env, source, controller)


def reach_lockstep(model: Any, tests: Sequence[ReachTest], controller: Controller, plant: arm_model.Plant,
                   max_steps: int = DEFAULT_MAX_STEPS, radius: float | None = None,
                   locked_joints: arm_model.JointRefs = ()) -> list[dict]:
    """The tests side by side, step by step, under the reaching task's rules (module docstring);
    ``model`` must have ``jacobians_batch(postures) -> (J (S, d, n), numerosity (S,), fitness (S,),
    offsets (tests + 1,))`` and ``plant`` be kinematic. Same records as ``run_episode``, bit for bit:
    each test's arithmetic is the same, only the order in which tests take their steps differs.
    ``radius``: default the arm's; ``locked_joints``: as the task's (never moved; 'unreachable')."""
    tests = list(tests)
    if not all(isinstance(t, ReachTest) for t in tests):
        raise TypeError("tests must be ReachTest objects")
    max_steps = _check_budget(max_steps, radius)
    physics = plant.physics
    spec = physics.spec
    for t in tests:
        reaching.check_test(t, spec)
    radius = reaching.success_radius_or_default(radius, physics)
    locked = list(reaching.locked_joint_indices(locked_joints, spec))
    n = len(tests)
    goals = np.array([np.asarray(t.goal, dtype=float) for t in tests]).reshape(n, spec.hand_dims)
    room = min(max_steps, 255) + 1  # trajectory rows kept; doubled when a test runs longer
    P = np.zeros((n, room, spec.n_joints))
    H = np.zeros((n, room, spec.hand_dims))
    for i, t in enumerate(tests):
        P[i, 0], H[i, 0] = plant.reset(t.start)
    posture, hand = P[:, 0].copy(), H[:, 0].copy()
    steps = np.zeros(n, np.int64)
    still = np.zeros(n, np.int64)
    dist = reaching.hand_distances(hand, goals)
    min_dist = dist.copy()
    outcome = reaching.decide_outcomes(dist, still, steps, radius, max_steps)
    for i in np.flatnonzero(outcome == "") if locked else ():
        if reaching.locked_unreachable(physics, tests[i].start, goals[i], tuple(locked), radius):
            outcome[i] = "unreachable"
    controller.reset()
    active = np.flatnonzero(outcome == "")
    k = 0  # every running test has taken k steps
    while active.size:
        J, num, fit, offsets = model.jacobians_batch(posture[active])
        u, has_model = controller.commands(J, num, fit, offsets, posture[active], hand[active], goals[active])
        if locked:
            u[:, locked] = 0.0  # the task never moves a locked joint
        moving = u.any(axis=1)
        outcome[active[~has_model]] = "no_model"
        outcome[active[has_model & ~moving]] = "stalled"
        go = has_model & moving
        idx, u = active[go], u[go]
        new_posture, new_hand = plant.step_many(posture[idx], u)
        k += 1
        if k == P.shape[1]:
            P = np.concatenate([P, np.zeros_like(P)], axis=1)
            H = np.concatenate([H, np.zeros_like(H)], axis=1)
        steps[idx] = k
        moved = np.max(np.abs(new_posture - posture[idx]), axis=1)
        still[idx] = np.where(moved < STILL_DEG, still[idx] + 1, 0)
        posture[idx], hand[idx] = new_posture, new_hand
        P[idx, k], H[idx, k] = new_posture, new_hand
        d = reaching.hand_distances(new_hand, goals[idx])
        dist[idx] = d
        min_dist[idx] = np.minimum(min_dist[idx], d)
        outcome[idx] = reaching.decide_outcomes(d, still[idx], steps[idx], radius, max_steps)
        active = idx[outcome[idx] == ""]
    return [make_record(t, outcome[i], steps[i], dist[i], min_dist[i], P[i, :steps[i] + 1], H[i, :steps[i] + 1],
                        radius) for i, t in enumerate(tests)]


#: Tests the lockstep engine runs side by side at most (``run_suite``'s ``block``).
LOCKSTEP_BLOCK = 2048
#: The record entries ``trajectories=False`` leaves out.
TRAJECTORY_KEYS = ("postures", "hand_path")


def _without_trajectory(record: dict) -> dict:
    for key in TRAJECTORY_KEYS:
        record.pop(key, None)
    return record


def run_suite(model: JacobianSource | None, method: str, tests: Sequence[ReachTest], plant_mode: str = "kinematic",
              max_steps: int = DEFAULT_MAX_STEPS,
              radius: float | None = None, controller_kwargs: dict | None = None,
              stream: IO[str] | None = None, verbose: bool = False,
              title: str | None = None, engine: str = "auto", trajectories: bool = True,
              progress: bool = False, block: int | None = None, arm: arm_model.ArmLike = None,
              locked_joints: arm_model.JointRefs = ()) -> tuple[dict, list[dict]]:
    """Runs every test with one method (one controller, one MuJoCo physics); returns (summary, records).

    The arm: ``arm`` (an MJCF file of the testbed's convention; default the paper's arm); a
    learned model must have been trained on an arm of the same joints (``check_model_arm``).
    ``radius``: the success radius, default the arm's (``reaching.success_radius``).
    ``locked_joints``: joint names or indices that neither the task nor the controller moves (a
    controller that takes ``locked_joints`` is told); goals out of reach without them end
    'unreachable'.

    ``engine``: 'sequential' runs ``run_episode`` test after test; 'lockstep' runs them side by side
    (``reach_lockstep``: same records, a fraction of the time); 'auto' (default) takes lockstep where
    it applies (kinematic plant, a learned model with ``jacobians_batch``, a controller with batched
    commands) and sequential otherwise.

    Summary: method, n_tests, n_success, n_failed, success_rate, mean_path_efficiency (over the
    successful tests), mean_steps, mean_steps_success, outcomes (count per outcome), wall_time_s.
    With ``stream`` (a text file such as ``sys.stdout``) the table of ``format_table`` is written to
    it (one row per test only with ``verbose``).

    Large runs: the lockstep engine takes the tests in blocks of ``block`` (default
    ``LOCKSTEP_BLOCK``) side by side, so its trajectory buffers stay bounded (a block of 2048 tests
    of up to 1000 steps: at most 84 MB) whatever the number of tests; ``trajectories=False`` leaves
    the joint and hand trajectories out of the records (about 1 kB per test instead of about 0.2 kB
    per step); ``progress=True`` shows a progress bar (tests done) on stderr. Neither changes a
    record otherwise.
    """
    m = get_method(method)
    tests = list(tests)
    if not tests:
        raise ValueError("run_suite needs at least one test")
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    if plant_mode not in arm_model.PLANT_MODES:
        raise ValueError(f"plant_mode must be one of {arm_model.PLANT_MODES}, got {plant_mode!r}")
    max_steps = _check_budget(max_steps, radius)
    physics = arm_model.load_physics(arm or arm_model.MODEL_PATH)
    for t in tests:
        reaching.check_test(t, physics.spec)
    radius = reaching.success_radius_or_default(radius, physics)
    locked = reaching.locked_joint_indices(locked_joints, physics.spec)
    kwargs = dict(controller_kwargs or {})
    if locked and "locked_joints" in inspect.signature(m.controller).parameters:
        kwargs.setdefault("locked_joints", locked)
    source = jacobian_source(m, model, physics)  # fail before the first test, not inside it
    if m.needs_model:
        check_model_arm(model, physics)
    controller = arm_controller(m, physics, model, **kwargs)
    lockstep = (plant_mode == "kinematic" and m.model_kind == "forward" and controller.batched
                and callable(getattr(model, "jacobians_batch", None)))
    if engine == "lockstep" and not lockstep:
        raise ValueError("engine 'lockstep' needs a kinematic plant, a learned model with jacobians_batch "
                         "(an ArmForwardModel) and a controller with batched commands")
    block = LOCKSTEP_BLOCK if block is None else int(block)
    if block < 1:
        raise ValueError(f"block must be >= 1, got {block}")
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(tests), unit="test", desc=m.name, file=sys.stderr, smoothing=0.1)
    t0 = time.perf_counter()
    records = []
    try:
        if lockstep and engine != "sequential":
            plant = arm_model.Plant("kinematic", physics)
            for b0 in range(0, len(tests), block):
                part = reach_lockstep(model, tests[b0:b0 + block], controller, plant, max_steps, radius, locked)
                records += part if trajectories else [_without_trajectory(r) for r in part]
                if bar is not None:
                    bar.update(len(part))
        else:
            for t in tests:
                r = run_episode(reaching.load("reach", test=t, plant_mode=plant_mode, max_steps=max_steps,
                                              success_radius=radius, physics=physics, locked_joints=locked),
                                source, controller)
                records.append(r if trajectories else _without_trajectory(r))
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    summary = summarise_records(records, m.name, wall)
    planning = [r["controller"]["planning_s"] for r in records if "planning_s" in r.get("controller", {})]
    if planning:
        summary["planning_s"] = {"mean": float(np.mean(planning)), "max": float(np.max(planning))}
        summary["detours"] = sum(bool(r["controller"].get("detour")) for r in records)
    log.info("%s: %d/%d reached, path efficiency %s, %.1f s", m.name, summary["n_success"], summary["n_tests"],
             "-" if summary["mean_path_efficiency"] is None else f"{summary['mean_path_efficiency']:.4f}", wall)
    if stream is not None:
        stream.write(format_table([summary], records if verbose else None, title=title) + "\n")
        if planning:
            stream.write(f"planning per test: mean {summary['planning_s']['mean']:.3f} s, max "
                         f"{summary['planning_s']['max']:.3f} s; {summary['detours']} of {len(records)} tests "
                         f"took a planned detour\n")
        stream.flush()
    return summary, records

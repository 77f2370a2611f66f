"""Learning while acting (issue 14, item 2): the body changes (``tasks.body_change``), the
controller keeps reaching, and XCSF keeps learning from the movements it makes, with no reset.

Self-supervised: after every step the arm takes, the model learns the observed hand change for the
executed joint change (the posture after minus the one before: what the servo did, clipped at a
limit) at the posture where the step began (``ArmForwardModel.learn``: the same scaling as the
training samples). Steps that moved no joint teach nothing and are not counted.

- ``Babbling``: a controller with a little motor noise added to every command (N(0, ``noise_deg``)
  per joint, before the task clips each joint to 1.8 degrees), and pure noise where the model has
  no classifier yet (a fresh model: the arm babbles until it has one). The exploration term that
  makes the executed changes less correlated than the controller's own.
- ``MovementLearner``: the observer of ``closed_loop.run_episode`` that collects the movements
  and hands them to the model every ``learn_every`` movements.
- ``act_and_learn``: the loop: the arm runs tests one after another (a shuffled pass over the list,
  then another), every episode a ``run_episode`` of the reaching task on the changed body, until
  ``n_steps`` movements are made; ``on_step(model, steps)`` runs after every ``every`` movements
  (with every movement learned), where the curve is measured.
- ``evaluate``: the suite's success rate and path efficiency on a frozen copy of the model.
"""
from __future__ import annotations

import copy
import logging
from typing import Callable, Sequence

import numpy as np

from control.inverse import Controller, NoLocalModel
from tasks import closed_loop, reaching
from tasks.episodes import DEFAULT_MAX_STEPS
from tasks.learned.forward import ArmForwardModel
from tasks.methods import get_method
from tasks.physics import ArmLike, ArmPhysics, load_physics
from tasks.reach_tests import ReachTest

__all__ = ["SAMPLE_POSTURES", "Babbling", "MovementLearner", "is_fitted", "act_and_learn", "evaluate"]

log = logging.getLogger(__name__)


class Babbling:
    """``controller`` plus motor noise (module docstring); ``noise_deg`` 0: the controller alone,
    except that an empty model gives a zero command (the task stalls) instead of ending the episode."""

    batched = False  # one episode at a time: the noise is drawn per step

    def __init__(self, controller: Controller, noise_deg: float, rng: np.random.Generator):
        noise_deg = float(noise_deg)
        if not (np.isfinite(noise_deg) and noise_deg >= 0):
            raise ValueError(f"noise_deg must be a number >= 0, got {noise_deg!r}")
        self.controller, self.noise_deg, self.rng = controller, noise_deg, rng

    def reset(self):
        self.controller.reset()

    def episode_info(self) -> dict | None:
        return self.controller.episode_info()

    def __call__(self, jacobians, numerosity, fitness, posture_deg, hand, goal):
        try:
            u = self.controller(jacobians, numerosity, fitness, posture_deg, hand, goal)
        except NoLocalModel:
            u = np.zeros(len(posture_deg))
        if self.noise_deg:
            u = u + self.rng.normal(0.0, self.noise_deg, size=len(u))
        return u


#: Where a movement's sample is placed: the posture it started from, or halfway (the default: there
#: the hand change is the Jacobian times the joint change up to third order, no curvature term).
SAMPLE_POSTURES = ("midpoint", "start")


def is_fitted(model: ArmForwardModel) -> bool:
    """Whether the model's XCSF has learned anything yet (a fresh model has no population)."""
    return getattr(model.xcsf, "population_", None) is not None


class _Unfitted:
    """The model as the loop's feed (``tasks.feeds.Feed``): an empty match set until it has learned
    its first movement (a fresh model), the model's own afterwards."""

    def __init__(self, model: ArmForwardModel):
        self.model = model
        self._empty = (np.zeros((0, model.hand_dims, model.n_joints)), np.zeros(0), np.zeros(0))

    def at(self, posture_deg, hand, goal):
        return self.model.jacobians(posture_deg) if is_fitted(self.model) else self._empty

    def batch(self, postures_deg, hands, goals):
        raise ValueError("learning while acting runs one episode at a time (the sequential engine)")


class _Budget(Exception):
    """The movement budget is spent (ends the episode under way)."""


class MovementLearner:
    """Observer of ``run_episode`` (``observe(before, after)``): collects each movement made and
    has the model learn them every ``learn_every`` movements; ``on_step(model, steps)`` after every
    ``every`` movements (all learned by then); raises ``_Budget`` at ``n_steps``."""

    def __init__(self, model: ArmForwardModel, n_steps: int, learn_every: int = 1, every: int = 0,
                 on_step: Callable[[ArmForwardModel, int], None] | None = None, at: str = "midpoint",
                 rescale: bool = True):
        if at not in SAMPLE_POSTURES:
            raise ValueError(f"at must be one of {SAMPLE_POSTURES}, got {at!r}")
        self.at, self.rescale = at, bool(rescale)
        self.model, self.n_steps, self.learn_every = model, int(n_steps), int(learn_every)
        self.every, self.on_step = int(every), on_step
        if self.learn_every < 1:
            raise ValueError(f"learn_every must be >= 1, got {learn_every}")
        self.steps = 0
        self.errors: list[np.ndarray] = []  # online errors, per movement learned
        self._postures, self._changes, self._hands = [], [], []

    def observe(self, before: dict, after: dict) -> None:
        change = after["posture"] - before["posture"]
        if not change.any():
            return
        hand = after["hand"] - before["hand"]
        if self.rescale:  # the training samples' size: the largest joint change 0.18 degrees
            s = self.model.joint_scale_deg / np.max(np.abs(change))
            change, hand = change * s, hand * s
        posture = before["posture"] if self.at == "start" else 0.5 * (before["posture"] + after["posture"])
        self._postures.append(posture)
        self._changes.append(change)
        self._hands.append(hand)
        self.steps += 1
        due = self.every and self.steps % self.every == 0
        if len(self._changes) >= self.learn_every or due or self.steps >= self.n_steps:
            self.flush()
        if due and self.on_step is not None:
            self.on_step(self.model, self.steps)
        if self.steps >= self.n_steps:
            raise _Budget

    def flush(self) -> None:
        if self._changes:
            self.errors.append(self.model.learn(np.array(self._postures), np.array(self._changes),
                                                np.array(self._hands)))
            self._postures, self._changes, self._hands = [], [], []


def act_and_learn(model: ArmForwardModel, arm: ArmLike, tests: Sequence[ReachTest], n_steps: int,
                  rng: np.random.Generator, *, method: str = "pinv", noise_deg: float = 0.0,
                  learn_every: int = 1, every: int = 0, at: str = "midpoint", rescale: bool = True,
                  on_step: Callable[[ArmForwardModel, int], None] | None = None,
                  radius: float | None = None, max_steps: int = DEFAULT_MAX_STEPS,
                  progress: bool = False, plant: dict | None = None) -> dict:
    """The arm (``arm``: the changed body's MJCF) runs ``tests`` over and over, ``method`` steering
    with ``model``, which learns from every movement (module docstring), until ``n_steps``
    movements are made. ``rng`` draws the order of the tests (a new shuffle per pass) and the motor
    noise. ``plant``: ``plant_mode``, ``control_rate``, ``time_limit_s`` as ``run_suite`` takes them
    (default the kinematic plant; in the continuous one a movement is a control period's). Returns
    the acting record: ``episodes`` (outcome, movements at its end, path efficiency) and
    ``online_errors`` (per movement, the error of the prediction before learning it)."""
    n_steps = int(n_steps)
    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    tests = list(tests)
    if not tests:
        raise ValueError("act_and_learn needs at least one test")
    m = get_method(method)
    if not m.needs_model:
        raise ValueError(f"method {method!r} steers on the true Jacobian: there is no model to learn")
    physics = load_physics(arm) if not isinstance(arm, ArmPhysics) else arm
    closed_loop.check_model_arm(model, physics)
    plant = dict(plant or {})
    mode = plant.pop("plant_mode", "kinematic")
    options = {}
    if mode == "continuous":
        physics.check_plant(mode)
        physics.set_control_rate(plant.get("control_rate", physics.control_rate_hz))
        options = closed_loop.continuous_options(m, physics.control_period,
                                                 bandwidth=closed_loop.drive_bandwidth(physics))
    controller = Babbling(closed_loop.build_controller(m, closed_loop.arm_context(physics), model, options),
                          noise_deg, rng)
    learner = MovementLearner(model, n_steps, learn_every, every, on_step, at, rescale)
    source = _Unfitted(model)
    episodes = []
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=n_steps, unit="step", desc="acting", smoothing=0.1)
    try:
        while learner.steps < n_steps:
            at_pass = learner.steps
            for i in rng.permutation(len(tests)):
                env = reaching.environment(tests[i], physics=physics, success_radius=radius, max_steps=max_steps,
                                           plant_mode=mode, **plant)
                before = learner.steps
                try:
                    record = closed_loop.run_episode(env, source, controller, observe=learner.observe)
                except _Budget:
                    break
                finally:
                    if bar is not None:
                        bar.update(learner.steps - before)
                episodes.append({"test": int(tests[i].index), "outcome": record["outcome"],
                                 "end_step": learner.steps, "path_efficiency": record["path_efficiency"]})
                if learner.steps == before and record["outcome"] != "reached":
                    log.debug("test %d: no movement (%s)", tests[i].index, record["outcome"])
            else:
                if learner.steps == at_pass:
                    raise ValueError("a whole pass over the tests made no movement (a model without "
                                     "classifiers stalls: give it motor noise, noise_deg > 0)")
                continue
            break
    finally:
        if bar is not None:
            bar.close()
    learner.flush()
    errors = np.concatenate(learner.errors) if learner.errors else np.zeros(0)
    return {"steps": learner.steps, "episodes": episodes, "online_errors": errors}


def evaluate(model: ArmForwardModel, tests: Sequence[ReachTest], arm: ArmLike, method: str = "pinv",
             radius: float | None = None, max_steps: int = DEFAULT_MAX_STEPS, plant: dict | None = None) -> dict:
    """The tests on a frozen copy of ``model`` (learning goes on in the original): success rate,
    mean path efficiency of the successful tests, outcomes; in ``plant`` (``act_and_learn``'s)."""
    if not is_fitted(model):  # nothing learned yet: no test can start
        return {"success_rate": 0.0, "n_success": 0, "n_tests": len(tests), "path_efficiency": None,
                "outcomes": {**{o: 0 for o in reaching.OUTCOMES}, "no_model": len(tests)}}
    frozen = copy.deepcopy(model)
    summary, _ = closed_loop.run_suite(frozen, method, tests, arm=arm, radius=radius, max_steps=max_steps,
                                       trajectories=False, **(plant or {}))
    return {"success_rate": summary["success_rate"], "n_success": summary["n_success"],
            "n_tests": summary["n_tests"], "path_efficiency": summary["mean_path_efficiency"],
            "outcomes": summary["outcomes"]}

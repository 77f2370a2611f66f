"""The planning controller: greedy where the model says greedy gets there, a planned detour through
posture space where it does not (``control.planning``; the method ``plan`` of the registry).

Per episode (``reset`` starts one), at the first step: the planner simulates the greedy controller
on the model (``PosturePlanner.direct_reaches``). Predicted to reach, the episode is the greedy
controller's, command for command. Otherwise the controller plans (``PosturePlanner.plan``) and
follows the plan's postures one after the other in the closed loop (each step 1.8 degrees straight
toward the next one), then hands over to the greedy controller for the final approach. It plans
again from the observed posture and hand when

- the hand drifts off the plan: it is more than ``drift_tolerance`` from where the plan predicts it
  (the last passed posture's predicted hand moved on by the current local model), or
- the final approach stops short: the greedy command is zero or the hand has come no closer to the
  goal for ``patience`` steps,

at most ``max_plans`` times an episode. ``episode_info()`` says what the episode cost: planning
seconds, plans, whether it detoured, steps spent following a plan. Episodes side by side (the
batched engine: ``reset_episodes``, ``commands``) each keep their own state and are stepped one
after the other, each as a run of its own would step it.
"""

from __future__ import annotations

import time

import numpy as np

from . import _kernels as _k
from .inverse import Controller
from .planning import _DEG, PosturePlanner, mean_jacobian

__all__ = ["PlannedReach"]

DIRECT, FOLLOW = "direct", "follow"


class _Episode:
    """One episode's state: its mode (None before the first step, ``DIRECT`` or ``FOLLOW``), its plan,
    the plan's next posture, the (posture, predicted hand) the plan last passed, the best distance
    and the steps since it, and what the episode cost (``PlannedReach.episode_info``)."""

    __slots__ = ("mode", "plan", "next", "passed", "best", "since", "info")

    def __init__(self):
        self.mode = None
        self.plan = None
        self.next = 0
        self.passed = None
        self.best, self.since = np.inf, 0
        self.info = {"planning_s": 0.0, "plans": 0, "detour": False, "follow_steps": 0, "replans_drift": 0,
                     "replans_stall": 0}


class PlannedReach(Controller):
    """Plan-and-follow control over a ``PosturePlanner`` (module docstring).

    ``greedy``: the controller of the direct movement and the final approach (the planner's, by
    default); ``always_plan``: plan every episode, even where the greedy movement is predicted to
    reach (to see the planner's own paths); ``drift_tolerance`` (default 3 success radii),
    ``waypoint_tolerance_deg`` (default ``step_deg``: a posture counts as passed within one step),
    ``patience`` = 20 steps, ``max_plans`` = 8.
    """

    def __init__(self, planner: PosturePlanner, greedy: Controller | None = None, step_deg=1.8, norm="l2", *,
                 always_plan: bool = False, drift_tolerance: float | None = None,
                 waypoint_tolerance_deg: float | None = None, patience: int = 20, max_plans: int = 8,
                 locked_joints=(), approach=None):
        super().__init__(step_deg, norm, locked_joints=locked_joints, approach=approach)
        if not isinstance(planner, PosturePlanner):
            raise TypeError(f"planner must be a PosturePlanner, got {type(planner).__name__}")
        if self.locked_joints:
            raise ValueError("the planning controller does not take locked joints yet (its plans move every joint)")
        self.planner = planner
        self.greedy = planner.greedy if greedy is None else greedy
        self.always_plan = bool(always_plan)
        self.drift_tolerance = 3.0 * planner.radius if drift_tolerance is None else float(drift_tolerance)
        self.waypoint_tolerance_deg = self.step_deg if waypoint_tolerance_deg is None else float(waypoint_tolerance_deg)
        for name, v in (("drift_tolerance", self.drift_tolerance), ("waypoint_tolerance_deg",
                                                                    self.waypoint_tolerance_deg)):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        if not (isinstance(patience, int) and patience >= 1 and isinstance(max_plans, int) and max_plans >= 1):
            raise ValueError(f"patience and max_plans must be positive integers, got {patience!r}, {max_plans!r}")
        self.patience, self.max_plans = patience, max_plans
        self.reset()

    @property
    def batched(self) -> bool:
        """True: ``commands`` steps episodes side by side, each with its own state, one call each
        (``Controller.commands_each``)."""
        return True

    def reset(self):
        self._episode = _Episode()
        self._episodes = [self._episode]
        self._following = False  # whether this call's command follows a plan (``_scaled``)

    def reset_episodes(self, n: int) -> None:
        """``n`` episodes side by side, each with a fresh state (module docstring)."""
        super().reset_episodes(n)
        self._episodes = [_Episode() for _ in range(n)]

    def _select_episode(self, episode: int) -> None:
        self._episode = self._episodes[episode]

    def commands(self, jacobians, numerosity, fitness, offsets, postures_deg, hands, goals, episodes=None):
        """One step of episodes side by side (``Controller.commands``), each episode by its own call
        with its own state (``Controller.commands_each``)."""
        return self.commands_each(jacobians, numerosity, fitness, offsets, postures_deg, hands, goals, episodes)

    def episode_info(self, episode: int | None = None) -> dict:
        """What this episode's planning cost so far (module docstring); ``episode``: one of the
        episodes of ``reset_episodes`` (None: the current one)."""
        return dict((self._episode if episode is None else self._episodes[episode]).info)

    def _make_plan(self, posture, hand, goal):
        e = self._episode
        t0 = time.perf_counter()
        e.plan = self.planner.plan(posture, hand, goal)
        e.info["planning_s"] += time.perf_counter() - t0
        e.info["plans"] += 1
        e.info["detour"] = True
        e.mode, e.next = FOLLOW, 0
        e.passed = (posture.copy(), hand.copy())
        e.best, e.since = np.inf, 0

    def raw_command(self, jacobians, numerosity, fitness, posture_deg, hand, goal):
        posture = np.asarray(posture_deg, dtype=float)
        hand = np.asarray(hand, dtype=float)
        goal = np.asarray(goal, dtype=float)
        e = self._episode
        if e.mode is None:
            t0 = time.perf_counter()
            direct = not self.always_plan and self.planner.direct_reaches(posture, hand, goal)
            e.info["planning_s"] += time.perf_counter() - t0
            if direct:
                e.mode = DIRECT
            else:
                self._make_plan(posture, hand, goal)
        self._following = False
        if e.mode == FOLLOW:
            u = self._follow(jacobians, numerosity, fitness, posture, hand, goal)
            if u is not None:
                e.info["follow_steps"] += 1
                self._following = True
                return u
        u = self.greedy.raw_command(jacobians, numerosity, fitness, posture, hand, goal)
        if e.info["detour"] and e.info["plans"] < self.max_plans:
            d = float(np.linalg.norm(hand - goal))
            if d < e.best - 0.01 * self.planner.radius:
                e.best, e.since = d, 0
            else:
                e.since += 1
            if not np.any(u) or e.since >= self.patience:
                e.info["replans_stall"] += 1
                self._make_plan(posture, hand, goal)
                u = self._follow(jacobians, numerosity, fitness, posture, hand, goal)
                self._following = u is not None
                if u is None:
                    u = self.greedy.raw_command(jacobians, numerosity, fitness, posture, hand, goal)
        return u

    def _scaled(self, u):
        """A waypoint is passed at full speed; ``approach`` slows only the final approach to the goal."""
        return _k.rescale(u, self.step_deg, self.norm == "l1", 0.0 if self._following else self._gain)

    def _follow(self, jacobians, numerosity, fitness, posture, hand, goal):
        """The step toward the plan's next posture, or None once the plan is done (the greedy
        final approach follows); re-plans once when the hand has drifted off the plan."""
        e = self._episode
        plan = e.plan
        q_from, h_from = e.passed
        expected = h_from + mean_jacobian(jacobians, numerosity, fitness) @ ((posture - q_from) * _DEG)
        if (np.linalg.norm(expected - hand) > self.drift_tolerance and e.info["plans"] < self.max_plans):
            e.info["replans_drift"] += 1
            self._make_plan(posture, hand, goal)
            plan = e.plan
        while e.next < len(plan.postures) and (
                np.linalg.norm(plan.postures[e.next] - posture) <= self.waypoint_tolerance_deg):
            e.passed = (plan.postures[e.next], plan.hands[e.next])
            e.next += 1
        if e.next == len(plan.postures):
            e.mode = DIRECT
            return None
        return plan.postures[e.next] - posture

"""The rules of a reaching episode, one home for the dm_control task (``tasks.reaching.ReachTask``)
and the batched engine (``tasks.closed_loop``), on arrays: one row per episode.

The rules (``EpisodeRules``, applied by ``Episodes`` to one episode or many side by side): the start
posture and the goal of a test; the action, a joint change in degrees, each joint clipped to
+-``MAX_ACTION_DEG`` and the locked joints' entries set to 0; a control step as
``ArmPhysics.move`` means it in the plant mode ('kinematic' or 'dynamic'); and the outcomes
(``OUTCOMES``, decided by ``decide_outcomes`` after every step):

- ``'reached'``: the hand came within the success radius of the goal (discount 0);
- ``'stalled'``: the action was all zeros (the controller found no usable direction; no step is
  taken), or the arm did not move for ``STALL_STEPS`` steps in a row (pushing against a joint
  limit: a deterministic loop would repeat the same step for ever; three steps so that the
  zero-joint method's turns get their chance) (discount 0);
- ``'timeout'``: ``max_steps`` steps were spent (discount 1: the episode was cut, not ended);
- ``'unreachable'``: with ``locked_joints`` (joints the task never moves), the goal is out of reach
  of the joints left free (decided at the start, from the arm's own kinematics,
  ``locked_unreachable``; no step is taken) (discount 0);
- ``'no_model'``: the agent had no model for the current posture (an empty population); the agent
  reports it (``tasks.closed_loop``), the task never decides it.

In the continuous plant (``control_period`` set: one step is one control period) the rules are in
time: ``'reached'`` once the hand has been within the radius and slower than ``hold_speed``
(default one radius per ``hold_s``) for ``hold_s`` (0.1 s) in a row; ``'stalled'`` once every
joint has been slower than ``STILL_SPEED_DEG_S`` for ``STALL_S`` in a row short of that (or at an
all-zero action); ``'timeout'`` at ``time_limit_s`` simulated seconds (10). Each record then also
says the simulated time, the time to the goal, the overshoot (the largest distance past the radius
after the hand first entered it), the peak joint speed and, for an arm driven through torque
motors, the effort (the integral of the squared torques). The time to the goal is when the hold
that counted began (the hand within the radius and slow); a hand that starts there takes 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

from tasks import reachability
from tasks.arm_spec import ArmSpec
from tasks.physics import ArmPhysics, JointRefs

__all__ = [
    "MAX_ACTION_DEG",
    "DEFAULT_MAX_STEPS",
    "STALL_STEPS",
    "STILL_DEG",
    "OUTCOMES",
    "DEFAULT_TIME_LIMIT_S",
    "HOLD_S",
    "STALL_S",
    "STILL_SPEED_DEG_S",
    "hand_distances",
    "locked_joint_indices",
    "locked_unreachable",
    "decide_outcomes",
    "EpisodeRules",
    "Episodes",
    "unreachable_rows",
]

#: Largest joint change per step and joint, degrees: the paper's total step is 1.8 degrees.
MAX_ACTION_DEG = 1.8
DEFAULT_MAX_STEPS = 1000
#: The arm has not moved for this many steps in a row: 'stalled'.
STALL_STEPS = 3
#: Joint change (degrees) below which a step counts as no movement.
STILL_DEG = 1e-9
OUTCOMES = ("reached", "timeout", "stalled", "no_model", "unreachable")
#: The continuous plant's rules (module docstring): the time limit, the hold time, the stall.
DEFAULT_TIME_LIMIT_S = 10.0
HOLD_S = 0.1
STALL_S = 0.25
STILL_SPEED_DEG_S = 1.0


# --------------------------------------------------------------------------------------------------
# the rules of an episode, on arrays (one row per episode), for the task and the batched engine


def hand_distances(hands: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """|hand - goal| per row of (n, d) arrays, written out so that every engine gets the same bits.

    Parameters
    ----------
    hands : numpy.ndarray
        Hand positions (n, d).
    goals : numpy.ndarray
        Goals (n, d).

    Returns
    -------
    numpy.ndarray
        (n,) distances.
    """
    d = hands - goals
    s = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]
    for c in range(2, d.shape[1]):
        s = s + d[:, c] * d[:, c]
    return np.sqrt(s)


def locked_joint_indices(locked: JointRefs, spec: ArmSpec) -> tuple[int, ...]:
    """Joint names or indices -> sorted indices of the arm's joints; ValueError naming an unknown
    joint, a duplicate, or a lock of every joint.

    Parameters
    ----------
    locked : JointRefs
        Joint names or indices (empty or None: none).
    spec : ArmSpec
        The arm.

    Returns
    -------
    tuple of int
        The joints' indices, sorted.

    Raises
    ------
    ValueError
        An unknown joint or an index out of range, a joint named twice, or every joint locked.
    """
    out = []
    for j in locked or ():
        if isinstance(j, (int, np.integer)) and not isinstance(j, bool):
            if not 0 <= j < spec.n_joints:
                raise ValueError(f"locked joint index {j} is out of range: {spec.describe()}")
            idx = int(j)
        elif isinstance(j, str) and j in spec.joint_names:
            idx = spec.joint_names.index(j)
        else:
            raise ValueError(f"cannot lock joint {j!r}: not a joint of {spec.describe()}")
        if idx in out:
            raise ValueError(f"joint {spec.joint_names[idx]!r} is locked twice")
        out.append(idx)
    if len(out) >= spec.n_joints:
        raise ValueError(f"cannot lock every joint of {spec.describe()}")
    return tuple(sorted(out))


def locked_unreachable(physics: ArmPhysics, start: ArrayLike, goal: ArrayLike, locked: tuple[int, ...],
                       radius: float) -> bool:
    """Whether ``goal`` is out of reach (by more than ``radius``) of an arm whose ``locked`` joints stay
    at their ``start`` angles: ``reachability.closest_posture`` with those ranges collapsed.

    Parameters
    ----------
    physics : ArmPhysics
        The arm.
    start : ArrayLike
        The start posture (n,), degrees.
    goal : ArrayLike
        The goal (d,).
    locked : tuple of int
        Indices of the locked joints (empty: never unreachable).
    radius : float
        The success radius.

    Returns
    -------
    bool

    Raises
    ------
    ValueError
        ``goal`` is not d finite numbers.
    """
    if not locked:
        return False
    ranges = physics.joint_ranges_deg().copy()
    ranges[list(locked)] = np.asarray(start, dtype=float)[list(locked), None]
    _, dist = reachability.closest_posture(goal, physics, ranges)
    return dist > radius


def decide_outcomes(distance: ArrayLike, still: ArrayLike, steps: ArrayLike, success_radius: float,
                    max_steps: int) -> np.ndarray:
    """The outcome of each episode after a step (or at the start), '' while it runs: 'reached' within
    the radius, else 'stalled' after ``STALL_STEPS`` still steps, else 'timeout' once ``max_steps``
    steps are spent. ``distance``, ``still`` (steps in a row without movement) and ``steps``: (n,).

    Parameters
    ----------
    distance : ArrayLike
        Each episode's hand-goal distance (n,).
    still : ArrayLike
        Each episode's steps in a row without movement (n,).
    steps : ArrayLike
        Each episode's steps taken (n,).
    success_radius : float
        Reached within this distance.
    max_steps : int
        The step budget.

    Returns
    -------
    numpy.ndarray
        (n,) outcomes (object array of str).
    """
    distance, still, steps = np.asarray(distance), np.asarray(still), np.asarray(steps)
    return np.where(distance <= success_radius, "reached",
                    np.where(still >= STALL_STEPS, "stalled",
                             np.where(steps >= max_steps, "timeout", ""))).astype(object)


@dataclass(frozen=True)
class EpisodeRules:
    """The rules every episode of a run follows (module docstring).

    Parameters
    ----------
    success_radius : float
        Reached within this distance of the goal (hand units).
    max_steps : int
        The step budget: 'timeout' once it is spent.
    max_action_deg : float
        Each joint's change per step is clipped to +- this many degrees.
    locked : tuple of int
        Joints the task never moves (their action entries are set to 0).
    control_period : float or None
        Seconds per step in the continuous plant, whose rules are in time (module docstring; then
        ``max_steps`` is the time limit's number of periods); None: the step rules.
    time_limit_s, hold_s, hold_speed, stall_s : float
        The continuous plant's time limit, hold time, hold speed (hand units per second; None: one
        success radius per ``hold_s``) and stall time.
    """

    success_radius: float
    max_steps: int = DEFAULT_MAX_STEPS
    max_action_deg: float = MAX_ACTION_DEG
    locked: tuple = ()
    control_period: float | None = None
    time_limit_s: float = DEFAULT_TIME_LIMIT_S
    hold_s: float = HOLD_S
    hold_speed: float | None = None
    stall_s: float = STALL_S

    def __post_init__(self):
        if isinstance(self.max_steps, bool) or int(self.max_steps) != self.max_steps or self.max_steps < 0:
            raise ValueError(f"max_steps must be an integer >= 0, got {self.max_steps!r}")
        if not (isinstance(self.success_radius, (int, float, np.floating)) and math.isfinite(self.success_radius)
                and self.success_radius >= 0):
            raise ValueError(f"success_radius must be a non-negative number, got {self.success_radius!r}")
        if not (math.isfinite(self.max_action_deg) and self.max_action_deg > 0):
            raise ValueError(f"max_action_deg must be a positive number, got {self.max_action_deg!r}")
        object.__setattr__(self, "max_steps", int(self.max_steps))
        object.__setattr__(self, "success_radius", float(self.success_radius))
        object.__setattr__(self, "locked", tuple(int(j) for j in self.locked))
        if self.control_period is None:
            return
        for name in ("control_period", "time_limit_s", "hold_s", "stall_s") + (("hold_speed",) if self.hold_speed
                                                                                is not None else ()):
            v = getattr(self, name)
            if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number of seconds (or units per second), got {v!r}")
        if self.hold_speed is None:
            object.__setattr__(self, "hold_speed", self.success_radius / self.hold_s)
        object.__setattr__(self, "max_steps", self.periods(self.time_limit_s))

    def periods(self, seconds: float) -> int:
        """How many control periods make ``seconds`` (at least one; a hair under a whole number counts
        as it, so 0.1 s at 50 Hz is 5 periods)."""
        return max(1, math.ceil(seconds / self.control_period - 1e-9))


class Episodes:
    """The state of n episodes under one ``EpisodeRules``, side by side (n = 1 for the dm_control
    task): steps taken, still steps in a row, distance to the goal (now and the smallest), outcome
    ('' while running). Every rule is applied here, once, for whichever engine steps them."""

    def __init__(self, rules: EpisodeRules, goals: np.ndarray):
        self.rules = rules
        self.goals = np.asarray(goals, dtype=float)
        n = len(self.goals)
        self.steps = np.zeros(n, np.int64)
        self.still = np.zeros(n, np.int64)
        self.distance = np.full(n, math.inf)
        self.min_distance = np.full(n, math.inf)
        self.outcome = np.full(n, "", dtype=object)
        if rules.control_period is not None:  # the continuous plant's rules in time
            self.held = np.zeros(n, np.int64)  # periods in a row within the radius and slow
            self.entered = np.full(n, -1, np.int64)  # the period the hand first came within the radius
            self.overshoot = np.zeros(n)
            self.peak_speed = np.zeros(n)
            self.hands = np.zeros((n, self.goals.shape[1]))

    def begin(self, hands: np.ndarray) -> None:
        """The episodes start with the hands at ``hands`` (n, d), at rest: the outcomes decided already
        (at the goal, or a budget of 0 steps)."""
        self.distance = hand_distances(np.asarray(hands, dtype=float), self.goals)
        self.min_distance = self.distance.copy()
        self.outcome = decide_outcomes(self.distance, self.still, self.steps, self.rules.success_radius,
                                       self.rules.max_steps)
        if self.rules.control_period is not None:
            self.hands = np.array(hands, dtype=float)
            self.entered[self.distance <= self.rules.success_radius] = 0

    def running(self) -> np.ndarray:
        """Indices of the episodes still running."""
        return np.flatnonzero(self.outcome == "")

    def stop(self, rows: np.ndarray, outcome: str) -> None:
        """Ends episodes ``rows`` with an outcome decided outside a step: 'unreachable' at the start
        (``unreachable_rows``), 'no_model' when the agent reports it."""
        self.outcome[rows] = outcome

    def actions(self, rows: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The task's reading of the actions of running episodes ``rows`` (k, n joints): each joint
        clipped to +-``max_action_deg``, the locked joints' entries 0; an all-zero action ends its
        episode 'stalled'. Returns (the rows that move, their joint changes)."""
        m = self.rules.max_action_deg
        change = np.clip(actions, -m, m)
        if self.rules.locked:
            change[:, list(self.rules.locked)] = 0.0  # the task never moves a locked joint
        moving = change.any(axis=1)
        self.outcome[rows[~moving]] = "stalled"
        return rows[moving], change[moving]

    def moved(self, rows: np.ndarray, before: np.ndarray, after: np.ndarray, hands: np.ndarray,
              joint_speeds: np.ndarray | None = None) -> None:
        """Episodes ``rows`` took a step from postures ``before`` to ``after`` (k, n), their hands now
        at ``hands`` (k, d) (and, in the continuous plant, their joints at ``joint_speeds`` (k, n),
        degrees per second): counts, distances and outcomes."""
        if self.rules.control_period is not None:
            self._moved_in_time(rows, hands, joint_speeds)
            return
        self.steps[rows] += 1
        moved = np.max(np.abs(after - before), axis=1)
        self.still[rows] = np.where(moved < STILL_DEG, self.still[rows] + 1, 0)
        d = hand_distances(hands, self.goals[rows])
        self.distance[rows] = d
        self.min_distance[rows] = np.minimum(self.min_distance[rows], d)
        self.outcome[rows] = decide_outcomes(d, self.still[rows], self.steps[rows], self.rules.success_radius,
                                             self.rules.max_steps)


    def _moved_in_time(self, rows, hands, joint_speeds) -> None:
        """``moved`` by the rules in time (module docstring)."""
        rules, period = self.rules, self.rules.control_period
        self.steps[rows] += 1
        steps = self.steps[rows]
        d = hand_distances(hands, self.goals[rows])
        speed = hand_distances(hands, self.hands[rows]) / period
        self.hands[rows] = hands
        self.distance[rows] = d
        self.min_distance[rows] = np.minimum(self.min_distance[rows], d)
        inside = d <= rules.success_radius
        self.held[rows] = np.where(inside & (speed <= rules.hold_speed), self.held[rows] + 1, 0)
        first = inside & (self.entered[rows] < 0)
        self.entered[rows[first]] = steps[first]
        after_entry = self.entered[rows] >= 0
        self.overshoot[rows] = np.where(after_entry, np.maximum(self.overshoot[rows], d - rules.success_radius),
                                        self.overshoot[rows])
        fastest = np.max(np.abs(joint_speeds), axis=1)
        self.peak_speed[rows] = np.maximum(self.peak_speed[rows], fastest)
        self.still[rows] = np.where(fastest < STILL_SPEED_DEG_S, self.still[rows] + 1, 0)
        self.outcome[rows] = np.where(self.held[rows] >= rules.periods(rules.hold_s), "reached",
                                      np.where(self.still[rows] >= rules.periods(rules.stall_s), "stalled",
                                               np.where(steps >= rules.max_steps, "timeout", ""))).astype(object)

    def timing(self, i: int) -> dict:
        """The continuous plant's record entries of episode ``i`` (module docstring); {} otherwise."""
        period = self.rules.control_period
        if period is None:
            return {}
        reached = self.outcome[i] == "reached"
        began = self.steps[i] - self.held[i] + 1 if self.steps[i] else 0  # the hold's first period
        return {"time_s": float(self.steps[i] * period),
                "time_to_goal_s": float(began * period) if reached else None,
                "overshoot": float(self.overshoot[i]) if self.entered[i] >= 0 else None,
                "peak_joint_speed_deg_s": float(self.peak_speed[i])}


def unreachable_rows(physics: ArmPhysics, episodes: Episodes, starts: Sequence[ArrayLike]) -> np.ndarray:
    """The running episodes whose goal is out of reach of the joints their rules leave free
    (``locked_unreachable``), from start postures ``starts`` (one per episode).

    Parameters
    ----------
    physics : ArmPhysics
        The arm.
    episodes : Episodes
        The episodes, their rules' ``locked`` joints among them.
    starts : Sequence[ArrayLike]
        Each episode's start posture (n,), degrees.

    Returns
    -------
    numpy.ndarray
        Indices (int64) of the running episodes whose goal is out of reach (empty without locked joints).
    """
    locked = episodes.rules.locked
    if not locked:
        return np.zeros(0, np.int64)
    return np.array([i for i in episodes.running()
                     if locked_unreachable(physics, starts[i], episodes.goals[i], locked,
                                           episodes.rules.success_radius)], dtype=np.int64)

"""Inverse control from a learned, piecewise-linear forward model (paper section 4, SPEC section 3).

Each step the caller hands over the match set of the current posture as arrays:

- ``jacobians`` (M, d, n): per classifier, the local linear map from the n joints' change to the
  hand's change in d = 2 (planar) or 3 dimensions, in hand units per RADIAN of joint change (the
  caller converts from the model's input scaling); the paper's arm is (M, 2, 3);
- ``numerosity`` (M,): micro-classifier counts, the weights of the paper's "average over micro-classifiers";
- ``fitness`` (M,): classifier fitness, the weights XCSF uses for its own system prediction.

A controller turns them, with the current posture, hand and goal, into a joint command in DEGREES whose
norm is ``step_deg`` (1.8 degrees: "normalized to a total angular movement of 1.8°"), or zeros where no
usable direction exists. Redundancy (Stalph & Butz, GPEM 2012): any controller may hold some joints
still (``locked_joints``: their columns are removed before inverting and their command is exactly 0);
the pseudo-inverse spends the rest of the null space on a secondary goal (``secondary``: away from the
joint limits, toward a comfort posture, or none). The arithmetic runs as one compiled loop over the M classifiers per
call (``control._kernels``: closed forms for the paper's 2x3 maps, the same methods written out for any other
shape), and one compiled loop over the episodes when many run side by side (``Controller.commands``); nothing
here knows about XCSF or MuJoCo.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from control import _kernels as _k
from control._checks import NoLocalModel, check_map_shape, checked, checked_locked_joints, vector
from control.null_space import set_null_space_goal

__all__ = [
    "NoLocalModel",
    "step_direction",
    "rescale",
    "Controller",
    "ZeroJointInverse",
    "TransposeInverse",
    "PseudoInverse",
    "OracleInverse",
]

_NORMS = ("l2", "l1")


def _paper_shape(J) -> bool:
    """The paper's 2x3 maps, which have closed-form kernels; every other shape takes the ``_nd`` ones."""
    return J.shape[1] == 2 and J.shape[2] == 3


def step_direction(hand: ArrayLike, goal: ArrayLike) -> np.ndarray:
    """Wanted hand change: the full error vector ``goal - hand`` (hand units).

    The magnitude does not matter for any controller here: every one of them is linear (the zero-joint
    solves, the transpose iteration started from u=0, the pseudo-inverse) or, with the null-space term,
    positively homogeneous in this vector (that term is scaled by the task term's size), and the command
    is rescaled to ``step_deg`` afterwards. Only its direction counts; a zero vector gives a zero command.

    Parameters
    ----------
    hand : ArrayLike
        The hand position (d,), d = 2 or 3.
    goal : ArrayLike
        The goal (d,).

    Returns
    -------
    numpy.ndarray
        ``goal - hand`` (d,).

    Raises
    ------
    ValueError
        ``hand`` and ``goal`` not both of shape (d,), d = 2 or 3, or not finite.
    """
    h = np.asarray(hand, dtype=float)
    n = h.shape[0] if h.ndim == 1 and h.shape[0] in (2, 3) else 2
    return vector(goal, n, "goal") - vector(hand, n, "hand")


def rescale(u_deg: ArrayLike, step_deg: float = 1.8, norm: str = "l2") -> np.ndarray:
    """Scale a joint command (degrees) to a total movement of ``step_deg``; zeros if it is degenerate.

    ``norm='l2'`` (default) makes the Euclidean length of the n-vector equal ``step_deg``; ``'l1'``
    makes the sum of absolute joint changes equal it (the other reading of "total angular movement").

    Parameters
    ----------
    u_deg : ArrayLike
        The command (n,), degrees.
    step_deg : float, default 1.8
        The total movement wanted, degrees.
    norm : str, default 'l2'
        'l2' or 'l1'.

    Returns
    -------
    numpy.ndarray
        (n,) the rescaled command, degrees.

    Raises
    ------
    ValueError
        An unknown ``norm``, or ``u_deg`` not of shape (n,) with n >= 1.
    """
    if norm not in _NORMS:
        raise ValueError(f"norm must be one of {_NORMS}, got {norm!r}")
    u = np.ascontiguousarray(u_deg, dtype=float)
    if u.ndim != 1 or u.shape[0] < 1:
        raise ValueError(f"u_deg must have shape (n,), got {u.shape}")
    return _k.rescale(u, float(step_deg), norm == "l1")


_DEGREES = 180.0 / np.pi  # what np.degrees multiplies by


# --------------------------------------------------------------------------------------------------
# controllers


class Controller:
    """Shared call protocol: check inputs, compute a raw command, rescale it to ``step_deg``.

    The arithmetic of every controller is one compiled loop over the match set (``control._kernels``);
    this class keeps the checks, the parameters and the per-episode state. ``locked_joints``: joints
    the loop never moves; the others solve the task as if the locked columns were not there.

    ``approach`` (None, the paper's: always a full step): a fraction in (0, 1]; the command is then
    ``approach`` times the raw command (the joint change the model says closes the distance to the
    goal) where that is shorter than a full step: saturated proportional control, so that an arm in
    continuous time comes to rest at the goal (``approach`` = control period / time constant).
    """

    def __init__(self, step_deg=1.8, norm="l2", *, locked_joints=(), approach=None):
        if not (np.isfinite(step_deg) and step_deg > 0):
            raise ValueError(f"step_deg must be a positive number, got {step_deg!r}")
        if norm not in _NORMS:
            raise ValueError(f"norm must be one of {_NORMS}, got {norm!r}")
        if approach is not None and not (isinstance(approach, (int, float, np.floating)) and 0 < approach <= 1):
            raise ValueError(f"approach must be None or a number in (0, 1], got {approach!r}")
        self.step_deg = float(step_deg)
        self.norm = norm
        self.approach = None if approach is None else float(approach)
        self.locked_joints = checked_locked_joints(locked_joints)
        self._free_by_n = {}

    def reset(self):
        """Forget per-episode state (none by default)."""

    def reset_episodes(self, n: int) -> None:
        """``n`` episodes start side by side (``commands``, the batched engine), each from a fresh
        state. By default they share the controller's one state (``reset``): the built-in
        controllers keep none per episode but the zero-joint turn, which every episode shares as
        they run in step. A controller with a state per episode (a planner) keeps n of them."""
        if not (isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 0):
            raise ValueError(f"n must be a number of episodes (an integer >= 0), got {n!r}")
        self.reset()

    def episode_info(self, episode: int | None = None) -> dict | None:
        """What the episode so far cost beyond its steps (a planner's planning time and plans), for
        its record; None for a controller with nothing to add. ``episode``: which of the episodes
        of ``reset_episodes`` (None: the one-episode state of ``reset``)."""
        return None

    def _free_joints(self, n):
        """Indices of the joints that may move on an arm of ``n`` joints (None: all of them), or the
        ValueError naming a locked index the arm does not have. The internal hooks (``_raw``,
        ``_commands``, ...) see only these joints' columns; the locked ones get a command of 0."""
        if not self.locked_joints:
            return None
        free = self._free_by_n.get(n)
        if free is None:
            outside = [j for j in self.locked_joints if j >= n]
            if outside:
                raise ValueError(f"locked_joints {outside} out of range for an arm of {n} joints "
                                 f"(indices 0..{n - 1}): {self.locked_joints}")
            if len(self.locked_joints) == n:
                raise ValueError(f"locked_joints {self.locked_joints} lock all {n} joints of the arm: none can move")
            free = np.array([j for j in range(n) if j not in self.locked_joints], dtype=np.int64)
            self._free_by_n[n] = free
        return free

    def raw_command(self, jacobians, numerosity, fitness, posture_deg, hand, goal):
        """The joint change in degrees before rescaling (checks inputs; may advance internal state)."""
        J, num, fit, posture, hand, goal = checked(jacobians, numerosity, fitness, posture_deg, hand, goal)
        free = self._free_joints(J.shape[2])
        if free is None:
            return self._raw(J, num, fit, posture, goal - hand)
        u = np.zeros(J.shape[2])
        u[free] = self._raw(np.ascontiguousarray(J[:, :, free]), num, fit, posture[free], goal - hand)
        return u

    def __call__(self, jacobians, numerosity, fitness, posture_deg, hand, goal):
        u = self.raw_command(jacobians, numerosity, fitness, posture_deg, hand, goal)
        return self._scaled(u)

    def _scaled(self, u):
        """The raw command ``u`` as a command: a full step, or ``approach`` of it near the goal."""
        return _k.rescale(u, self.step_deg, self.norm == "l1", self._gain)

    _gain = property(lambda self: 0.0 if self.approach is None else self.approach)  # as the kernels take it

    def _raw(self, J, num, fit, posture, d):  # pragma: no cover - abstract
        raise NotImplementedError

    # -- many episodes at once
    @property
    def batched(self) -> bool:
        """Whether ``commands`` is available: the built-in controllers' compiled batch, unless a
        subclass changed ``_raw`` (then only the one-episode call knows what it computes)."""
        owner = next(c for c in type(self).__mro__ if "_commands" in c.__dict__)
        return owner is not Controller and type(self)._raw is owner.__dict__.get("_raw")

    def commands(self, jacobians, numerosity, fitness, offsets, postures_deg, hands, goals, episodes=None):
        """One step of n episodes side by side: episode a's match set is rows
        ``offsets[a]:offsets[a + 1]`` of ``jacobians`` (S, d, k), ``numerosity``, ``fitness`` (S,);
        ``postures_deg`` (n, k), ``hands``, ``goals`` (n, d). Returns (commands (n, k) in degrees,
        each what ``__call__`` gives for that episode; has_model (n,) bool, False where the match set
        is empty, whose command is zeros). Advances per-episode state once, as one call per episode
        does when the episodes run in step (the zero-joint turn). ``episodes`` (n,): which of the
        episodes of ``reset_episodes`` the rows are (default 0..n-1), for a controller that keeps a
        state per episode; the built-in ones share theirs."""
        if not self.batched:
            raise NotImplementedError(f"{type(self).__name__} has no batched commands (its _raw is its own)")
        J = np.ascontiguousarray(jacobians, dtype=float)
        check_map_shape(J, "S")
        dh, nj = J.shape[1], J.shape[2]
        off = batch_offsets(offsets, J.shape[0])
        n = off.shape[0] - 1
        arrays = [J]
        for x, shape, name in ((numerosity, (J.shape[0],), "numerosity"), (fitness, (J.shape[0],), "fitness"),
                               (postures_deg, (n, nj), "postures_deg"), (hands, (n, dh), "hands"),
                               (goals, (n, dh), "goals")):
            a = np.ascontiguousarray(x, dtype=float)
            if a.shape != shape:
                raise ValueError(f"{name} must have shape {shape} to go with jacobians of shape {J.shape}, "
                                 f"got {a.shape}")
            arrays.append(a)
        names = ("jacobians", "numerosity", "fitness", "postures_deg", "hands", "goals")
        for name, a in zip(names, arrays):
            if not np.isfinite(a).all():
                raise ValueError(f"{name} contain NaN or infinite values")
        J, num, fit, P, H, G = arrays
        if np.any(num < 0) or np.any(fit < 0):
            raise ValueError("numerosity and fitness must be non-negative")
        free = self._free_joints(nj)
        if free is not None:
            J, P = np.ascontiguousarray(J[:, :, free]), np.ascontiguousarray(P[:, free])
        if _paper_shape(J):
            u, status = self._commands(J, num, fit, off, P, G - H)
        else:
            u, status = self._commands_nd(J, num, fit, off, P, G - H)
        if np.any(status == _k.BAD_WEIGHTS):
            a = int(np.flatnonzero(status == _k.BAD_WEIGHTS)[0])
            raise ValueError(f"numerosity of episode {a}'s match set must have a positive sum")
        if free is not None:
            u_free, u = u, np.zeros((n, nj))
            u[:, free] = u_free
        return u, status == _k.HAS_MODEL

    def _commands(self, J, num, fit, offsets, P, D):  # pragma: no cover - abstract
        raise NotImplementedError

    def _commands_nd(self, J, num, fit, offsets, P, D):  # pragma: no cover - abstract
        """``commands`` for shapes other than the paper's: one compiled loop over the episodes, each
        through the one-episode kernel of ``_raw_nd`` (the state a step advances, the zero-joint
        turn, advanced once)."""
        raise NotImplementedError

    def _raw_nd(self, J, num, fit, posture, d, ctx):  # pragma: no cover - abstract
        raise NotImplementedError

    def _select_episode(self, episode: int) -> None:
        """Makes episode ``episode`` of ``reset_episodes`` the current one (``commands_each``); a
        controller without a state per episode has nothing to select."""

    def commands_each(self, maps, numerosity, fitness, offsets, postures_deg, hands, goals, episodes=None):
        """``commands`` by one call of this controller per episode on its own rows (``__call__``,
        what the sequential engine makes, so each episode gets the bits of a run on its own), with
        the episode's own state selected first (``_select_episode``): for a controller whose step is
        not one compiled loop over the episodes (mink's QP, a planner, the direct inverse's numpy
        arithmetic). An episode whose call raises ``NoLocalModel`` has no model (has_model False,
        a command of zeros); any other error is raised as the one-episode call raises it."""
        off = batch_offsets(offsets, len(maps))
        n = off.shape[0] - 1
        P, H, G = (np.asarray(x, dtype=float) for x in (postures_deg, hands, goals))
        for x, name in ((P, "postures_deg"), (H, "hands"), (G, "goals")):
            if x.ndim != 2 or x.shape[0] != n:
                raise ValueError(f"{name} must have one row per episode ({n}, the offsets' count), got {x.shape}")
        episodes = np.arange(n) if episodes is None else np.asarray(episodes)
        if episodes.shape != (n,):
            raise ValueError(f"episodes must name one episode per row ({n}), got shape {episodes.shape}")
        out = np.zeros(P.shape)
        has_model = np.zeros(n, bool)
        for a in range(n):
            self._select_episode(int(episodes[a]))
            rows = slice(off[a], off[a + 1])
            try:
                out[a] = self(maps[rows], numerosity[rows], fitness[rows], P[a], H[a], G[a])
            except NoLocalModel:
                continue
            has_model[a] = True
        return out, has_model


def batch_offsets(offsets, rows: int) -> np.ndarray:
    """``offsets`` of a batch of match sets (``Controller.commands``) as int64, or the ValueError
    naming the problem: they must rise from 0 to ``rows``."""
    off = np.ascontiguousarray(offsets, dtype=np.int64)
    if off.ndim != 1 or off.shape[0] < 1 or off[0] != 0 or off[-1] != rows or np.any(np.diff(off) < 0):
        raise ValueError(f"offsets must rise from 0 to {rows} (the number of rows), got {off}")
    return off


class ZeroJointInverse(Controller):
    """Paper's method (a): freeze one joint, turn by turn, and solve each classifier's 2x2 system.

    Call k freezes joint ``k % 3`` (0, 1, 2, 0, ...; ``reset`` restarts at 0). Each classifier's map
    restricted to the two free joints is inverted exactly (Cramer's rule); the solutions are averaged
    with numerosity weights (micro-classifiers). Classifiers whose 2x2 system is singular
    (|det| <= ``singular_tol`` times the squared size of the 2x2 block) are skipped; if all are, the
    command is zero.

    Other arms: the method is defined where freezing one joint leaves a square system, n = d + 1
    joints for d hand dimensions (3 joints in the plane, 4 in space): call k freezes joint ``k % n``
    and solves the d x d system (Cramer's rule for d = 2 and 3; singular: |det| <= ``singular_tol``
    times the block's size to the power d); with n = d joints the square system is solved as it is. The n
    counted is that of the free joints (``locked_joints`` removed; the turn goes over the free ones).
    Any other n is refused with a ValueError that names the methods that work there (transpose, pinv).
    """

    def __init__(self, step_deg=1.8, norm="l2", singular_tol=1e-9, *, locked_joints=(), approach=None):
        super().__init__(step_deg, norm, locked_joints=locked_joints, approach=approach)
        self.singular_tol = float(singular_tol)
        self.reset()

    def reset(self):
        self.turn = 0

    @property
    def next_zero_joint(self):
        """Index of the joint the next call on the paper's arm (no joint locked) will hold still."""
        return self.turn % 3

    def _raw(self, J, num, fit, posture, d):
        if not _paper_shape(J):
            return self._raw_nd(J, num, fit, posture, d, self._begin_step(J.shape[2]))
        zero = self.next_zero_joint
        self.turn += 1
        return _k.zero_joint(J, num, d, zero, self.singular_tol) * _DEGREES

    def _begin_step(self, n_joints):
        zero = self.turn % n_joints
        self.turn += 1
        return zero

    def _frozen(self, J, zero):
        """The joint to freeze on maps ``J`` of f free joints (-1: none, n = d), or the ValueError
        naming the methods that work where freezing one joint leaves no square system."""
        dh, f = J.shape[1], J.shape[2]  # f: the free joints
        if f not in (dh, dh + 1):
            n = f + len(self.locked_joints)
            joints = f"n={n} joints" if n == f else f"n={n} joints, {f} free with locked_joints={self.locked_joints},"
            raise ValueError(f"the zero-joint method needs one free joint more than hand dimensions (n = d + 1, "
                             f"so that freezing one joint leaves a square system) or as many (n = d, the square "
                             f"system itself); this arm has {joints} and d={dh}: use 'transpose' or 'pinv'")
        return zero if f == dh + 1 else -1

    def _raw_nd(self, J, num, fit, posture, d, zero):
        return _k.zero_joint_nd(J, num, d, self._frozen(J, zero), self.singular_tol) * _DEGREES

    def _commands(self, J, num, fit, offsets, P, D):
        zero = self.next_zero_joint
        self.turn += 1
        return _k.zero_joint_batch(J, num, offsets, D, zero, self.singular_tol, self.step_deg, self.norm == "l1",
                                   self._gain)

    def _commands_nd(self, J, num, fit, offsets, P, D):
        zero = self._begin_step(J.shape[2])
        if offsets[-1] > 0:  # (an empty batch has no episode to refuse, as one call per episode)
            zero = self._frozen(J, zero)
        return _k.zero_joint_nd_batch(J, num, offsets, D, zero, self.singular_tol, self.step_deg, self.norm == "l1",
                                      self._gain)


class TransposeInverse(Controller):
    """Paper's method (b): Rao & Ballard's forward-backward iteration ``u += rate * J^T (d - J u)``.

    Run per classifier from u = 0 for ``iterations`` steps, then averaged with numerosity weights, which
    is what the paper describes (inverse per classifier, average over micro-classifiers). The iterations
    are not looped: ``iterate`` computes their result in closed form (a geometric series of 2x2
    matrices, by binary doubling), equal to the literal loop (``iterate_reference``) to rounding.

    ``units`` fixes the joint unit of u inside the iteration. The iteration converges to the minimum-norm
    inverse only where rate * sigma^2 * iterations is not small (sigma: singular values of J in that
    unit). Per radian sigma is about 0.5..4 and it converges; per degree sigma is 57x smaller, so 100
    steps are in effect a single transpose step u ~ J^T d, which curves the path (SPEC section 3).
    """

    def __init__(self, step_deg=1.8, norm="l2", iterations=100, rate=0.05, units="radian", *, locked_joints=(),
                 approach=None):
        super().__init__(step_deg, norm, locked_joints=locked_joints, approach=approach)
        if units not in ("radian", "degree"):
            raise ValueError(f"units must be 'radian' or 'degree', got {units!r}")
        if int(iterations) < 1 or not (np.isfinite(rate) and rate > 0):
            raise ValueError("iterations must be >= 1 and rate > 0")
        self.iterations = int(iterations)
        self.rate = float(rate)
        self.units = units
        self._bits = _doubling_bits(self.iterations)
        self._scale = 1.0 if units == "radian" else np.pi / 180.0  # W = scale * J: hand change per unit of u

    def _raw(self, J, num, fit, posture, d):
        if not _paper_shape(J):
            return self._raw_nd(J, num, fit, posture, d, None)
        u = _k.transpose(J, num, self._scale, d, self.rate, self._bits)
        return u * _DEGREES if self.units == "radian" else u

    def _raw_nd(self, J, num, fit, posture, d, ctx):
        u = _k.transpose_nd(J, num, self._scale, d, self.rate, self._bits)
        return u * _DEGREES if self.units == "radian" else u

    def _commands(self, J, num, fit, offsets, P, D):
        return _k.transpose_batch(J, num, offsets, D, self._scale, self.rate, self._bits, self.units == "radian",
                                  self.step_deg, self.norm == "l1", self._gain)

    def _commands_nd(self, J, num, fit, offsets, P, D):
        return _k.transpose_nd_batch(J, num, offsets, D, self._scale, self.rate, self._bits,
                                     self.units == "radian", self.step_deg, self.norm == "l1", self._gain)

    @staticmethod
    def iterate(W, d, rate, iterations):
        """The ``iterations``-step iteration ``u += rate W^T (d - W u)`` from u = 0, per classifier, in
        closed form: (M, 3) for W (M, 2, 3) and d (2,); any shape (M, d, n): (M, n).

        The iterate stays in the row space, u_n = W^T v_n, and v_{k+1} = B v_k + rate d with the
        symmetric 2x2 (d x d) ``B = I - rate W W^T``, so ``v_n = sum_{i<n} B^i rate d``. That geometric
        sum is built by binary doubling over the bits of n (``v_2k = v_k + B^k v_k``, ``v_k+1 = B v_k +
        rate d``, ``B^2k = (B^k)^2``, ``B^k+1 = B B^k``): about 2 log2(n) steps instead of n, and the
        series form needs no inverse, so singular W is fine. B^k is a polynomial in B, hence symmetric,
        kept as its entries. Equal to the literal loop (``iterate_reference``) to rounding."""
        W = np.ascontiguousarray(W, dtype=float)
        d = np.ascontiguousarray(d, dtype=float)
        kernel = _k.transpose_iterates if _paper_shape(W) else _k.transpose_nd_iterates
        return kernel(W, 1.0, d, float(rate), _doubling_bits(int(iterations)))

    @staticmethod
    def iterate_reference(W, d, rate, iterations):
        """The paper's iteration as written, ``u += rate W^T (d - W u)`` from u = 0 on the 3-vectors
        of all M classifiers at once: the reference ``iterate`` is tested against (n steps)."""
        u = np.zeros((W.shape[0], W.shape[2]))
        Wt = np.swapaxes(W, 1, 2)
        for _ in range(int(iterations)):
            u = u + rate * np.einsum("mji,mi->mj", Wt, d - np.einsum("mij,mj->mi", W, u))
        return u


def _doubling_bits(n: int) -> np.ndarray:
    """n's binary digits after the leading 1: the doubling steps (0) and extra steps (1) of ``iterate``."""
    return np.array([c == "1" for c in bin(n)[3:]], dtype=np.bool_)


class PseudoInverse(Controller):
    """Resolved-rate control: damped least squares on the fitness-weighted mean Jacobian, plus a
    null-space term that pursues a secondary goal (by default: away from the joint limits) without
    changing the predicted hand change.

    J is the match set's mean map with fitness weights (as XCSF weights its own predictions; numerosity
    is used only if all fitnesses are zero). Task term: ``J+ d`` with ``J+ = J^T (J J^T + damping^2 I)^-1``;
    ``damping`` (hand units per radian, default 0.05) is well below the arm's typical singular values
    (0.5..4) and about the size of a learned map's error, so it only bends the command near
    singularities where the exact inverse would blow up. With ``damping=0`` it is ``pinv(J) d``.

    Null-space term: ``gain * |J+ d| * N z`` with N = I - pinv(J) J the exact (undamped) projector onto
    J's null space, so J N z = 0 to rounding. Scaling by |J+ d| keeps the command positively
    homogeneous in d; ``null_gain=0`` disables the term. z is the descent direction of the cost named
    by ``secondary``, in each joint's position relative to its half range:

    - ``"limits"`` (default): z = -s^3 where s in [-1, 1] is the position in the range (centre 0,
      limits +-1): negligible mid-range, pushing toward the centre near a limit;
    - ``"posture"``: z = -t with t = (posture - ``posture_goal_deg``) / half range, the descent
      direction of sum(t^2)/2: toward a comfort posture (Stalph & Butz, GPEM 2012);
    - ``"none"``: no null-space term (as ``null_gain=0``).

    For a 2x3 map both pinv products have closed forms (the null space of a rank-2 map is spanned by
    the cross product of its rows); the rank is decided as ``np.linalg.pinv`` decides it.
    The default 2.0 was picked with the true Jacobian on the 78 tests: at test borders 0.1/0.2/0.3 it
    keeps or raises the success count of gain 0 (70/77/78 vs 70/76/78) and lifts path efficiency
    (0.997/0.998/0.9999 vs 0.963/0.984/0.9997); smaller gains (0.25..1) lost tests at border 0.1.
    With ``locked_joints`` the locked columns are removed first: task and null-space term live on the
    free joints only.
    """

    def __init__(self, step_deg=1.8, norm="l2", damping=0.05, null_gain=2.0, *, joint_ranges_deg,
                 secondary="limits", posture_goal_deg=None, locked_joints=(), approach=None):
        super().__init__(step_deg, norm, locked_joints=locked_joints, approach=approach)
        if not (np.isfinite(damping) and damping >= 0):
            raise ValueError(f"damping must be >= 0, got {damping!r}")
        self.damping = float(damping)
        set_null_space_goal(self, null_gain, joint_ranges_deg, secondary, posture_goal_deg)
        self._free_parameters = {}

    def limit_gradient(self, posture_deg):
        """z = -s^3: the descent direction of the joint-limit cost sum(s^4)/4, s = position in range."""
        return self._gradient(_k.SECONDARY_LIMITS, posture_deg)

    def secondary_gradient(self, posture_deg):
        """This controller's z (all joints, before the null-space projection): ``limit_gradient``,
        the comfort-posture direction -(posture - posture_goal_deg) / half range, or zeros."""
        return self._gradient(self._kind, posture_deg)

    def _gradient(self, kind, posture_deg):
        q = vector(posture_deg, len(self._lo), "posture_deg")
        return _k.secondary_gradient(kind, q, self._target, self._lo, self._hi)

    def _joint_parameters(self, f):
        """(low, high, posture target) of the free joints when the match set maps ``f`` of them
        (the hooks see the free joints only, so the arm has f + len(locked_joints) joints)."""
        n = f + len(self.locked_joints)
        if len(self._lo) != n:
            raise ValueError(f"the match set maps {n} joints but joint_ranges_deg has {len(self._lo)}: give "
                             f"the arm's ranges (PseudoInverse(joint_ranges_deg=...))")
        free = self._free_joints(n)
        if free is None:
            return self._lo, self._hi, self._target
        if n not in self._free_parameters:
            self._free_parameters[n] = tuple(np.ascontiguousarray(a[free]) for a in (self._lo, self._hi, self._target))
        return self._free_parameters[n]

    def _raw(self, J, num, fit, posture, d):
        if not _paper_shape(J):
            return self._raw_nd(J, num, fit, posture, d, None)
        lo, hi, target = self._joint_parameters(3)
        weights = fit if fit.sum() > 0 else num
        u = _k.pseudo_inverse(J, weights, posture, d, self.damping, self.null_gain, lo, hi, self._kind, target)
        return u * _DEGREES

    def _raw_nd(self, J, num, fit, posture, d, ctx):
        lo, hi, target = self._joint_parameters(J.shape[2])
        weights = fit if fit.sum() > 0 else num
        u = _k.pseudo_inverse_nd(J, weights, posture, d, self.damping, self.null_gain, lo, hi, self._kind, target)
        return u * _DEGREES

    def _commands(self, J, num, fit, offsets, P, D):
        lo, hi, target = self._joint_parameters(3)
        return _k.pseudo_inverse_batch(J, num, fit, offsets, P, D, self.damping, self.null_gain, lo, hi,
                                       self._kind, target, self.step_deg, self.norm == "l1", self._gain)

    def _commands_nd(self, J, num, fit, offsets, P, D):
        lo, hi, target = self._joint_parameters(J.shape[2])
        return _k.pseudo_inverse_nd_batch(J, num, fit, offsets, P, D, self.damping, self.null_gain, lo, hi,
                                          self._kind, target, self.step_deg, self.norm == "l1", self._gain)


class OracleInverse(PseudoInverse):
    """PseudoInverse meant to be fed the TRUE Jacobian (M=1, weights 1): the control loop's own ceiling.

    Only the default damping differs (0.01: an exact map needs less regularisation).
    """

    def __init__(self, step_deg=1.8, norm="l2", damping=0.01, null_gain=2.0, *, joint_ranges_deg,
                 secondary="limits", posture_goal_deg=None, locked_joints=(), approach=None):
        super().__init__(step_deg, norm, damping, null_gain, joint_ranges_deg=joint_ranges_deg, secondary=secondary,
                         posture_goal_deg=posture_goal_deg, locked_joints=locked_joints, approach=approach)

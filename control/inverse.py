"""Inverse control from a learned, piecewise-linear forward model (paper section 4, SPEC section 3).

Each step the caller hands over the match set of the current posture as arrays:

- ``jacobians`` (M, 2, 3): per classifier, the local linear map from joint change to hand change,
  in hand units per RADIAN of joint change (the caller converts from the model's input scaling);
- ``numerosity`` (M,): micro-classifier counts, the weights of the paper's "average over micro-classifiers";
- ``fitness`` (M,): classifier fitness, the weights XCSF uses for its own system prediction.

A controller turns them, with the current posture, hand and goal, into a joint command in DEGREES whose
norm is ``step_deg`` (1.8 degrees: "normalized to a total angular movement of 1.8°"), or zeros where no
usable direction exists. Everything is vectorised over the M classifiers; nothing here knows about XCSF
or MuJoCo.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "DEFAULT_JOINT_RANGES_DEG",
    "NoLocalModel",
    "step_direction",
    "rescale",
    "Controller",
    "ZeroJointInverse",
    "TransposeInverse",
    "PseudoInverse",
    "OracleInverse",
    "CONTROLLERS",
    "make_controller",
]

#: Shoulder, elbow, wrist ranges in degrees (paper footnote 3, SPEC section 3).
DEFAULT_JOINT_RANGES_DEG = np.array([[-60.0, 150.0], [0.0, 150.0], [-10.0, 150.0]])

_NORMS = ("l2", "l1")


class NoLocalModel(ValueError):
    """The match set is empty: no classifier covers this posture, so there is no model to invert."""


# --------------------------------------------------------------------------------------------------
# input checks


def _vector(x, n, name):
    a = np.asarray(x, dtype=float)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or infinite values: {a}")
    return a


def _match_set(jacobians, numerosity, fitness):
    J = np.asarray(jacobians, dtype=float)
    if J.size == 0:
        raise NoLocalModel("no classifier for this posture: the match set is empty (M=0)")
    if J.ndim != 3 or J.shape[1:] != (2, 3):
        raise ValueError(f"jacobians must have shape (M, 2, 3), got {J.shape}")
    m = J.shape[0]
    if not np.all(np.isfinite(J)):
        raise ValueError("jacobians contain NaN or infinite values")
    num = _vector(numerosity, m, "numerosity")
    fit = _vector(fitness, m, "fitness")
    if np.any(num < 0) or num.sum() <= 0:
        raise ValueError("numerosity must be non-negative with a positive sum")
    if np.any(fit < 0):
        raise ValueError("fitness must be non-negative")
    return J, num, fit


def step_direction(hand: ArrayLike, goal: ArrayLike) -> np.ndarray:
    """Wanted hand change: the full error vector ``goal - hand`` (hand units).

    The magnitude does not matter for any controller here: every one of them is linear (the zero-joint
    solves, the transpose iteration started from u=0, the pseudo-inverse) or, with the null-space term,
    positively homogeneous in this vector (that term is scaled by the task term's size), and the command
    is rescaled to ``step_deg`` afterwards. Only its direction counts; a zero vector gives a zero command.
    """
    return _vector(goal, 2, "goal") - _vector(hand, 2, "hand")


def rescale(u_deg: ArrayLike, step_deg: float = 1.8, norm: str = "l2") -> np.ndarray:
    """Scale a joint command (degrees) to a total movement of ``step_deg``; zeros if it is degenerate.

    ``norm='l2'`` (default) makes the Euclidean length of the 3-vector equal ``step_deg``; ``'l1'``
    makes the sum of absolute joint changes equal it (the other reading of "total angular movement").
    """
    u = np.asarray(u_deg, dtype=float)
    if norm not in _NORMS:
        raise ValueError(f"norm must be one of {_NORMS}, got {norm!r}")
    size = np.abs(u).sum() if norm == "l1" else np.sqrt(u @ u)
    if not np.isfinite(size) or size < 1e-12:
        return np.zeros(3)
    return u * (step_deg / size)


def _weighted_mean(values, weights):
    """Mean over the leading (classifier) axis, weights (M,)."""
    w = weights / weights.sum()
    return np.tensordot(w, values, axes=(0, 0))


# --------------------------------------------------------------------------------------------------
# controllers


class Controller:
    """Shared call protocol: check inputs, compute a raw command, rescale it to ``step_deg``."""

    def __init__(self, step_deg=1.8, norm="l2"):
        if not (np.isfinite(step_deg) and step_deg > 0):
            raise ValueError(f"step_deg must be a positive number, got {step_deg!r}")
        if norm not in _NORMS:
            raise ValueError(f"norm must be one of {_NORMS}, got {norm!r}")
        self.step_deg = float(step_deg)
        self.norm = norm

    def reset(self):
        """Forget per-episode state (none by default)."""

    def raw_command(self, jacobians, numerosity, fitness, posture_deg, hand, goal):
        """The joint change in degrees before rescaling (checks inputs; may advance internal state)."""
        J, num, fit = _match_set(jacobians, numerosity, fitness)
        posture = _vector(posture_deg, 3, "posture_deg")
        d = step_direction(hand, goal)
        return self._raw(J, num, fit, posture, d)

    def __call__(self, jacobians, numerosity, fitness, posture_deg, hand, goal):
        u = self.raw_command(jacobians, numerosity, fitness, posture_deg, hand, goal)
        return rescale(u, self.step_deg, self.norm)

    def _raw(self, J, num, fit, posture, d):  # pragma: no cover - abstract
        raise NotImplementedError


class ZeroJointInverse(Controller):
    """Paper's method (a): freeze one joint, turn by turn, and solve each classifier's 2x2 system.

    Call k freezes joint ``k % 3`` (0, 1, 2, 0, ...; ``reset`` restarts at 0). Each classifier's map
    restricted to the two free joints is inverted exactly; the solutions are averaged with numerosity
    weights (micro-classifiers). Classifiers whose 2x2 system is singular (|det| <= ``singular_tol``
    times the squared size of the 2x2 block) are skipped; if all are, the command is zero.
    """

    def __init__(self, step_deg=1.8, norm="l2", singular_tol=1e-9):
        super().__init__(step_deg, norm)
        self.singular_tol = float(singular_tol)
        self.reset()

    def reset(self):
        self.turn = 0

    @property
    def next_zero_joint(self):
        """Index of the joint the next call will hold still."""
        return self.turn % 3

    def _raw(self, J, num, fit, posture, d):
        zero = self.next_zero_joint
        self.turn += 1
        free = [j for j in range(3) if j != zero]
        A = J[:, :, free]  # (M, 2, 2)
        a, b, c, e = A[:, 0, 0], A[:, 0, 1], A[:, 1, 0], A[:, 1, 1]
        det = a * e - b * c
        scale = np.einsum("mij,mij->m", A, A)
        ok = np.abs(det) > self.singular_tol * np.maximum(scale, 1e-300)
        if not np.any(ok) or num[ok].sum() <= 0:
            return np.zeros(3)
        det = np.where(ok, det, 1.0)
        # Cramer's rule, per classifier, radians.
        x = np.stack([(e * d[0] - b * d[1]) / det, (a * d[1] - c * d[0]) / det], axis=1)
        u = np.zeros(3)
        u[free] = _weighted_mean(x[ok], num[ok])
        return np.degrees(u)


class TransposeInverse(Controller):
    """Paper's method (b): Rao & Ballard's forward-backward iteration ``u += rate * J^T (d - J u)``.

    Run per classifier from u = 0 for ``iterations`` steps, then averaged with numerosity weights, which
    is what the paper describes (inverse per classifier, average over micro-classifiers). The iterations
    are not looped: ``iterate`` computes their result in closed form (a geometric series of 2x2
    matrices, by binary doubling) on all M classifiers at once, equal to the literal loop
    (``iterate_reference``) to rounding and about 4x faster per call.

    ``units`` fixes the joint unit of u inside the iteration. The iteration converges to the minimum-norm
    inverse only where rate * sigma^2 * iterations is not small (sigma: singular values of J in that
    unit). Per radian sigma is about 0.5..4 and it converges; per degree sigma is 57x smaller, so 100
    steps are in effect a single transpose step u ~ J^T d, which curves the path (SPEC section 3).
    """

    def __init__(self, step_deg=1.8, norm="l2", iterations=100, rate=0.05, units="radian"):
        super().__init__(step_deg, norm)
        if units not in ("radian", "degree"):
            raise ValueError(f"units must be 'radian' or 'degree', got {units!r}")
        if int(iterations) < 1 or not (np.isfinite(rate) and rate > 0):
            raise ValueError("iterations must be >= 1 and rate > 0")
        self.iterations = int(iterations)
        self.rate = float(rate)
        self.units = units

    def _raw(self, J, num, fit, posture, d):
        W = J if self.units == "radian" else J * (np.pi / 180.0)  # hand change per unit of u
        u = self.iterate(W, d, self.rate, self.iterations)  # (M, 3)
        u = _weighted_mean(u, num)
        return np.degrees(u) if self.units == "radian" else u

    @staticmethod
    def iterate(W, d, rate, iterations):
        """The ``iterations``-step iteration ``u += rate W^T (d - W u)`` from u = 0, per classifier, in
        closed form: (M, 3) for W (M, 2, 3) and d (2,).

        The iterate stays in the row space, u_n = W^T v_n, and v_{k+1} = B v_k + rate d with the
        symmetric 2x2 ``B = I - rate W W^T``, so ``v_n = sum_{i<n} B^i rate d``. That geometric sum is
        built by binary doubling over the bits of n (``v_2k = v_k + B^k v_k``, ``v_k+1 = B v_k + rate d``,
        ``B^2k = (B^k)^2``, ``B^k+1 = B B^k``): about 2 log2(n) steps on (M,)-arrays instead of n, and
        the series form needs no inverse, so singular W is fine. B^k is a polynomial in B, hence
        symmetric, and is kept as its three entries (p, q, s) = [[p, q], [q, s]]. Equal to the literal
        loop (``iterate_reference``) to rounding.
        """
        x0, x1, x2, y0, y1, y2 = W.reshape(len(W), 6).T  # rows x, y of each W
        # B = I - rate W W^T (elementwise products: much cheaper than einsum/matmul for 2x3 blocks)
        b00 = 1.0 - rate * (x0 * x0 + x1 * x1 + x2 * x2)
        b01 = -rate * (x0 * y0 + x1 * y1 + x2 * y2)
        b11 = 1.0 - rate * (y0 * y0 + y1 * y1 + y2 * y2)
        rd0, rd1 = rate * d[0], rate * d[1]
        # n = 1: v = rate d, P = B
        v0 = np.full(len(W), rd0)
        v1 = np.full(len(W), rd1)
        p, q, s = b00, b01, b11
        for bit in bin(int(iterations))[3:]:
            # n -> 2n
            v0, v1 = v0 + (p * v0 + q * v1), v1 + (q * v0 + s * v1)
            p, q, s = p * p + q * q, q * (p + s), q * q + s * s
            if bit == "1":  # n -> n + 1
                v0, v1 = b00 * v0 + b01 * v1 + rd0, b01 * v0 + b11 * v1 + rd1
                p, q, s = b00 * p + b01 * q, b00 * q + b01 * s, b01 * q + b11 * s
        return v0[:, None] * W[:, 0, :] + v1[:, None] * W[:, 1, :]

    @staticmethod
    def iterate_reference(W, d, rate, iterations):
        """The paper's iteration as written, ``u += rate W^T (d - W u)`` from u = 0 on the 3-vectors
        of all M classifiers at once: the reference ``iterate`` is tested against (n steps)."""
        u = np.zeros((W.shape[0], W.shape[2]))
        Wt = np.swapaxes(W, 1, 2)
        for _ in range(int(iterations)):
            u = u + rate * np.einsum("mji,mi->mj", Wt, d - np.einsum("mij,mj->mi", W, u))
        return u


class PseudoInverse(Controller):
    """Resolved-rate control: damped least squares on the fitness-weighted mean Jacobian, plus a
    null-space term that moves joints away from their limits without changing the predicted hand change.

    J is the match set's mean map with fitness weights (as XCSF weights its own predictions; numerosity
    is used only if all fitnesses are zero). Task term: ``J+ d`` with ``J+ = J^T (J J^T + damping^2 I)^-1``;
    ``damping`` (hand units per radian, default 0.05) is well below the arm's typical singular values
    (0.5..4) and about the size of a learned map's error, so it only bends the command near
    singularities where the exact inverse would blow up.

    Null-space term: ``gain * |J+ d| * N z`` with N = I - pinv(J) J the exact (undamped) projector onto
    J's null space, so J N z = 0 to rounding, and z = -s^3 where s in [-1, 1] is each joint's position
    relative to its range (centre 0, limits +-1): negligible mid-range, pushing toward the centre near a
    limit. Scaling by |J+ d| keeps the command homogeneous in d; ``null_gain=0`` disables the term.
    The default 2.0 was picked with the true Jacobian on the 78 tests: at test borders 0.1/0.2/0.3 it
    keeps or raises the success count of gain 0 (70/77/78 vs 70/76/78) and lifts path efficiency
    (0.997/0.998/0.9999 vs 0.963/0.984/0.9997); smaller gains (0.25..1) lost tests at border 0.1.
    """

    def __init__(self, step_deg=1.8, norm="l2", damping=0.05, null_gain=2.0,
                 joint_ranges_deg=DEFAULT_JOINT_RANGES_DEG):
        super().__init__(step_deg, norm)
        ranges = np.asarray(joint_ranges_deg, dtype=float)
        if ranges.shape != (3, 2) or not np.all(np.isfinite(ranges)) or np.any(ranges[:, 1] <= ranges[:, 0]):
            raise ValueError(f"joint_ranges_deg must be a (3, 2) array of finite [low, high] with low < high, got {ranges!r}")
        if not (np.isfinite(damping) and damping >= 0):
            raise ValueError(f"damping must be >= 0, got {damping!r}")
        if not (np.isfinite(null_gain) and null_gain >= 0):
            raise ValueError(f"null_gain must be >= 0, got {null_gain!r}")
        self.damping = float(damping)
        self.null_gain = float(null_gain)
        self.joint_ranges_deg = ranges

    def limit_gradient(self, posture_deg):
        """z = -s^3: the descent direction of the joint-limit cost sum(s^4)/4, s = position in range."""
        lo, hi = self.joint_ranges_deg[:, 0], self.joint_ranges_deg[:, 1]
        s = (np.asarray(posture_deg, dtype=float) - (lo + hi) / 2) / ((hi - lo) / 2)
        return -(s ** 3)

    def _raw(self, J, num, fit, posture, d):
        weights = fit if fit.sum() > 0 else num
        Jm = _weighted_mean(J, weights)  # (2, 3), per radian
        gram = Jm @ Jm.T + self.damping ** 2 * np.eye(2)
        try:
            u = Jm.T @ np.linalg.solve(gram, d)
        except np.linalg.LinAlgError:  # only with damping 0 and a rank-deficient map
            u = np.linalg.pinv(Jm) @ d
        size = np.sqrt(u @ u)
        if self.null_gain > 0 and size > 0:
            null = np.eye(3) - np.linalg.pinv(Jm) @ Jm
            u = u + self.null_gain * size * (null @ self.limit_gradient(posture))
        return np.degrees(u)


class OracleInverse(PseudoInverse):
    """PseudoInverse meant to be fed the TRUE Jacobian (M=1, weights 1): the control loop's own ceiling.

    Only the default damping differs (0.01: an exact map needs less regularisation).
    """

    def __init__(self, step_deg=1.8, norm="l2", damping=0.01, null_gain=2.0,
                 joint_ranges_deg=DEFAULT_JOINT_RANGES_DEG):
        super().__init__(step_deg, norm, damping, null_gain, joint_ranges_deg)


CONTROLLERS = {
    "zero": ZeroJointInverse,
    "transpose": TransposeInverse,
    "pinv": PseudoInverse,
    "oracle": OracleInverse,
}


def make_controller(name: str, **kw) -> Controller:
    """Build a controller by registry name; keyword arguments go to its constructor."""
    try:
        cls = CONTROLLERS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown inverse method {name!r}; valid: {', '.join(sorted(CONTROLLERS))}") from None
    return cls(**kw)

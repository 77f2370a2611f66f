"""Plain numpy / LAPACK statements of the inverse controllers, the slow side the compiled kernels
(``control._kernels``) are tested against, per call (``test_control.py``) and over whole reaching
runs (``test_suite.py``)."""

import numpy as np

from control import PseudoInverse, TransposeInverse, ZeroJointInverse
from tests.control._arms import PAPER_RANGES as RANGES


def reference_zero(J, num, d, zero, tol=1e-9):
    """Method (a) with np.linalg.solve per classifier (radians), for n = d + 1 joints (``zero = -1``
    for n = d: nothing frozen)."""
    n, dh = J.shape[2], J.shape[1]
    free = [j for j in range(n) if j != zero]
    sols, weights = [], []
    for Ji, ni in zip(J, num):
        A = Ji[:, free]
        if abs(np.linalg.det(A)) > tol * max(np.sum(A * A) ** (dh / 2), 1e-300):
            sols.append(np.linalg.solve(A, d))
            weights.append(ni)
    u = np.zeros(n)
    if weights and sum(weights) > 0:
        u[free] = np.average(sols, axis=0, weights=weights)
    return u


def reference_pinv(J, w, posture, d, damping, null_gain, ranges=RANGES, secondary="limits", target=None):
    """Damped least squares with np.linalg.solve, null space from np.linalg.pinv (radians); the
    null-space goal z: away from the limits (-s^3) or toward the posture ``target`` (-t)."""
    Jm = np.tensordot(w / w.sum(), J, axes=(0, 0))
    if damping > 0:
        u = Jm.T @ np.linalg.solve(Jm @ Jm.T + damping**2 * np.eye(len(Jm)), d)
    else:
        u = np.linalg.pinv(Jm) @ d
    half = np.ptp(ranges, axis=1) / 2
    z = {"limits": lambda: -(((posture - ranges.mean(axis=1)) / half) ** 3),
         "posture": lambda: -(posture - target) / half, "none": lambda: np.zeros(len(posture))}[secondary]()
    if null_gain > 0 and np.linalg.norm(u) > 0:
        u = u + null_gain * np.linalg.norm(u) * (np.eye(Jm.shape[1]) - np.linalg.pinv(Jm) @ Jm) @ z
    return u


def reference_transpose(W, num, d, rate, iterations):
    """Method (b) as the paper writes it: the literal iteration per classifier, numerosity-weighted mean."""
    u = TransposeInverse.iterate_reference(W, d, rate, iterations)
    return np.average(u, axis=0, weights=num)


class ReferenceZero(ZeroJointInverse):
    def _raw(self, J, num, fit, posture, d):
        zero = self.next_zero_joint
        self.turn += 1
        return np.degrees(reference_zero(J, num, d, zero, self.singular_tol))


class ReferenceTranspose(TransposeInverse):
    def _raw(self, J, num, fit, posture, d):
        W = J if self.units == "radian" else J * (np.pi / 180.0)
        u = reference_transpose(W, num, d, self.rate, self.iterations)
        return np.degrees(u) if self.units == "radian" else u


class ReferencePinv(PseudoInverse):
    def _raw(self, J, num, fit, posture, d):
        w = fit if fit.sum() > 0 else num
        return np.degrees(reference_pinv(J, w, posture, d, self.damping, self.null_gain, self.joint_ranges_deg,
                                         self.secondary, self.posture_goal_deg))


REFERENCE_CONTROLLERS = {"zero": ReferenceZero, "transpose": ReferenceTranspose,
                         "pinv": lambda: ReferencePinv(joint_ranges_deg=RANGES)}  # the paper's arm

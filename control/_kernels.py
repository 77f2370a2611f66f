"""Compiled inner loops of the inverse controllers (``control.inverse``).

A reaching step inverts a match set of a few dozen 2x3 maps. Written with numpy, each controller
call is dozens of small array operations and a LAPACK call, about 80 us of dispatch around well
under 1 us of arithmetic; here each is one compiled loop over the M classifiers with the 2x2
algebra written out. ``tests/test_control.py`` checks every kernel against a plain numpy / LAPACK
statement of the same method (``np.linalg.solve``, ``np.linalg.pinv``, the literal iteration).

Conventions: ``J`` (M, 2, 3) C-contiguous float64, ``w`` (M,) non-negative weights with a positive
sum, ``d`` (2,) the wanted hand change. Commands come back as new (3,) arrays.

Any other arm (``J`` (M, d, n): d = 2 or 3 hand dimensions, n joints) takes the ``*_nd`` kernels:
the zero-joint solves by Cramer's rule and the transpose iteration by the 2x3 kernel's binary
doubling on the d x d Gram space, nothing allocated or handed to LAPACK per classifier
(``control._kernels_nd``, re-exported here); the pseudo-inverse (one solve per step, on the mean
map) at the end, with numba's linear algebra (``np.linalg.solve``, ``np.linalg.pinv``). The
paper's 2x3 shape keeps its closed forms, so its results do not change.
"""

import math

import numba
import numpy as np

from control._kernels_nd import doubling2, transpose_nd, transpose_nd_iterates, zero_joint_nd  # noqa: F401 (re-exported)

_njit = numba.njit(cache=True, nogil=True)
_inline = numba.njit(cache=True, nogil=True, inline="always")

#: numpy's ``pinv`` drops singular values below ``rcond * sigma_max`` with rcond 1e-15.
PINV_RCOND = 1e-15

# error codes of ``first_bad_input``
OK, BAD_J, BAD_NUM, BAD_FIT, BAD_POSTURE, BAD_HAND, BAD_GOAL, NEG_NUM, NEG_FIT = range(9)


@_inline
def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@_inline
def _all_finite(a):
    for v in a.ravel():
        if not math.isfinite(v):
            return False
    return True


@_njit
def first_bad_input(J, num, fit, posture, hand, goal):
    """The first problem with a controller's inputs as one of the codes above (``OK``: none);
    shapes are checked by the caller. One pass instead of a dozen numpy reductions."""
    if not _all_finite(J):
        return BAD_J
    if not _all_finite(num):
        return BAD_NUM
    if not _all_finite(fit):
        return BAD_FIT
    if not _all_finite(posture):
        return BAD_POSTURE
    if not _all_finite(hand):
        return BAD_HAND
    if not _all_finite(goal):
        return BAD_GOAL
    total = 0.0
    for v in num:
        if v < 0.0:
            return NEG_NUM
        total += v
    if not total > 0.0:
        return NEG_NUM
    for v in fit:
        if v < 0.0:
            return NEG_FIT
    return OK


@_njit
def rescale(u, step, l1, gain=0.0):
    """``u`` scaled to total movement ``step`` (L1 norm if ``l1``, else L2); zeros if degenerate.
    (Sums run from the first joint on, so for 3 joints this is |u0| + |u1| + |u2| to the bit.)
    With ``gain`` > 0: ``gain * u`` where that is shorter than ``step`` (the approach near a goal,
    ``Controller``'s ``approach``), else the same scaling."""
    size = 0.0
    for v in u:
        size += abs(v) if l1 else v * v
    if not l1:
        size = math.sqrt(size)
    out = np.zeros(u.shape[0])
    if not math.isfinite(size) or size < 1e-12:
        return out
    f = step / size
    if gain > 0.0 and gain < f:
        f = gain
    for j in range(u.shape[0]):
        out[j] = u[j] * f
    return out


# --------------------------------------------------------------------------------------------------
# zero-joint method


@_njit
def zero_joint(J, num, d, zero, singular_tol):
    """Per classifier: freeze joint ``zero``, solve the 2x2 system of the other two by Cramer's rule;
    numerosity-weighted mean over the non-singular ones (radians; zeros if none is usable)."""
    f0 = 1 if zero == 0 else 0
    f1 = 1 if zero == 2 else 2
    total = 0.0
    for i in range(J.shape[0]):
        a, b, c, e = J[i, 0, f0], J[i, 0, f1], J[i, 1, f0], J[i, 1, f1]
        if abs(a * e - b * c) > singular_tol * max(a * a + b * b + c * c + e * e, 1e-300):
            total += num[i]
    u = np.zeros(3)
    if not total > 0.0:
        return u
    x0 = 0.0
    x1 = 0.0
    for i in range(J.shape[0]):
        a, b, c, e = J[i, 0, f0], J[i, 0, f1], J[i, 1, f0], J[i, 1, f1]
        det = a * e - b * c
        if abs(det) > singular_tol * max(a * a + b * b + c * c + e * e, 1e-300):
            w = num[i] / total
            x0 += w * ((e * d[0] - b * d[1]) / det)
            x1 += w * ((a * d[1] - c * d[0]) / det)
    u[f0] = x0
    u[f1] = x1
    return u


# --------------------------------------------------------------------------------------------------
# transpose (forward-backward) iteration


@_inline
def _iterate_one(J, i, scale, d, rate, bits):
    """Classifier i's ``n``-step iterate ``u += rate W^T (d - W u)`` from 0 with ``W = scale J[i]``,
    as the coefficients (v0, v1) of u = W^T v (binary doubling of the geometric series; see
    ``TransposeInverse.iterate``). ``bits``: n's binary digits after the leading 1."""
    x0, x1, x2 = scale * J[i, 0, 0], scale * J[i, 0, 1], scale * J[i, 0, 2]
    y0, y1, y2 = scale * J[i, 1, 0], scale * J[i, 1, 1], scale * J[i, 1, 2]
    b00 = 1.0 - rate * (x0 * x0 + x1 * x1 + x2 * x2)
    b01 = -rate * (x0 * y0 + x1 * y1 + x2 * y2)
    b11 = 1.0 - rate * (y0 * y0 + y1 * y1 + y2 * y2)
    v0, v1 = doubling2(b00, b01, b11, rate * d[0], rate * d[1], bits)
    return v0, v1, x0, x1, x2, y0, y1, y2


@_njit
def transpose_iterates(J, scale, d, rate, bits):
    """Every classifier's iterate, (M, 3), in the units of ``scale * J``."""
    out = np.empty((J.shape[0], 3))
    for i in range(J.shape[0]):
        v0, v1, x0, x1, x2, y0, y1, y2 = _iterate_one(J, i, scale, d, rate, bits)
        out[i, 0] = v0 * x0 + v1 * y0
        out[i, 1] = v0 * x1 + v1 * y1
        out[i, 2] = v0 * x2 + v1 * y2
    return out


@_njit
def transpose(J, num, scale, d, rate, bits):
    """Numerosity-weighted mean of the classifiers' iterates (units of ``scale * J``)."""
    total = 0.0
    for v in num:
        total += v
    u = np.zeros(3)
    for i in range(J.shape[0]):
        v0, v1, x0, x1, x2, y0, y1, y2 = _iterate_one(J, i, scale, d, rate, bits)
        w = num[i] / total
        u[0] += w * (v0 * x0 + v1 * y0)
        u[1] += w * (v0 * x1 + v1 * y1)
        u[2] += w * (v0 * x2 + v1 * y2)
    return u


# --------------------------------------------------------------------------------------------------
# resolved rate (pseudo-inverse) with a null-space term


@_njit
def mean_jacobian(J, w):
    """sum_i (w_i / sum w) J_i, (2, 3)."""
    total = 0.0
    for v in w:
        total += v
    out = np.zeros((2, 3))
    for i in range(J.shape[0]):
        f = w[i] / total
        for r in range(2):
            for c in range(3):
                out[r, c] += f * J[i, r, c]
    return out


@_inline
def _rank(r1, r2):
    """(rank of the 2x3 map with rows r1, r2 as numpy's pinv would see it, the cross product
    n = r1 x r2 (|n| = product of the singular values), |r1|^2 + |r2|^2 = sum of their squares)."""
    n = np.array([r1[1] * r2[2] - r1[2] * r2[1], r1[2] * r2[0] - r1[0] * r2[2], r1[0] * r2[1] - r1[1] * r2[0]])
    frob = _dot3(r1, r1) + _dot3(r2, r2)
    if frob == 0.0:
        return 0, n, frob
    # sigma_2 > rcond * sigma_1  <=>  sigma_1 sigma_2 > rcond sigma_1^2, and sigma_1^2 ~ frob
    if math.sqrt(_dot3(n, n)) > PINV_RCOND * frob:
        return 2, n, frob
    return 1, n, frob


@_njit
def pinv_solve(Jm, d):
    """``pinv(Jm) @ d`` for a 2x3 map, rank-aware like ``np.linalg.pinv`` (closed form)."""
    r1, r2 = Jm[0], Jm[1]
    rank, n, frob = _rank(r1, r2)
    if rank == 0:
        return np.zeros(3)
    if rank == 1:  # J = sigma a b^T: pinv(J) d = J^T d / sigma^2, sigma^2 = frob
        return (r1 * d[0] + r2 * d[1]) / frob
    # J^T (J J^T)^-1 d, with det(J J^T) = |r1 x r2|^2
    g00, g01, g11 = _dot3(r1, r1), _dot3(r1, r2), _dot3(r2, r2)
    det = _dot3(n, n)
    y0 = (g11 * d[0] - g01 * d[1]) / det
    y1 = (g00 * d[1] - g01 * d[0]) / det
    return r1 * y0 + r2 * y1


@_njit
def null_projection(Jm, z):
    """``(I - pinv(Jm) Jm) z``: z's part in the null space of the 2x3 map (closed form)."""
    r1, r2 = Jm[0], Jm[1]
    rank, n, frob = _rank(r1, r2)
    if rank == 0:
        return z.copy()
    if rank == 2:  # one-dimensional null space spanned by r1 x r2
        return n * (_dot3(n, z) / _dot3(n, n))
    r = r1 if _dot3(r1, r1) >= _dot3(r2, r2) else r2  # rank 1: the row space is the larger row's line
    return z - r * (_dot3(r, z) / _dot3(r, r))


# the secondary goals of the null-space term (``PseudoInverse(secondary=...)``)
SECONDARY_NONE, SECONDARY_LIMITS, SECONDARY_POSTURE = 0, 1, 2


@_inline
def _secondary_gradient(kind, posture, target, lo, hi):
    """z of the null-space term: the descent direction, in each joint's position relative to its
    half range, of the limit cost sum(s^4)/4 (``z = -s^3``, s: centre 0, limits +-1) or of the
    posture cost sum(t^2)/2 (``z = -t``, t = (posture - target) / half range); zeros for none."""
    z = np.zeros(posture.shape[0])
    for j in range(posture.shape[0]):
        if kind == SECONDARY_LIMITS:
            s = (posture[j] - (lo[j] + hi[j]) / 2) / ((hi[j] - lo[j]) / 2)
            z[j] = -(s * s * s)
        elif kind == SECONDARY_POSTURE:
            z[j] = -((posture[j] - target[j]) / ((hi[j] - lo[j]) / 2))
    return z


@_njit
def secondary_gradient(kind, posture, target, lo, hi):
    """``_secondary_gradient`` callable from Python (``PseudoInverse.secondary_gradient``)."""
    return _secondary_gradient(kind, posture, target, lo, hi)


@_njit
def pseudo_inverse(J, w, posture, d, damping, null_gain, lo, hi, kind, target):
    """Damped least squares on the weighted mean map plus the scaled null-space term of secondary
    goal ``kind`` (``PseudoInverse``), radians."""
    Jm = mean_jacobian(J, w)
    r1, r2 = Jm[0], Jm[1]
    if damping > 0.0:
        lam = damping * damping
        g00, g01, g11 = _dot3(r1, r1) + lam, _dot3(r1, r2), _dot3(r2, r2) + lam
        det = g00 * g11 - g01 * g01
        y0 = (g11 * d[0] - g01 * d[1]) / det
        y1 = (g00 * d[1] - g01 * d[0]) / det
        u = r1 * y0 + r2 * y1
    else:
        u = pinv_solve(Jm, d)
    size = math.sqrt(_dot3(u, u))
    if kind != SECONDARY_NONE and null_gain > 0.0 and size > 0.0:
        z = _secondary_gradient(kind, posture, target, lo, hi)
        u = u + (null_gain * size) * null_projection(Jm, z)
    return u


# --------------------------------------------------------------------------------------------------
# many episodes at once: one command per episode from its own match set J[offsets[a]:offsets[a + 1]]

# status per episode
HAS_MODEL, NO_MODEL, BAD_WEIGHTS = 0, 1, 2

_DEGREES = 180.0 / np.pi  # what np.degrees multiplies by


@_inline
def _segment_status(num, o0, o1):
    if o1 == o0:
        return NO_MODEL
    total = 0.0
    for i in range(o0, o1):
        total += num[i]
    return HAS_MODEL if total > 0.0 else BAD_WEIGHTS


@_inline
def _any_positive(w):
    for v in w:
        if v > 0.0:
            return True
    return False


@_inline
def _batch(one, J, num, fit, offsets, P, D, args, step, l1, gain):
    """Each episode a's command from its match set ``J[offsets[a]:offsets[a + 1]]``:
    ``one(J, num, fit, posture, d, args)`` (its raw command in degrees, the one-episode kernel's),
    rescaled to ``step`` (with the approach ``gain``: ``rescale``); and its status (``HAS_MODEL``,
    ``NO_MODEL``, ``BAD_WEIGHTS``). ``one`` is a compile-time constant of each entry point below."""
    A = D.shape[0]
    out = np.zeros((A, J.shape[2]))
    status = np.zeros(A, np.int64)
    for a in range(A):
        o0, o1 = offsets[a], offsets[a + 1]
        status[a] = _segment_status(num, o0, o1)
        if status[a] == HAS_MODEL:
            out[a] = rescale(one(J[o0:o1], num[o0:o1], fit[o0:o1], P[a], D[a], args), step, l1, gain)
    return out, status


@_inline
def _zero_joint_one(J, num, fit, posture, d, args):
    zero, singular_tol = args
    return zero_joint(J, num, d, zero, singular_tol) * _DEGREES


@_inline
def _zero_joint_nd_one(J, num, fit, posture, d, args):
    zero, singular_tol = args
    return zero_joint_nd(J, num, d, zero, singular_tol) * _DEGREES


@_inline
def _transpose_one(J, num, fit, posture, d, args):
    scale, rate, bits, radian = args
    u = transpose(J, num, scale, d, rate, bits)
    return u * _DEGREES if radian else u


@_inline
def _transpose_nd_one(J, num, fit, posture, d, args):
    scale, rate, bits, radian = args
    u = transpose_nd(J, num, scale, d, rate, bits)
    return u * _DEGREES if radian else u


@_inline
def _pseudo_inverse_one(J, num, fit, posture, d, args):
    damping, null_gain, lo, hi, kind, target = args
    w = fit if _any_positive(fit) else num
    return pseudo_inverse(J, w, posture, d, damping, null_gain, lo, hi, kind, target) * _DEGREES


@_inline
def _pseudo_inverse_nd_one(J, num, fit, posture, d, args):
    damping, null_gain, lo, hi, kind, target = args
    w = fit if _any_positive(fit) else num
    return pseudo_inverse_nd(J, w, posture, d, damping, null_gain, lo, hi, kind, target) * _DEGREES


# the batches: the paper's 2x3 maps (closed forms) and any other shape (``*_nd``); the zero-joint
# and transpose methods take no posture (D stands in for it)


@_njit
def zero_joint_batch(J, num, offsets, D, zero, singular_tol, step, l1, gain):
    return _batch(_zero_joint_one, J, num, num, offsets, D, D, (zero, singular_tol), step, l1, gain)


@_njit
def transpose_batch(J, num, offsets, D, scale, rate, bits, radian, step, l1, gain):
    return _batch(_transpose_one, J, num, num, offsets, D, D, (scale, rate, bits, radian), step, l1, gain)


@_njit
def pseudo_inverse_batch(J, num, fit, offsets, P, D, damping, null_gain, lo, hi, kind, target, step, l1, gain):
    return _batch(_pseudo_inverse_one, J, num, fit, offsets, P, D, (damping, null_gain, lo, hi, kind, target), step,
                  l1, gain)

# --------------------------------------------------------------------------------------------------
# any arm: J (M, d, n) (the zero-joint and transpose kernels: ``control._kernels_nd``)


@_njit
def pseudo_inverse_nd(J, w, posture, d, damping, null_gain, lo, hi, kind, target):
    """``PseudoInverse`` for any shape: damped least squares on the weighted mean map
    ``Jm^T (Jm Jm^T + damping^2 I)^-1 d`` (``pinv(Jm) d`` without damping), plus the scaled
    null-space term ``gain |u| (I - pinv(Jm) Jm) z`` of secondary goal ``kind``, radians."""
    M, dh, n = J.shape
    total = 0.0
    for v in w:
        total += v
    Jm = np.zeros((dh, n))
    for i in range(M):  # Jm += (w_i / total) J_i, entry by entry: the same operations, no temporaries
        f = w[i] / total
        for r in range(dh):
            for c in range(n):
                Jm[r, c] += f * J[i, r, c]
    if damping > 0.0:
        G = Jm @ Jm.T
        lam = damping * damping
        for r in range(dh):  # + lam * I, its zeros added too (so a -0.0 becomes 0.0 as it did)
            for c in range(dh):
                G[r, c] += lam if r == c else 0.0
        u = Jm.T @ np.linalg.solve(G, d)
    else:
        u = np.linalg.pinv(Jm) @ d
    size = math.sqrt(np.sum(u * u))
    if kind != SECONDARY_NONE and null_gain > 0.0 and size > 0.0:
        z = _secondary_gradient(kind, posture, target, lo, hi)
        u = u + (null_gain * size) * (z - np.linalg.pinv(Jm) @ (Jm @ z))
    return u


@_njit
def zero_joint_nd_batch(J, num, offsets, D, zero, singular_tol, step, l1, gain):
    return _batch(_zero_joint_nd_one, J, num, num, offsets, D, D, (zero, singular_tol), step, l1, gain)


@_njit
def transpose_nd_batch(J, num, offsets, D, scale, rate, bits, radian, step, l1, gain):
    return _batch(_transpose_nd_one, J, num, num, offsets, D, D, (scale, rate, bits, radian), step, l1, gain)


@_njit
def pseudo_inverse_nd_batch(J, num, fit, offsets, P, D, damping, null_gain, lo, hi, kind, target, step, l1, gain):
    return _batch(_pseudo_inverse_nd_one, J, num, fit, offsets, P, D, (damping, null_gain, lo, hi, kind, target), step,
                  l1, gain)

"""Compiled inner loops of the inverse controllers (``control.inverse``).

A reaching step inverts a match set of a few dozen 2x3 maps. Written with numpy, each controller
call is dozens of small array operations and a LAPACK call, about 80 us of dispatch around well
under 1 us of arithmetic; here each is one compiled loop over the M classifiers with the 2x2
algebra written out. ``tests/test_control.py`` checks every kernel against a plain numpy / LAPACK
statement of the same method (``np.linalg.solve``, ``np.linalg.pinv``, the literal iteration).

Conventions: ``J`` (M, 2, 3) C-contiguous float64, ``w`` (M,) non-negative weights with a positive
sum, ``d`` (2,) the wanted hand change. Commands come back as new (3,) arrays.

Any other arm (``J`` (M, d, n): d = 2 or 3 hand dimensions, n joints) takes the ``*_nd`` kernels at
the end: the zero-joint solves by Cramer's rule written out for d = 2 and 3 (partial-pivot
elimination in preallocated buffers for any other d), the transpose iteration by the 2x3 kernel's
binary doubling on the d x d Gram space, nothing allocated or handed to LAPACK per classifier; the
pseudo-inverse (one solve per step, on the mean map) with numba's linear algebra
(``np.linalg.solve``, ``np.linalg.pinv``). The paper's 2x3 shape keeps its closed forms, so its
results do not change.
"""

import math

import numba
import numpy as np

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
    rd0 = rate * d[0]
    rd1 = rate * d[1]
    v0, v1 = rd0, rd1
    p, q, s = b00, b01, b11
    for bit in bits:
        v0, v1 = v0 + (p * v0 + q * v1), v1 + (q * v0 + s * v1)
        p, q, s = p * p + q * q, q * (p + s), q * q + s * s
        if bit:
            v0, v1 = b00 * v0 + b01 * v1 + rd0, b01 * v0 + b11 * v1 + rd1
            p, q, s = b00 * p + b01 * q, b00 * q + b01 * s, b01 * q + b11 * s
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
# any arm: J (M, d, n)


@_inline
def _free(k, zero):
    """The column of the k-th free joint when joint ``zero`` is frozen (none when ``zero`` < 0)."""
    return k + 1 if zero >= 0 and k >= zero else k


@_njit
def _zero_joint_pivoted(J, d, zero, singular_tol, sols, ok):
    """``zero_joint_nd``'s solves for any d: Gaussian elimination with partial pivoting (LAPACK's
    getrf order: the largest pivot of each column, det = the pivots' product with the swaps' signs)
    in two preallocated buffers; classifier i's solution into ``sols[i]`` where it is not singular."""
    M, dh = J.shape[0], J.shape[1]
    A = np.empty((dh, dh))
    x = np.empty(dh)
    for i in range(M):
        size = 0.0
        for r in range(dh):
            for c in range(dh):
                a = J[i, r, _free(c, zero)]
                A[r, c] = a
                size += a * a
            x[r] = d[r]
        det = 1.0
        for k in range(dh):
            p = k
            big = abs(A[k, k])
            for r in range(k + 1, dh):
                if abs(A[r, k]) > big:
                    big = abs(A[r, k])
                    p = r
            if p != k:
                for c in range(dh):
                    A[k, c], A[p, c] = A[p, c], A[k, c]
                x[k], x[p] = x[p], x[k]
                det = -det
            det *= A[k, k]
            if big == 0.0:  # a zero column: det = 0, singular whatever the tolerance
                break
            for r in range(k + 1, dh):
                f = A[r, k] / A[k, k]
                for c in range(k + 1, dh):
                    A[r, c] -= f * A[k, c]
                x[r] -= f * x[k]
        if not abs(det) > singular_tol * max(size ** (dh / 2), 1e-300):
            continue
        for k in range(dh - 1, -1, -1):
            acc = x[k]
            for c in range(k + 1, dh):
                acc -= A[k, c] * x[c]
            x[k] = acc / A[k, k]
        for c in range(dh):
            sols[i, c] = x[c]
        ok[i] = True


@_njit
def zero_joint_nd(J, num, d, zero, singular_tol, pivoted=False):
    """Method (a) for n = d + 1 joints: freeze joint ``zero``, solve each classifier's d x d system
    of the other joints; numerosity-weighted mean over the non-singular ones (radians). Singular:
    |det| <= ``singular_tol`` times the block's size to the power d (its sum of squares ^ d/2).
    For n = d joints pass ``zero = -1``: nothing is frozen, each square system is solved as it is.

    Nothing is allocated or handed to LAPACK per classifier: d = 2 and d = 3 (every arm here) by
    Cramer's rule written out (for d = 2 the paper's ``zero_joint`` to the bit), any other d (or
    ``pivoted``) by ``_zero_joint_pivoted``. The weights are those of ``zero_joint``: num_i / total
    over the non-singular classifiers."""
    M, dh, n = J.shape
    if (n - 1 if zero >= 0 else n) != dh:
        raise ValueError("zero_joint_nd needs square systems: n = d + 1 joints with one frozen, or n = d with zero -1")
    u = np.zeros(n)
    sols = np.empty((M, dh))
    ok = np.zeros(M, np.bool_)
    if dh == 2 and not pivoted:
        f0, f1 = _free(0, zero), _free(1, zero)
        d0, d1 = d[0], d[1]
        for i in range(M):
            a, b, c, e = J[i, 0, f0], J[i, 0, f1], J[i, 1, f0], J[i, 1, f1]
            det = a * e - b * c
            if abs(det) > singular_tol * max(a * a + b * b + c * c + e * e, 1e-300):
                sols[i, 0] = (e * d0 - b * d1) / det
                sols[i, 1] = (a * d1 - c * d0) / det
                ok[i] = True
    elif dh == 3 and not pivoted:
        f0, f1, f2 = _free(0, zero), _free(1, zero), _free(2, zero)
        d0, d1, d2 = d[0], d[1], d[2]
        for i in range(M):
            a00, a01, a02 = J[i, 0, f0], J[i, 0, f1], J[i, 0, f2]
            a10, a11, a12 = J[i, 1, f0], J[i, 1, f1], J[i, 1, f2]
            a20, a21, a22 = J[i, 2, f0], J[i, 2, f1], J[i, 2, f2]
            c00 = a11 * a22 - a12 * a21  # the cofactors of the first row
            c01 = a12 * a20 - a10 * a22
            c02 = a10 * a21 - a11 * a20
            det = a00 * c00 + a01 * c01 + a02 * c02
            size = (a00 * a00 + a01 * a01 + a02 * a02 + a10 * a10 + a11 * a11 + a12 * a12 + a20 * a20 + a21 * a21
                    + a22 * a22)
            if abs(det) > singular_tol * max(size * math.sqrt(size), 1e-300):  # size ** (3/2)
                # x = adj(A) d / det, adj(A) = the cofactors' transpose
                sols[i, 0] = (c00 * d0 + (a02 * a21 - a01 * a22) * d1 + (a01 * a12 - a02 * a11) * d2) / det
                sols[i, 1] = (c01 * d0 + (a00 * a22 - a02 * a20) * d1 + (a02 * a10 - a00 * a12) * d2) / det
                sols[i, 2] = (c02 * d0 + (a01 * a20 - a00 * a21) * d1 + (a00 * a11 - a01 * a10) * d2) / det
                ok[i] = True
    else:
        _zero_joint_pivoted(J, d, zero, singular_tol, sols, ok)
    total = 0.0
    for i in range(M):
        if ok[i]:
            total += num[i]
    if not total > 0.0:
        return u
    for i in range(M):
        if ok[i]:
            w = num[i] / total
            for c in range(dh):
                u[_free(c, zero)] += w * sols[i, c]
    return u


@_inline
def _series2(J, i, scale, d, rate, bits):
    """``_iterate_one`` on a 2 x n map: classifier i's iterate as v of u = W^T v, W = scale J[i],
    by the same operations (the Gram entries summed over the n joints from the first on)."""
    n = J.shape[2]
    x, y = scale * J[i, 0, 0], scale * J[i, 1, 0]
    gxx, gxy, gyy = x * x, x * y, y * y
    for k in range(1, n):
        x, y = scale * J[i, 0, k], scale * J[i, 1, k]
        gxx += x * x
        gxy += x * y
        gyy += y * y
    b00 = 1.0 - rate * gxx
    b01 = -rate * gxy
    b11 = 1.0 - rate * gyy
    rd0 = rate * d[0]
    rd1 = rate * d[1]
    v0, v1 = rd0, rd1
    p, q, s = b00, b01, b11
    for bit in bits:
        v0, v1 = v0 + (p * v0 + q * v1), v1 + (q * v0 + s * v1)
        p, q, s = p * p + q * q, q * (p + s), q * q + s * s
        if bit:
            v0, v1 = b00 * v0 + b01 * v1 + rd0, b01 * v0 + b11 * v1 + rd1
            p, q, s = b00 * p + b01 * q, b00 * q + b01 * s, b01 * q + b11 * s
    return v0, v1


@_inline
def _series3(J, i, scale, d, rate, bits):
    """The same on a 3 x n map: v_n = sum_{k<n} B^k rate d with the symmetric 3x3 B = I - rate W W^T,
    B^k (a polynomial in B, so symmetric and commuting with B) kept as its six entries."""
    n = J.shape[2]
    x, y, z = scale * J[i, 0, 0], scale * J[i, 1, 0], scale * J[i, 2, 0]
    gxx, gxy, gxz, gyy, gyz, gzz = x * x, x * y, x * z, y * y, y * z, z * z
    for k in range(1, n):
        x, y, z = scale * J[i, 0, k], scale * J[i, 1, k], scale * J[i, 2, k]
        gxx += x * x
        gxy += x * y
        gxz += x * z
        gyy += y * y
        gyz += y * z
        gzz += z * z
    b00, b01, b02 = 1.0 - rate * gxx, -rate * gxy, -rate * gxz
    b11, b12, b22 = 1.0 - rate * gyy, -rate * gyz, 1.0 - rate * gzz
    rd0, rd1, rd2 = rate * d[0], rate * d[1], rate * d[2]
    v0, v1, v2 = rd0, rd1, rd2
    p00, p01, p02, p11, p12, p22 = b00, b01, b02, b11, b12, b22
    for bit in bits:
        v0, v1, v2 = (v0 + (p00 * v0 + p01 * v1 + p02 * v2), v1 + (p01 * v0 + p11 * v1 + p12 * v2),
                      v2 + (p02 * v0 + p12 * v1 + p22 * v2))
        p00, p01, p02, p11, p12, p22 = (p00 * p00 + p01 * p01 + p02 * p02, p00 * p01 + p01 * p11 + p02 * p12,
                                        p00 * p02 + p01 * p12 + p02 * p22, p01 * p01 + p11 * p11 + p12 * p12,
                                        p01 * p02 + p11 * p12 + p12 * p22, p02 * p02 + p12 * p12 + p22 * p22)
        if bit:
            v0, v1, v2 = (b00 * v0 + b01 * v1 + b02 * v2 + rd0, b01 * v0 + b11 * v1 + b12 * v2 + rd1,
                          b02 * v0 + b12 * v1 + b22 * v2 + rd2)
            p00, p01, p02, p11, p12, p22 = (b00 * p00 + b01 * p01 + b02 * p02, b00 * p01 + b01 * p11 + b02 * p12,
                                            b00 * p02 + b01 * p12 + b02 * p22, b01 * p01 + b11 * p11 + b12 * p12,
                                            b01 * p02 + b11 * p12 + b12 * p22, b02 * p02 + b12 * p12 + b22 * p22)
    return v0, v1, v2


@_njit
def _transpose_rows_general(J, scale, d, rate, bits):
    """Every classifier's iterate (M, n) for any d: the doubling of ``_series2`` on d x d buffers
    (B, B^k, their product, v and B^k v), allocated once per call."""
    M, dh, n = J.shape
    out = np.empty((M, n))
    B = np.empty((dh, dh))
    P = np.empty((dh, dh))
    T = np.empty((dh, dh))
    rd = np.empty(dh)
    v = np.empty(dh)
    t = np.empty(dh)
    for i in range(M):
        for a in range(dh):
            for b in range(dh):
                acc = (scale * J[i, a, 0]) * (scale * J[i, b, 0])
                for k in range(1, n):
                    acc += (scale * J[i, a, k]) * (scale * J[i, b, k])
                B[a, b] = (1.0 if a == b else 0.0) - rate * acc
            rd[a] = rate * d[a]
        P[:, :] = B
        v[:] = rd
        for bit in bits:
            for a in range(dh):  # v += B^k v
                acc = P[a, 0] * v[0]
                for b in range(1, dh):
                    acc += P[a, b] * v[b]
                t[a] = v[a] + acc
            v[:] = t
            for a in range(dh):  # B^2k = (B^k)^2
                for b in range(dh):
                    acc = P[a, 0] * P[0, b]
                    for c in range(1, dh):
                        acc += P[a, c] * P[c, b]
                    T[a, b] = acc
            P[:, :] = T
            if bit:
                for a in range(dh):  # v = B v + rate d
                    acc = B[a, 0] * v[0]
                    for b in range(1, dh):
                        acc += B[a, b] * v[b]
                    t[a] = acc + rd[a]
                v[:] = t
                for a in range(dh):  # B^k+1 = B B^k
                    for b in range(dh):
                        acc = B[a, 0] * P[0, b]
                        for c in range(1, dh):
                            acc += B[a, c] * P[c, b]
                        T[a, b] = acc
                P[:, :] = T
        for k in range(n):
            acc = v[0] * (scale * J[i, 0, k])
            for a in range(1, dh):
                acc += v[a] * (scale * J[i, a, k])
            out[i, k] = acc
    return out


@_njit
def transpose_nd_iterates(J, scale, d, rate, bits, general=False):
    """Every classifier's ``n``-step iterate (M, n) on maps of any shape (M, d, n), in the units of
    ``scale * J``: ``transpose_iterates`` for d x n (d = 2, 3 written out; any other d, or
    ``general``, on buffers: ``_transpose_rows_general``)."""
    M, dh, n = J.shape
    if dh == 2 and not general:
        out = np.empty((M, n))
        for i in range(M):
            v0, v1 = _series2(J, i, scale, d, rate, bits)
            for k in range(n):
                out[i, k] = v0 * (scale * J[i, 0, k]) + v1 * (scale * J[i, 1, k])
        return out
    if dh == 3 and not general:
        out = np.empty((M, n))
        for i in range(M):
            v0, v1, v2 = _series3(J, i, scale, d, rate, bits)
            for k in range(n):
                out[i, k] = v0 * (scale * J[i, 0, k]) + v1 * (scale * J[i, 1, k]) + v2 * (scale * J[i, 2, k])
        return out
    return _transpose_rows_general(J, scale, d, rate, bits)


@_njit
def transpose_nd(J, num, scale, d, rate, bits):
    """Method (b) for any shape: per classifier the ``n``-step iterate of ``u += rate W^T (d - W u)``
    from 0 with W = scale J_i (``bits``: n's binary digits after the leading 1, ``_doubling_bits``);
    numerosity-weighted mean (units of ``scale * J``).

    The paper's closed form on a d x n map: the iterate stays in W's row space, u = W^T v, and
    ``v_n = sum_{k<n} B^k rate d`` with the symmetric d x d ``B = I - rate W W^T``, built by binary
    doubling (``TransposeInverse.iterate``): about 2 log2(n) steps of d x d algebra, nothing
    allocated per classifier. For d = 2 these are ``transpose``'s operations, the Gram entries summed
    over the n joints (on a 2x3 map its result to the bit); the literal loop is
    ``TransposeInverse.iterate_reference``."""
    M, dh, n = J.shape
    total = 0.0
    for v in num:
        total += v
    u = np.zeros(n)
    if dh == 2:
        for i in range(M):
            v0, v1 = _series2(J, i, scale, d, rate, bits)
            w = num[i] / total
            for k in range(n):
                u[k] += w * (v0 * (scale * J[i, 0, k]) + v1 * (scale * J[i, 1, k]))
    elif dh == 3:
        for i in range(M):
            v0, v1, v2 = _series3(J, i, scale, d, rate, bits)
            w = num[i] / total
            for k in range(n):
                u[k] += w * (v0 * (scale * J[i, 0, k]) + v1 * (scale * J[i, 1, k]) + v2 * (scale * J[i, 2, k]))
    else:
        rows = _transpose_rows_general(J, scale, d, rate, bits)
        for i in range(M):
            w = num[i] / total
            for k in range(n):
                u[k] += w * rows[i, k]
    return u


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

"""Compiled inner loops of two inverse controllers on any arm (``J`` (M, d, n): d hand dimensions,
n joints), re-exported by ``control._kernels`` (whose conventions they keep): the zero-joint
method's per-classifier solves (``zero_joint_nd``) and the transpose method's iterates
(``transpose_nd``, ``transpose_nd_iterates``). Nothing is allocated or handed to LAPACK per
classifier: d = 2 and 3 (every arm here) are written out, Cramer's rule and the paper kernel's
binary doubling on the d x d Gram space (for d = 2 the 2x3 kernels' own operations, so a 2x3 map
gives their results to the bit); any other d runs the same algebra on preallocated buffers.
``tests/control/test_control_nd.py`` checks them against ``np.linalg.solve`` per classifier and the
literal iteration (``TransposeInverse.iterate_reference``).
"""

import math

import numba
import numpy as np

_njit = numba.njit(cache=True, nogil=True)
_inline = numba.njit(cache=True, nogil=True, inline="always")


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
def doubling2(b00, b01, b11, rd0, rd1, bits):
    """v = sum_{k<n} B^k (rd0, rd1) for the symmetric 2x2 B = [[b00, b01], [b01, b11]] by binary
    doubling (``bits``: n's binary digits after the leading 1): the paper kernel's series, shared by
    its 2x3 form (``control._kernels._iterate_one``) and the 2 x n one here."""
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
    return doubling2(b00, b01, b11, rate * d[0], rate * d[1], bits)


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

"""Classifier conditions: where in the (normalised) condition space a classifier applies.

Three kinds share one representation (centre ``c``, stretches ``s``, plane-rotation angles):

* ``ellipsoid``: the rotating hyperellipsoid of Butz, Lanzi & Wilson (2006/2008). With ``R`` the
  product of the ``k(k-1)/2`` plane rotations, ``d2 = || diag(1/s) R^T (x - c) ||^2``.
* ``axis_ellipsoid``: the same without rotation (all angles fixed at zero).
* ``interval``: the axis-parallel box ``|x_i - c_i| <= s_i``; ``d2 = max_i ((x_i - c_i)/s_i)^2``,
  so that "matches if d2 < 1" and "activity exp(-d2)" hold for every kind.

A classifier matches if ``d2 < 1``; its activity is ``exp(-d2)``. The matrix
``A = diag(1/s) R^T`` is cached per classifier (``Population.transform``), so matching costs one
small matrix-vector product per classifier.
"""
import math

import numpy as np

from ._jit import njit, njit_inline

ELLIPSOID, AXIS_ELLIPSOID, INTERVAL = 0, 1, 2
KINDS = {"ellipsoid": ELLIPSOID, "axis_ellipsoid": AXIS_ELLIPSOID, "interval": INTERVAL}


def n_angles(k, kind):
    """Number of rotation angles a ``k``-dimensional condition of this kind carries."""
    return k * (k - 1) // 2 if kind == ELLIPSOID else 0


@njit_inline
def identity(k):
    """``np.eye(k)``, by loops: numba's ``np.eye`` compiles half a dozen helpers of its own."""
    eye = np.empty((k, k))
    for r in range(k):
        for c in range(k):
            eye[r, c] = 1.0 if r == c else 0.0
    return eye


@njit
def rotation_matrix(angles, k):
    """``R = G(0,1) G(0,2) ... G(k-2,k-1)``: the plane rotations applied in lexicographic order."""
    rot = identity(k)
    a = 0
    for i in range(k):
        for j in range(i + 1, k):
            cs = math.cos(angles[a])
            sn = math.sin(angles[a])
            # rot <- rot @ G(i, j, angle): only columns i and j change.
            for r in range(k):
                ri = rot[r, i]
                rj = rot[r, j]
                rot[r, i] = cs * ri + sn * rj
                rot[r, j] = -sn * ri + cs * rj
            a += 1
    return rot


@njit
def write_transform(transform, stretch, angles, kind):
    """Fill ``transform`` (k, k) with ``diag(1/s) R^T`` (or ``diag(1/s)`` without rotation)."""
    k = stretch.shape[0]
    if kind == ELLIPSOID:
        rot = rotation_matrix(angles, k)
        for i in range(k):
            for j in range(k):
                transform[i, j] = rot[j, i] / stretch[i]
    else:
        for i in range(k):
            for j in range(k):
                transform[i, j] = 0.0
            transform[i, i] = 1.0 / stretch[i]


@njit_inline
def distance2(x, center, stretch, transform, i, kind, k):
    """Squared scaled distance of ``x`` (k,) from the centre of condition row ``i`` (< 1: matches).

    Takes the population's whole arrays and a row index: slicing out row views in the hot loop
    costs more than the arithmetic.
    """
    if kind == ELLIPSOID:
        return ellipsoid_distance2(x, center, transform, i, k)
    d2 = 0.0
    if kind == AXIS_ELLIPSOID:
        for a in range(k):
            z = (x[a] - center[i, a]) / stretch[i, a]
            d2 += z * z
    else:
        for a in range(k):
            z = (x[a] - center[i, a]) / stretch[i, a]
            z = z * z
            if z > d2:
                d2 = z
    return d2


@njit_inline
def ellipsoid_distance2(x, center, transform, i, k):
    """``|A_i (x - c_i)|^2`` for the rotating ellipsoid of row ``i``. Each sum starts with its first
    term rather than with 0.0: ``0.0 + t`` is ``t`` but for the sign of a zero, which the squares
    drop, so the result is the same bit for bit, with one addition fewer (``k >= 1``)."""
    z = transform[i, 0, 0] * (x[0] - center[i, 0])
    for b in range(1, k):
        z += transform[i, 0, b] * (x[b] - center[i, b])
    d2 = z * z
    for a in range(1, k):
        z = transform[i, a, 0] * (x[0] - center[i, 0])
        for b in range(1, k):
            z += transform[i, a, b] * (x[b] - center[i, b])
        d2 += z * z
    return d2


@njit
def largest_singular_value(m):
    """Spectral norm of a small square matrix (Jacobi eigenvalues of ``m^T m``; no LAPACK needed)."""
    k = m.shape[0]
    a = np.empty((k, k))            # m^T m, by loops: numba's matrix product would compile BLAS glue
    for p in range(k):
        for q in range(k):
            acc = 0.0
            for r in range(k):
                acc += m[r, p] * m[r, q]
            a[p, q] = acc
    for _sweep in range(60):
        off = 0.0
        for p in range(k):
            for q in range(p + 1, k):
                off += a[p, q] * a[p, q]
        if off < 1e-30:
            break
        for p in range(k):
            for q in range(p + 1, k):
                if a[p, q] == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * a[p, q])
                t = (1.0 if theta >= 0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for r in range(k):
                    arp = a[r, p]
                    arq = a[r, q]
                    a[r, p] = c * arp - s * arq
                    a[r, q] = s * arp + c * arq
                for r in range(k):
                    apr = a[p, r]
                    aqr = a[q, r]
                    a[p, r] = c * apr - s * aqr
                    a[q, r] = s * apr + c * aqr
    best = 0.0
    for i in range(k):
        if a[i, i] > best:
            best = a[i, i]
    return math.sqrt(best)


@njit
def contains(c_out, s_out, a_out, c_in, s_in, ang_in, kind):
    """Whether condition *out* contains condition *in* (used by GA subsumption).

    Ellipsoids: *in* is ``c_in + T_in u`` for ``|u| <= 1`` with ``T_in = R_in diag(s_in)``; it lies in
    *out* when ``|A_out (c_in - c_out) + A_out T_in u| <= 1`` for all such ``u``. We use the
    sufficient (conservative) test ``|A_out (c_in - c_out)| + sigma_max(A_out T_in) <= 1``: it never
    claims containment that does not hold, and it is exact for concentric ellipsoids (so a copy is
    always contained in its parent). Intervals: the exact per-dimension test.
    """
    k = c_out.shape[0]
    tol = 1e-9
    if kind == INTERVAL:
        for i in range(k):
            if c_in[i] - s_in[i] < c_out[i] - s_out[i] - tol:
                return False
            if c_in[i] + s_in[i] > c_out[i] + s_out[i] + tol:
                return False
        return True
    # |A_out (c_in - c_out)| first: if the centre is already outside, no spread can help (the
    # sum below is at least this term). Returns exactly what the full test would.
    b2 = 0.0
    for i in range(k):
        z = 0.0
        for j in range(k):
            z += a_out[i, j] * (c_in[j] - c_out[j])
        b2 += z * z
    b = math.sqrt(b2)
    if b > 1.0 + tol:
        return False
    if kind == ELLIPSOID:
        rot_in = rotation_matrix(ang_in, k)
    else:
        rot_in = identity(k)
    m = np.empty((k, k))
    for i in range(k):
        for j in range(k):
            acc = 0.0
            for r in range(k):
                acc += a_out[i, r] * rot_in[r, j]
            m[i, j] = acc * s_in[j]
    # sigma_max(m) >= every column norm: a clear miss needs no eigenvalues. The margin (1e-9,
    # relative) is far above the rounding of either estimate, so this never decides a case the
    # Jacobi value below would decide the other way.
    col = 0.0
    for j in range(k):
        c2 = 0.0
        for i in range(k):
            c2 += m[i, j] * m[i, j]
        if c2 > col:
            col = c2
    if b + math.sqrt(col) * (1.0 - 1e-9) > (1.0 + tol) * (1.0 + 1e-9):
        return False
    return b + largest_singular_value(m) <= 1.0 + tol

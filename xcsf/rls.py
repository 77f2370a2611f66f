"""Recursive least squares for the classifiers' linear predictions.

All ``m`` outputs of a classifier share its input ``phi = [x0, y]`` and therefore one gain matrix
``P``; the weights ``W`` have one row per output. The gain update is written in Joseph form and
symmetrised afterwards: the textbook form ``P - k (P phi)^T`` loses symmetry and positive
definiteness over long runs on narrow classifiers (whose inputs barely vary). A gain matrix that
still degenerates (non-finite or a non-positive diagonal) is reset to ``delta * I``.

The loops are written out (no temporaries, no BLAS calls): ``p`` is tiny and this runs for every
classifier of every match set.
"""
import math

from ._jit import njit, njit_inline


@njit
def reset_gain(gain, delta):
    p = gain.shape[0]
    for i in range(p):
        for j in range(p):
            gain[i, j] = 0.0
        gain[i, i] = delta


@njit_inline
def rls_update(weights, gains, c, phi, target, lam, delta, scratch):
    """One RLS step on classifier ``c``'s ``weights[c]`` (m, p) and ``gains[c]`` (p, p), in place.

    ``scratch`` is a work array of at least ``4 p + p p`` floats.
    """
    m, p = weights.shape[1], weights.shape[2]
    g_phi = scratch[:p]             # P phi
    k = scratch[p:2 * p]            # gain vector
    phi_g = scratch[2 * p:3 * p]    # phi^T P
    left_phi = scratch[3 * p:4 * p]
    left = scratch[4 * p:4 * p + p * p]   # (I - k phi^T) P, row-major
    denom = lam
    for i in range(p):
        acc = 0.0
        acc2 = 0.0
        for j in range(p):
            acc += gains[c, i, j] * phi[j]
            acc2 += phi[j] * gains[c, j, i]
        g_phi[i] = acc
        phi_g[i] = acc2
        denom += phi[i] * acc
    for i in range(p):
        k[i] = g_phi[i] / denom
    for o in range(m):
        err = target[o]
        for j in range(p):
            err -= weights[c, o, j] * phi[j]
        for j in range(p):
            weights[c, o, j] += k[j] * err
    # Joseph form: P' = [(I - k phi^T) P (I - phi k^T) + lam k k^T] / lam
    for i in range(p):
        for j in range(p):
            left[i * p + j] = gains[c, i, j] - k[i] * phi_g[j]
    for i in range(p):
        acc = 0.0
        for r in range(p):
            acc += left[i * p + r] * phi[r]
        left_phi[i] = acc
    healthy = True
    for i in range(p):
        for j in range(i, p):
            # new[i, j] = left[i, j] - (left phi)[i] k[j]; symmetrised
            a = left[i * p + j] - left_phi[i] * k[j]
            b = left[j * p + i] - left_phi[j] * k[i]
            v = 0.5 * (a + b) / lam + k[i] * k[j]
            if not math.isfinite(v):
                healthy = False
            gains[c, i, j] = v
            gains[c, j, i] = v
        if not gains[c, i, i] > 0.0:
            healthy = False
    if not healthy:
        reset_gain(gains[c], delta)


@njit_inline
def linear_output(weights, c, phi, o):
    """Output ``o`` of classifier ``c``'s linear prediction ``weights[c] @ phi``."""
    acc = 0.0
    for j in range(phi.shape[0]):
        acc += weights[c, o, j] * phi[j]
    return acc

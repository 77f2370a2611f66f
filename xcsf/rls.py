"""Recursive least squares for the classifiers' linear predictions.

All ``m`` outputs of a classifier share its input ``phi = [x0, y]`` and therefore one gain matrix
``P``; the weights ``W`` have one row per output. The gain update is written in Joseph form and
symmetrised afterwards: the textbook form ``P - k (P phi)^T`` loses symmetry and positive
definiteness over long runs on narrow classifiers (whose inputs barely vary). A gain matrix that
still degenerates (non-finite or a non-positive diagonal) is reset to ``delta * I``.

The gain step runs for a *block* of classifiers at once, the classifier being the last (fastest)
index of every work array: each line below is one step of the RLS update applied to the whole
block, so the innermost loops run across classifiers and vectorise (the match set's update,
``learning.update_members``). ``rls_update`` is the same step for one classifier.

Gain matrices are kept exactly symmetric (the update writes both halves with one value, and every
other writer keeps that), so ``phi^T P`` is ``P phi`` bit for bit and is computed once.
"""
import math

from ._jit import local_array, njit, njit_inline


@njit
def reset_gain(gain, delta):
    p = gain.shape[0]
    for i in range(p):
        for j in range(p):
            gain[i, j] = 0.0
        gain[i, i] = delta


@njit_inline
def gain_step(g, h, gp, kv, lp, denom, ok, cnt, lam, p):
    """The RLS gain vectors and new gain matrices of the block's classifiers ``a < cnt``, in place.

    In: ``g[:, :, a]`` the gain matrix ``P`` (p, p), ``h[:, a]`` the input ``phi``. Out:
    ``g[:, :, a]`` the new ``P``, ``kv[:, a]`` the gain vector ``k``, ``ok[a]`` 0.0 if the new
    ``P`` degenerated. ``gp``, ``lp`` (p, block) and ``denom`` (block) are work arrays.
    """
    for a in range(cnt):
        denom[a] = lam
        ok[a] = 1.0
    # P phi, and the denominator lam + phi^T P phi
    for r in range(p):
        for a in range(cnt):
            gp[r, a] = 0.0
        for j in range(p):
            for a in range(cnt):
                gp[r, a] += g[r, j, a] * h[j, a]
        for a in range(cnt):
            denom[a] += h[r, a] * gp[r, a]
    # the gain vector k = P phi / denominator
    for r in range(p):
        for a in range(cnt):
            kv[r, a] = gp[r, a] / denom[a]
    # Joseph form: P' = [(I - k phi^T) P (I - phi k^T) + lam k k^T] / lam, symmetrised.
    # First left = (I - k phi^T) P (into g), then (left phi)
    for r in range(p):
        for j in range(p):
            for a in range(cnt):
                g[r, j, a] -= kv[r, a] * gp[j, a]
    for r in range(p):
        for a in range(cnt):
            lp[r, a] = 0.0
        for j in range(p):
            for a in range(cnt):
                lp[r, a] += g[r, j, a] * h[j, a]
    # P'[r, j] = 0.5 (left[r, j] - lp[r] k[j] + left[j, r] - lp[j] k[r]) / lam + k[r] k[j]; the
    # entries (r, j) and (j, r) read here are not yet overwritten (both indices >= r)
    for r in range(p):
        for j in range(r, p):
            for a in range(cnt):
                v = 0.5 * ((g[r, j, a] - lp[r, a] * kv[j, a]) + (g[j, r, a] - lp[j, a] * kv[r, a]))
                if lam != 1.0:
                    v /= lam
                v += kv[r, a] * kv[j, a]
                if not math.isfinite(v) or (j == r and not v > 0.0):
                    ok[a] = 0.0
                g[r, j, a] = v
                g[j, r, a] = v


@njit_inline
def weights_step(weights, i, h, kv, a, target, p):
    """``W += k (y - W phi)^T`` for classifier ``i`` (block column ``a`` of ``h`` and ``kv``)."""
    for o in range(weights.shape[1]):
        err = target[o]
        for j in range(p):
            err -= weights[i, o, j] * h[j, a]
        for j in range(p):
            weights[i, o, j] += kv[j, a] * err


@njit
def rls_update(weights, gains, c, phi, target, lam, delta, scratch):
    """One RLS step on classifier ``c``'s ``weights[c]`` (m, p) and ``gains[c]`` (p, p), in place:
    ``gain_step`` and ``weights_step`` for a block of one.

    ``scratch`` is a work array of at least ``4 p + p p`` floats.
    """
    p = weights.shape[2]
    h = scratch[:p].reshape((p, 1))
    g = scratch[p:p + p * p].reshape((p, p, 1))
    gp = scratch[p + p * p:2 * p + p * p].reshape((p, 1))
    kv = scratch[2 * p + p * p:3 * p + p * p].reshape((p, 1))
    lp = scratch[3 * p + p * p:4 * p + p * p].reshape((p, 1))
    denom = local_array(1)
    ok = local_array(1)
    for j in range(p):
        h[j, 0] = phi[j]
        for r in range(p):
            g[r, j, 0] = gains[c, r, j]
    gain_step(g, h, gp, kv, lp, denom, ok, 1, lam, p)
    weights_step(weights, c, h, kv, 0, target, p)
    for r in range(p):
        for j in range(p):
            gains[c, r, j] = g[r, j, 0]
    if ok[0] == 0.0:
        reset_gain(gains[c], delta)


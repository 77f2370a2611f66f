"""Recursive least squares for the classifiers' linear predictions.

All ``m`` outputs of a classifier share its input ``phi = [x0, y]`` and therefore one gain matrix
``P``; the weights ``W`` have one row per output. The gain update is written in Joseph form and
symmetrised afterwards: the textbook form ``P - k (P phi)^T`` loses symmetry and positive
definiteness over long runs on narrow classifiers (whose inputs barely vary). A gain matrix that
still degenerates (non-finite or a non-positive diagonal) is reset to ``delta * I``.

``gain_step`` and ``weights_step`` are the update of one classifier, written as the formulas
read; ``learning.update_members`` runs them for the whole match set (compiled for the model's
``p``, so that LLVM unrolls them and vectorises the loop over the members), ``rls_update`` for one
classifier.

Gain matrices are kept exactly symmetric (the update writes both halves with one value, and every
other writer keeps that), so ``phi^T P`` is ``P phi`` bit for bit and is computed once.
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
def gain_step(g, h, gp, kv, lp, lam, p):
    """The RLS gain vector and the new gain matrix of one classifier; False if it degenerated.

    In: ``g`` the gain matrix ``P`` (p, p), ``h`` the input ``phi`` (p,). Out: ``g`` the new
    ``P``, ``kv`` the gain vector ``k``. ``gp``, ``lp`` (p,) are work arrays.
    """
    # P phi, and the denominator lam + phi^T P phi
    denom = lam
    for r in range(p):
        acc = 0.0
        for j in range(p):
            acc += g[r, j] * h[j]
        gp[r] = acc
        denom += h[r] * acc
    for r in range(p):
        kv[r] = gp[r] / denom
    # Joseph form: P' = [(I - k phi^T) P (I - phi k^T) + lam k k^T] / lam, symmetrised.
    # First left = (I - k phi^T) P (into g), then left phi
    for r in range(p):
        for j in range(p):
            g[r, j] -= kv[r] * gp[j]
    for r in range(p):
        acc = 0.0
        for j in range(p):
            acc += g[r, j] * h[j]
        lp[r] = acc
    # P'[r, j] = 0.5 (left[r, j] - lp[r] k[j] + left[j, r] - lp[j] k[r]) / lam + k[r] k[j]; the
    # entries (r, j) and (j, r) read here are not yet overwritten (both indices >= r)
    ok = True
    for r in range(p):
        for j in range(r, p):
            v = 0.5 * ((g[r, j] - lp[r] * kv[j]) + (g[j, r] - lp[j] * kv[r]))
            if lam != 1.0:
                v /= lam
            v += kv[r] * kv[j]
            ok = ok and math.isfinite(v) and (j != r or v > 0.0)
            g[r, j] = v
            g[j, r] = v
    return ok


@njit_inline
def weights_step(weights, i, h, kv, target, p):
    """``W += k (y - W phi)^T`` for classifier ``i``."""
    for o in range(weights.shape[1]):
        err = target[o]
        for j in range(p):
            err -= weights[i, o, j] * h[j]
        for j in range(p):
            weights[i, o, j] += kv[j] * err


@njit
def rls_update(weights, gains, c, phi, target, lam, delta, scratch):
    """One RLS step on classifier ``c``'s ``weights[c]`` (m, p) and ``gains[c]`` (p, p), in place
    (``gain_step`` and ``weights_step``).

    ``scratch`` is a work array of at least ``4 p + p p`` floats.
    """
    p = weights.shape[2]
    g = scratch[:p * p].reshape((p, p))
    gp = scratch[p * p:p * p + p]
    kv = scratch[p * p + p:p * p + 2 * p]
    lp = scratch[p * p + 2 * p:p * p + 3 * p]
    for r in range(p):
        for j in range(p):
            g[r, j] = gains[c, r, j]
    ok = gain_step(g, phi, gp, kv, lp, lam, p)
    weights_step(weights, c, phi, kv, target, p)
    for r in range(p):
        for j in range(p):
            gains[c, r, j] = g[r, j]
    if not ok:
        reset_gain(gains[c], delta)

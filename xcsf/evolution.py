"""The steady-state GA in the match set: selection, crossover, mutation, subsumption, deletion.

Selection is the set-size-proportionate tournament of Butz, Sastry & Goldberg (2005): a tournament
of ``max(1, round(tau * s))`` micro-classifiers drawn without replacement from the ``s``
micro-classifiers of the match set; the highest micro-fitness ``F/num`` wins (the first drawn wins
a tie). During compaction crossover and mutation are off, so offspring are copies of their
parents that subsumption or the identical-condition merge fold back in (condensation).
"""
import numpy as np
from numba.extending import overload

from ._jit import njit
from .conditions import ELLIPSOID, contains, identity, rotation_matrix, write_transform
from .population import COMPACTING, N_MACRO, N_MICRO, commit_new_row, copy_row, delete_excess, remove_row
from .rls import reset_gain


def draw_below(rng, n):
    """``rng.integers(0, n)`` for ``n >= 1``: the same draw from the same bits.

    Compiled, ``Generator.integers`` allocates a one-element array per call (about 60 ns, more
    than the draw); the overload below calls the very routine numba's ``integers`` uses (Lemire's
    bounded integers on the bit generator) without the array. Plain Python (``NUMBA_DISABLE_JIT``)
    runs this function itself.
    """
    return rng.integers(0, n)


@overload(draw_below, jit_options={"cache": True, "nogil": True})
def _draw_below_compiled(rng, n):
    from numba.np.random import random_methods as rm

    def impl(rng, n):
        # numba's Generator.integers(0, n) with dtype int64: high = n - 1, range = high - low;
        # random_bounded_uint64_fill for one value
        r = np.int64(n) - np.int64(1)
        if r == 0:
            return np.int64(0)
        if r <= 0xFFFFFFFF:
            if r == 0xFFFFFFFF:
                return np.int64(rm.next_uint32(rng.bit_generator))
            return np.int64(rm.buffered_bounded_lemire_uint32(rng.bit_generator, r))
        return np.int64(rm.bounded_lemire_uint64(rng.bit_generator, r))
    return impl


@njit
def tournament(pop, prm, mset, n_match, micro_buf, rng):
    size = 0
    for a in range(n_match):
        cl = mset[a]
        for _ in range(pop.numerosity[cl]):
            micro_buf[size] = cl
            size += 1
    n_draw = max(1, int(round(prm.tau * size)))
    best = -1
    best_f = -1.0
    for s in range(n_draw):
        j = s + draw_below(rng, size - s)
        cl = micro_buf[j]
        micro_buf[j] = micro_buf[s]
        micro_buf[s] = cl
        f = pop.fitness[cl] / pop.numerosity[cl]
        if f > best_f:
            best_f = f
            best = cl
    return best


@njit
def crossover(pop, a, b, rng):
    """Uniform crossover of the rows ``a`` and ``b`` over centre, stretch and angle alleles."""
    k = pop.center.shape[1]
    for d in range(k):
        if rng.random() < 0.5:
            t = pop.center[a, d]
            pop.center[a, d] = pop.center[b, d]
            pop.center[b, d] = t
        if rng.random() < 0.5:
            t = pop.stretch[a, d]
            pop.stretch[a, d] = pop.stretch[b, d]
            pop.stretch[b, d] = t
    for d in range(pop.angle.shape[1]):
        if rng.random() < 0.5:
            t = pop.angle[a, d]
            pop.angle[a, d] = pop.angle[b, d]
            pop.angle[b, d] = t


@njit
def mutate(pop, prm, i, rng):
    """Shape-aware mutation of row ``i``; each allele mutates with probability ``mu``.

    The centre moves by ``R diag(s) u`` with ``u_d ~ U[-1, 1)`` on the mutated dimensions (so the step
    follows the ellipsoid's own axes and size), clipped to [0, 1]; a stretch is multiplied by
    U[1, 2] or U[0.5, 1] with equal chance; an angle moves by U[-angle_step, angle_step).
    """
    k = pop.center.shape[1]
    u = np.zeros(k)
    moved = False
    for d in range(k):
        if rng.random() < prm.mu:
            u[d] = 2.0 * rng.random() - 1.0
            moved = True
    if moved:
        if prm.kind == ELLIPSOID:
            rot = rotation_matrix(pop.angle[i], k)
        else:
            rot = identity(k)
        for r in range(k):
            step = 0.0
            for d in range(k):
                step += rot[r, d] * pop.stretch[i, d] * u[d]
            pop.center[i, r] = min(1.0, max(0.0, pop.center[i, r] + step))
    for d in range(k):
        if rng.random() < prm.mu:
            if rng.random() < 0.5:
                pop.stretch[i, d] *= 1.0 + rng.random()
            else:
                pop.stretch[i, d] *= 0.5 + 0.5 * rng.random()
    for d in range(pop.angle.shape[1]):
        if rng.random() < prm.mu:
            a = pop.angle[i, d] + (2.0 * rng.random() - 1.0) * prm.angle_step
            pop.angle[i, d] = a % (2.0 * np.pi)


@njit
def can_subsume(pop, prm, parent):
    return pop.experience[parent] > prm.theta_sub and pop.error[parent] < prm.eps0


@njit
def set_subsumption(pop, prm, mset, n_match, d2buf):
    """Set subsumption (XCS's action-set subsumption, Wilson 1998; here in the match set during
    compaction): the most general member (largest volume) that is accurate and experienced
    (``can_subsume``) absorbs the numerosity of every member whose condition it contains, and those
    are removed. ``mset[:n_match]`` and ``d2buf`` follow the rows that move; returns the new size."""
    k = pop.center.shape[1]
    best, best_volume = -1, 0.0
    for a in range(n_match):
        i = mset[a]
        if can_subsume(pop, prm, i):
            volume = 1.0
            for d in range(k):
                volume *= pop.stretch[i, d]
            if best < 0 or volume > best_volume:
                best, best_volume = i, volume
    if best < 0:
        return n_match
    victims = np.empty(n_match, np.int64)
    n_victims = 0
    for a in range(n_match):
        j = mset[a]
        if j != best and contains(pop.center[best], pop.stretch[best], pop.transform[best],
                                  pop.center[j], pop.stretch[j], pop.angle[j], prm.kind):
            victims[n_victims] = j
            n_victims += 1
    # highest row first: remove_row moves the last row into the gap, never a victim still to go
    order = np.sort(victims[:n_victims])[::-1]
    for j in order:
        absorbed = pop.numerosity[j]
        pop.numerosity[best] += absorbed
        last = pop.meta[N_MACRO] - 1
        remove_row(pop, j)
        pop.meta[N_MICRO] += absorbed      # the micro-classifiers live on in the subsumer
        d2buf[j] = d2buf[last]
        if best == last:
            best = j
        for a in range(n_match):
            if mset[a] == j:
                mset[a] = -1
            elif mset[a] == last:
                mset[a] = j
    kept = 0
    for a in range(n_match):
        if mset[a] >= 0:
            mset[kept] = mset[a]
            kept += 1
    return kept


@njit
def insert_offspring(pop, prm, child, p1, p2):
    """Subsume the offspring in row ``child`` into an accurate, experienced parent, or add it."""
    if prm.subsumption:
        for parent in (p1, p2):
            if can_subsume(pop, prm, parent) and contains(
                    pop.center[parent], pop.stretch[parent], pop.transform[parent],
                    pop.center[child], pop.stretch[child], pop.angle[child], prm.kind):
                pop.numerosity[parent] += 1
                pop.meta[1] += 1
                pop.numerosity[child] = 0
                return
    commit_new_row(pop)


@njit
def inherit_weights(weights, center, child, p1, p2, x0):
    """Offspring weights: the mean of the parents' linear functions, in the child's coordinates.

    Classic XCSF predicts from ``[x0, x - c]``, so a weight vector means a different function around
    a different centre: copied unchanged to a child whose centre moved by ``dc``, it would shift the
    prediction by ``w . dc``. The offset weight takes that shift back, so the child inherits exactly
    what its parents predicted (with ``p1 == p2``, one parent's function).
    """
    m, p = weights.shape[1], weights.shape[2]
    for o in range(m):
        w0 = 0.0
        for par in (p1, p2):
            shift = 0.0
            for j in range(p - 1):
                shift += weights[par, o, j + 1] * (center[child, j] - center[par, j])
            w0 += weights[par, o, 0] + shift / x0
        weights[child, o, 0] = 0.5 * w0
        for j in range(1, p):
            weights[child, o, j] = 0.5 * (weights[p1, o, j] + weights[p2, o, j])


@njit
def run_ga(pop, prm, mset, n_match, t, micro_buf, votes, rng):
    """One GA event in the match set ``mset[:n_match]`` at iteration ``t``."""
    for a in range(n_match):
        pop.timestamp[mset[a]] = t
    p1 = tournament(pop, prm, mset, n_match, micro_buf, rng)
    p2 = tournament(pop, prm, mset, n_match, micro_buf, rng)
    compacting = pop.meta[COMPACTING] != 0
    # offspring are built in the two rows after the population
    c1 = pop.meta[N_MACRO]
    c2 = c1 + 1
    copy_row(pop, p1, c1)
    copy_row(pop, p2, c2)
    crossed = (not compacting) and rng.random() < prm.chi
    if crossed:
        crossover(pop, c1, c2, rng)
        for o in range(pop.weights.shape[1]):
            for j in range(pop.weights.shape[2]):
                mean_w = 0.5 * (pop.weights[p1, o, j] + pop.weights[p2, o, j])
                pop.weights[c1, o, j] = mean_w
                pop.weights[c2, o, j] = mean_w
        mean_e = 0.5 * (pop.error[p1] + pop.error[p2])
        mean_f = 0.5 * (pop.fitness[p1] / pop.numerosity[p1] + pop.fitness[p2] / pop.numerosity[p2])
        mean_as = 0.5 * (pop.set_size[p1] + pop.set_size[p2])
        for c in (c1, c2):
            pop.error[c] = mean_e
            pop.fitness[c] = mean_f
            pop.set_size[c] = mean_as
    else:
        pop.fitness[c1] = pop.fitness[p1] / pop.numerosity[p1]
        pop.fitness[c2] = pop.fitness[p2] / pop.numerosity[p2]
    for c in (c1, c2):
        if not compacting:
            mutate(pop, prm, c, rng)
        write_transform(pop.transform[c], pop.stretch[c], pop.angle[c], prm.kind)
        pop.fitness[c] *= prm.fitness_reduction
        reset_gain(pop.gain[c], prm.rls_delta)
        pop.experience[c] = 0
        pop.numerosity[c] = 1
        pop.timestamp[c] = t
    if prm.classic and prm.x0 != 0.0:
        inherit_weights(pop.weights, pop.center, c1, p1, p2 if crossed else p1, prm.x0)
        inherit_weights(pop.weights, pop.center, c2, p1 if crossed else p2, p2, prm.x0)
    # The second child sits right behind the first; if the first is subsumed or merged, move the
    # second into the first free row before committing it.
    insert_offspring(pop, prm, c1, p1, p2)
    free = pop.meta[N_MACRO]
    if free != c2:
        copy_row(pop, c2, free)
    insert_offspring(pop, prm, free, p1, p2)
    delete_excess(pop, prm, rng, votes)

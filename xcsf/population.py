"""The population as a structure of arrays, and the operations that add and remove classifiers.

Row ``i < n_macro`` of every array is one macro-classifier; rows beyond are free slots (the capacity
is ``n_max + 3``: room for two offspring and a covering classifier before deletion). Removing a
classifier moves the last one into its row, so the live rows stay contiguous.
"""
import math
from typing import NamedTuple

import numpy as np

from ._jit import njit, njit_inline, njit_vec
from .conditions import write_transform
from .rls import reset_gain

# meta[] slots
N_MACRO, N_MICRO, COMPACTING = 0, 1, 2


class Population(NamedTuple):
    center: np.ndarray      # (C, k) condition centres in normalised condition space
    stretch: np.ndarray     # (C, k) radii along the condition's own axes
    angle: np.ndarray       # (C, k(k-1)/2) plane-rotation angles (empty without rotation)
    transform: np.ndarray   # (C, k, k) cached diag(1/s) R^T
    weights: np.ndarray     # (C, m, p) linear prediction, one row per output; column 0 multiplies x0
    gain: np.ndarray        # (C, p, p) RLS gain matrix shared by the outputs
    error: np.ndarray       # (C,) prediction error estimate eps (mean absolute error over outputs)
    fitness: np.ndarray     # (C,) macro-classifier fitness F
    set_size: np.ndarray    # (C,) match-set-size estimate "as"
    timestamp: np.ndarray   # (C,) iteration of the last GA in one of its match sets
    experience: np.ndarray  # (C,) int64
    numerosity: np.ndarray  # (C,) int64
    meta: np.ndarray        # (3,) int64: n_macro, n_micro, compacting flag


class Params(NamedTuple):
    """Everything the kernels need, as plain numbers (built by the estimator)."""
    n_max: int
    beta: float
    alpha: float
    nu: float
    eps0: float
    theta_ga: float
    tau: float
    chi: float
    mu: float
    theta_del: float
    delta: float
    theta_sub: float
    subsumption: bool
    r0: float
    rls_delta: float
    rls_lambda: float
    x0: float
    init_fitness: float
    fitness_reduction: float
    angle_step: float
    kind: int
    classic: bool
    compaction_at: int
    greedy_compaction: bool
    n_closest: int
    compaction_mode: int = 0
    compaction_subsumption: bool = False
    greedy_mutual: bool = False


#: How compaction forms its sets (``Params.compaction_mode``), see ``learning.compaction_step``:
#: the closest set for everything (SPEC read literally); the closest set with only its matching
#: members updated; the match set (closest set only where nothing matches); the match set for
#: updates and prediction with the GA in its most active part (numerosity ``n_closest``).
CLOSEST, CLOSEST_MATCHED, MATCHING, MATCHING_NEAREST_GA, MATCHING_ACCURATE_GA = 0, 1, 2, 3, 4
#: ``compaction=`` name -> (mode, greedy pass at the switch, set subsumption every iteration,
#: the greedy pass merging near-duplicates only: each classifier's centre inside the other)
COMPACTIONS = {"closest": (CLOSEST, False, False, False), "greedy": (CLOSEST, True, False, False),
               "closest-matched": (CLOSEST_MATCHED, False, False, False),
               "matching": (MATCHING, False, False, False), "matching-greedy": (MATCHING, True, False, False),
               "matching-merge": (MATCHING, True, False, True),
               "matching-subsume": (MATCHING, False, True, False),
               "nearest-ga": (MATCHING_NEAREST_GA, False, False, False),
               "nearest-ga-greedy": (MATCHING_NEAREST_GA, True, False, False),
               "nearest-ga-merge": (MATCHING_NEAREST_GA, True, False, True),
               "nearest-ga-subsume": (MATCHING_NEAREST_GA, False, True, False),
               "accurate-ga": (MATCHING_ACCURATE_GA, False, False, False)}


#: Fields stored classifier-fastest (Fortran order), see ``allocate``.
FORTRAN_FIELDS = ("center", "transform")


def in_layout(field, array):
    """``array`` in the memory layout ``allocate`` gives ``field`` (for loaded populations)."""
    return np.asfortranarray(array) if field in FORTRAN_FIELDS else np.ascontiguousarray(array)


#: Fields holding integers (int64); the others hold float64.
INT_FIELDS = ("experience", "numerosity", "meta")


def layout(n_max, k, n_ang, m, p):
    """``{field: (dtype, shape)}`` of a population with room for ``n_max`` classifiers in ``k``
    condition dimensions with ``n_ang`` angles, ``m`` outputs and prediction inputs of length
    ``p``: what ``allocate`` makes, a model file must hold and ``population_bytes`` counts."""
    cap = n_max + 3
    shapes = {"center": (cap, k), "stretch": (cap, k), "angle": (cap, n_ang),
              "transform": (cap, k, k), "weights": (cap, m, p), "gain": (cap, p, p),
              "error": (cap,), "fitness": (cap,), "set_size": (cap,), "timestamp": (cap,),
              "experience": (cap,), "numerosity": (cap,), "meta": (3,)}
    return {f: (np.dtype(np.int64 if f in INT_FIELDS else np.float64), shapes[f])
            for f in Population._fields}


def population_bytes(n_max, k, n_ang, m, p):
    """The bytes of a population's arrays (``layout``): what ``allocate`` asks of memory."""
    return sum(dtype.itemsize * math.prod(shape) for dtype, shape in layout(n_max, k, n_ang, m, p).values())


def allocate(n_max, k, n_ang, m, p):
    """An empty population with room for ``n_max`` classifiers plus the GA's and covering's slack."""
    # Centres and transforms are stored classifier-fastest (Fortran order): matching reads them for
    # every classifier, and this way its loop vectorises across classifiers (``learning``). Any
    # layout gives the same numbers; ``in_layout`` gives loaded populations this one.
    pop = Population(**{f: np.zeros(shape, dtype, order="F" if f in FORTRAN_FIELDS else "C")
                        for f, (dtype, shape) in layout(n_max, k, n_ang, m, p).items()})
    pop.stretch[:] = 1.0
    pop.set_size[:] = 1.0
    return pop


@njit
def copy_row(pop, src, dst):
    """Row ``src`` of every array into row ``dst`` (element by element: a row assignment would
    compile numba's shape-mismatch error path, strings and all)."""
    _copy_row2(pop.center, src, dst)
    _copy_row2(pop.stretch, src, dst)
    _copy_row2(pop.angle, src, dst)
    _copy_row3(pop.transform, src, dst)
    _copy_row3(pop.weights, src, dst)
    _copy_row3(pop.gain, src, dst)
    pop.error[dst] = pop.error[src]
    pop.fitness[dst] = pop.fitness[src]
    pop.set_size[dst] = pop.set_size[src]
    pop.timestamp[dst] = pop.timestamp[src]
    pop.experience[dst] = pop.experience[src]
    pop.numerosity[dst] = pop.numerosity[src]


@njit_inline
def _copy_row2(a, src, dst):
    for j in range(a.shape[1]):
        a[dst, j] = a[src, j]


@njit_inline
def _copy_row3(a, src, dst):
    for j in range(a.shape[1]):
        for i in range(a.shape[2]):
            a[dst, j, i] = a[src, j, i]


@njit
def remove_row(pop, i):
    """Drop macro-classifier ``i`` (its micro-classifiers too) by moving the last row into it."""
    last = pop.meta[N_MACRO] - 1
    pop.meta[N_MICRO] -= pop.numerosity[i]
    if i != last:
        copy_row(pop, last, i)
    pop.numerosity[last] = 0
    pop.meta[N_MACRO] = last


@njit
def cover(pop, prm, x, t, rng):
    """Add a classifier centred on ``x`` (stretches 0.01 + U(0,1) r0, uniform random angles);
    returns its row. The caller runs deletion afterwards."""
    i = pop.meta[N_MACRO]
    k = x.shape[0]
    for j in range(k):
        pop.center[i, j] = x[j]
        pop.stretch[i, j] = 0.01 + rng.random() * prm.r0
    for j in range(pop.angle.shape[1]):
        pop.angle[i, j] = rng.random() * 2.0 * np.pi
    write_transform(pop.transform[i], pop.stretch[i], pop.angle[i], prm.kind)
    pop.weights[i] = 0.0
    reset_gain(pop.gain[i], prm.rls_delta)
    pop.error[i] = 0.0
    pop.fitness[i] = prm.init_fitness
    pop.set_size[i] = 1.0
    pop.timestamp[i] = t
    pop.experience[i] = 0
    pop.numerosity[i] = 1
    pop.meta[N_MACRO] += 1
    pop.meta[N_MICRO] += 1
    return i


@njit
def same_condition(pop, i, j):
    k = pop.center.shape[1]
    for d in range(k):
        if pop.center[i, d] != pop.center[j, d] or pop.stretch[i, d] != pop.stretch[j, d]:
            return False
    for d in range(pop.angle.shape[1]):
        if pop.angle[i, d] != pop.angle[j, d]:
            return False
    return True


@njit
def commit_new_row(pop):
    """Keep the classifier written into the first free row: merge it into an identical one if any."""
    new = pop.meta[N_MACRO]
    j = find_same_condition(pop.center, pop.stretch, pop.angle, new)
    if j >= 0:
        pop.numerosity[j] += 1
        pop.meta[N_MICRO] += 1
        pop.numerosity[new] = 0
        return j
    pop.meta[N_MACRO] = new + 1
    pop.meta[N_MICRO] += pop.numerosity[new]
    return new


@njit
def find_same_condition(center, stretch, angle, new):
    """The first row below ``new`` whose condition equals row ``new``'s (``same_condition``), or
    -1. Written out over single arrays: a call per row with the population tuple costs more than
    the comparison.

    The rows are scanned in blocks: first a count of the rows that share three centre coordinates
    (the first, middle and last) with the new row, which vectorises (the centres are
    classifier-fastest, and the unsigned index needs no negative-index check); only a block with
    such a row is examined row by row. Offspring often share a parent's centre, so a single
    coordinate would leave many candidates."""
    k = center.shape[1]
    n_ang = angle.shape[1]
    if k == 0:
        return 0 if new > 0 else -1
    col_a, col_b, col_c = center[:, 0], center[:, k // 2], center[:, k - 1]
    ca, cb, cc = center[new, 0], center[new, k // 2], center[new, k - 1]
    block = 256
    for start in range(0, new, block):
        stop = min(new, start + block)
        hits = 0
        for j in range(np.uint64(start), np.uint64(stop)):
            hits += (col_a[j] == ca) & (col_b[j] == cb) & (col_c[j] == cc)
        if hits == 0:
            continue
        for j in range(np.uint64(start), np.uint64(stop)):
            if col_a[j] != ca or col_b[j] != cb or col_c[j] != cc:
                continue
            same = True
            for d in range(k):
                if center[j, d] != center[new, d] or stretch[j, d] != stretch[new, d]:
                    same = False
                    break
            if same:
                for d in range(n_ang):
                    if angle[j, d] != angle[new, d]:
                        same = False
                        break
            if same:
                return np.int64(j)
    return -1


@njit_inline
def deletion_vote(fitness, set_size, numerosity, experience, i, theta_del, weak, mean_fitness):
    """XCS's deletion vote of row ``i``: ``as * num``, times ``mean_F / (F / num)`` if the
    classifier is experienced (``> theta_del``) and its micro-fitness is below ``weak``
    (``delta * mean_F``). A numerosity of 1 divides and multiplies by 1, exactly."""
    num = numerosity[i]
    micro_fitness = fitness[i] / num
    vote = set_size[i] * num
    if experience[i] > theta_del and micro_fitness < weak:
        vote *= mean_fitness / micro_fitness
    return vote


#: Rows per block of the deletion roulette: the votes are summed block by block in four lanes
#: (independent chains of additions), and a draw walks the blocks' running sums, then one block.
BLOCK = 256


def votes_length(capacity):
    """Length of the deletion's work array for a population of ``capacity`` rows: a vote per row,
    then a running sum per block (``n_blocks``; plain Python here, so the estimator compiles
    nothing to size its work arrays)."""
    return capacity + (capacity + BLOCK - 1) // BLOCK


@njit_inline
def n_blocks(n):
    """Blocks of ``BLOCK`` rows that cover ``n`` rows."""
    return (n + BLOCK - 1) // BLOCK


@njit_inline
def lane_sum(a, lo, hi):
    """``a[lo:hi].sum()`` in four interleaved lanes, combined as (l0 + l1) + (l2 + l3): a fixed
    order, so the same bits on every machine, and four chains of additions instead of one."""
    s0 = s1 = s2 = s3 = 0.0
    i = lo
    while i + 4 <= hi:
        s0 += a[i]
        s1 += a[i + 1]
        s2 += a[i + 2]
        s3 += a[i + 3]
        i += 4
    while i < hi:
        s0 += a[i]
        i += 1
    return (s0 + s1) + (s2 + s3)


@njit_vec
def block_votes(fitness, set_size, numerosity, experience, n, theta_del, delta, mean_fitness,
                votes):
    """The deletion votes of rows ``< n`` into ``votes[:n]`` and the running sums of their blocks
    of ``BLOCK`` rows into ``votes[n:n + blocks]``; returns the total.

    The votes come first, with no dependence between rows (numpy's error model: no zero-division
    branches), then ``lane_sum`` per block. One running sum over all rows, in row order, would be a
    single chain of additions, each waiting for the last. This order changes the sums' last bits,
    so a draw within rounding of the boundary between two rows could pick the other one: the same
    roulette, and in the checks of ``benchmarks/README.md`` no draw did."""
    weak = delta * mean_fitness
    for i in range(n):
        votes[i] = deletion_vote(fitness, set_size, numerosity, experience, i, theta_del, weak,
                                 mean_fitness)
    acc = 0.0
    for b in range(n_blocks(n)):
        acc += lane_sum(votes, b * BLOCK, min(n, b * BLOCK + BLOCK))
        votes[n + b] = acc
    return acc


@njit_inline
def roulette_pick(votes, n, point):
    """The row the draw ``point`` (in ``[0, total)``) lands on, from ``block_votes``' array: the
    first block whose running sum passes it, then the first row of that block whose running sum
    (from the blocks before) does; the block's last row if rounding leaves none."""
    blocks = n_blocks(n)
    sums = votes[n:n + blocks]
    b = min(first_above(sums, blocks, point), blocks - 1)
    acc = sums[b - 1] if b > 0 else 0.0
    stop = min(n, b * BLOCK + BLOCK)
    for i in range(b * BLOCK, stop):
        acc += votes[i]
        if acc > point:
            return i
    return stop - 1


@njit_inline
def first_above(cumulative, n, point):
    """The first ``i < n`` with ``cumulative[i] > point`` (``n`` if none), for non-decreasing
    ``cumulative``: ``np.searchsorted(cumulative[:n], point, side="right")`` by bisection (numba's
    searchsorted would compile five helpers of its own for this one call)."""
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if cumulative[mid] <= point:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit_inline
def first_infinite(votes, n):
    """The first row whose deletion vote is infinite: an experienced classifier whose fitness
    underflowed to 0 (``mean_F / 0``) takes the whole wheel, so it goes first (the limit of the
    roulette; before, the deletion raised). ZeroDivisionError if none is (votes of NaN)."""
    for i in range(n):
        if votes[i] == np.inf:
            return i
    raise ZeroDivisionError("the deletion votes are not finite")


@njit
def delete_excess(pop, prm, rng, votes):
    """Roulette-wheel deletion of micro-classifiers while the population exceeds ``n_max``.

    ``votes`` is a work array of at least ``votes_length(capacity)`` for the votes and their block
    sums (``block_votes``, once per deleted micro-classifier); the fitness sum is kept up to date.
    """
    if pop.meta[N_MICRO] <= prm.n_max:
        return
    n = pop.meta[N_MACRO]
    if votes.shape[0] < n + n_blocks(n):
        raise ValueError("the deletion's work array is shorter than votes_length(rows)")
    total_f = lane_sum(pop.fitness, 0, n)
    while pop.meta[N_MICRO] > prm.n_max:
        n = pop.meta[N_MACRO]
        total = block_votes(pop.fitness, pop.set_size, pop.numerosity, pop.experience, n,
                            prm.theta_del, prm.delta, total_f / pop.meta[N_MICRO], votes)
        if total < np.inf:
            victim = roulette_pick(votes, n, rng.random() * total)
        else:
            victim = first_infinite(votes, n)
        if pop.numerosity[victim] > 1:
            # a micro-classifier leaves; fitness is kept per macro-classifier as in XCS
            pop.numerosity[victim] -= 1
            pop.meta[N_MICRO] -= 1
        else:
            total_f -= pop.fitness[victim]
            remove_row(pop, victim)

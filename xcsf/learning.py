"""One learning iteration of XCSF, and prediction, as compiled kernels over the population arrays.

Per sample: form the match set (covering if it is empty; closest-classifier matching during
compaction), record the system prediction's error, update every classifier in the match set
(experience, RLS weights, error, set-size estimate, fitness: in this order), then run the GA if
the match set's average time stamp is more than ``theta_ga`` iterations old.

Inputs: ``cond`` is the condition input, already normalised to [0, 1]; ``phi`` is the prediction
input ``[x0, y]``. In classic XCSF (``prm.classic``) each classifier predicts from ``[x0, x - c]``.

The entry points (``learn``, ``predict``, ``match_set``, ``match_sets``, ``distances``) are plain
Python: they pass the condition dimension ``k`` and the prediction input length ``p`` of the
population to the compiled kernels as compile-time constants (``_jit.static``), so that the first
call for a model compiles (or loads from numba's cache) the kernels for its ``k`` and ``p`` only.
The iterations after the compaction switch run in a kernel of their own (``compact_kernel``),
so that a run which never compacts never compiles the compaction kinds (about a third of the
learning kernel's compile time).
The per-iteration steps that depend on ``k`` and ``p`` (``learn_from_set``, ``update_set``) are
inlined into the kernels at numba's level (``njit_inline``) rather than compiled as functions of
their own: numba optimises and generates machine code for every compiled function together with
everything it calls, so each such level in between costs a compile of its whole subtree (cold
compile of a 2-D fit: 54 s -> 32 s of CPU; a further shape: 18 s -> 12 s; same results bit for bit).
"""
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.core.extending import intrinsic, overload

from ._jit import compiling, local_array, njit, njit_inline, njit_vec, size, static
from .compaction import closest, closest_among, compaction_kernel, uses_closest_set
from .conditions import ELLIPSOID, distance2, ellipsoid_distance2
from .evolution import run_ga, set_subsumption
from .population import (
    CLOSEST,
    CLOSEST_MATCHED,
    COMPACTING,
    MATCHING_ACCURATE_GA,
    MATCHING_NEAREST_GA,
    N_MACRO,
    cover,
    delete_excess,
)
from .rls import gain_step, reset_gain, weights_step


def prefetch_row(arr, i):
    """Asks the CPU to start loading row ``arr[i]`` into its caches: a hint, no value changes.
    Compiled, it issues one prefetch per cache line of the row (``llvm.prefetch``); plain Python
    (``NUMBA_DISABLE_JIT``) runs this no-op."""


@intrinsic
def _prefetch(typingctx, arr, i, offset):
    """``llvm.prefetch`` (read, keep in all cache levels) of the byte ``offset`` bytes into row
    ``i`` of the array ``arr``."""
    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        zero = context.get_constant(types.intp, 0)
        row = cgutils.get_item_pointer(context, builder, aryty, ary,
                                       [args[1]] + [zero] * (aryty.ndim - 1))
        byte = ir.IntType(8).as_pointer()
        ptr = builder.gep(builder.bitcast(row, byte), [args[2]])
        i32 = ir.IntType(32)
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.VoidType(), [byte, i32, i32, i32]), "llvm.prefetch.p0")
        builder.call(fn, [ptr, ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()
    return types.none(arr, types.intp, types.intp), codegen


@overload(prefetch_row, jit_options={"cache": True, "nogil": True})
def _prefetch_row_compiled(arr, i):
    def impl(arr, i):
        size = arr.strides[0]   # a row's bytes (C order)
        for offset in range(0, size, 64):
            _prefetch(arr, i, offset)
        _prefetch(arr, i, size - 1)   # a row need not start on a cache line
    return impl


@njit
def match(pop, prm, x, k, mset, d2buf):
    """Indices of the classifiers whose condition matches ``x``; ``d2buf`` gets every distance.
    Two passes: the distances (no data-dependent store, so this loop vectorises across
    classifiers: centres and transforms are stored classifier-fastest), then the matches."""
    n = pop.meta[N_MACRO]
    center, stretch, transform, kind = pop.center, pop.stretch, pop.transform, prm.kind
    if kind == ELLIPSOID:   # the common case, in a loop of its own that LLVM vectorises
        for i in range(n):
            d2buf[i] = ellipsoid_distance2(x, center, transform, i, k)
    else:
        for i in range(n):
            d2buf[i] = distance2(x, center, stretch, transform, i, kind, k)
    count = 0
    for i in range(n):
        if d2buf[i] < 1.0:
            mset[count] = i
            count += 1
    return count


@njit
def system_prediction(pop, prm, mset, n_match, x, phi, out, inp, k, p):
    """Fitness-weighted mean of the match set's predictions, written into ``out`` (m,); the plain
    mean if every fitness is zero."""
    prediction_kernel(pop.weights, pop.center, pop.fitness, mset, n_match, x, phi, out, inp,
                      prm.classic, prm.x0, k, p)


@njit_inline
def prediction_input(inp, x, center, i, classic, x0, k):
    """Classifier ``i``'s prediction input: ``[x0, x - c_i]`` in classic XCSF, else ``inp`` as
    it is (the sample's ``[x0, y]``)."""
    if classic:
        inp[0] = x0
        for j in range(k):
            inp[j + 1] = x[j] - center[i, j]


@njit_inline
def linear_output(weights, i, o, inp, p):
    """Output ``o`` of classifier ``i``'s linear prediction: ``weights[i, o] . inp``."""
    v = 0.0
    for j in range(p):
        v += weights[i, o, j] * inp[j]
    return v


@njit
def prediction_kernel(weights, center, fitness, mset, n_match, x, phi, out, inp, classic, x0, k, p):
    """``system_prediction`` on single arrays. Learning takes the same numbers from the update
    (``update_members``, ``combine_predictions``)."""
    m = weights.shape[1]
    for o in range(m):
        out[o] = 0.0
    if not classic:
        for j in range(p):
            inp[j] = phi[j]
    total = 0.0
    for a in range(n_match):
        i = mset[a]
        prediction_input(inp, x, center, i, classic, x0, k)
        f = fitness[i]
        total += f
        for o in range(m):
            out[o] += f * linear_output(weights, i, o, inp, p)
    if total > 0.0:
        for o in range(m):
            out[o] /= total
        return
    for a in range(n_match):
        i = mset[a]
        prediction_input(inp, x, center, i, classic, x0, k)
        for o in range(m):
            out[o] += linear_output(weights, i, o, inp, p) / n_match


@njit
def combine_predictions(fitness, mset, n_match, pv, out):
    """The system prediction from the members' predictions ``pv`` (output ``o`` of member ``a`` at
    ``pv[a * m + o]``): the arithmetic of ``prediction_kernel``, in the same order."""
    m = out.shape[0]
    for o in range(m):
        out[o] = 0.0
    total = 0.0
    for a in range(n_match):
        f = fitness[mset[a]]
        total += f
        for o in range(m):
            out[o] += f * pv[a * m + o]
    if total > 0.0:
        for o in range(m):
            out[o] /= total
        return
    for a in range(n_match):
        for o in range(m):
            out[o] += pv[a * m + o] / n_match


#: members per block of ``update_members``
BLOCK = 32


@njit_vec
def update_members(weights, gain, center, error, set_size, experience, mset, n_match, x, inp,
                   target, classic, x0, beta, lam, delta, micro_total, pv, k, p):
    """Experience, RLS weights and gain, error and set-size estimates of every match-set member.
    ``inp`` holds ``[x0, y]`` (not classic). Returns False if a gain matrix was reset.

    The members are taken ``BLOCK`` at a time: their inputs and gain matrices are gathered into
    stack arrays (member index last); the RLS gain step (``rls.gain_step``) runs member by member
    over these alone, with every intermediate in a fixed-size local, so that (``p`` a constant)
    LLVM unrolls it and vectorises the loop across members; then, member by member, the
    prediction from before the update (into ``pv[a * m + o]``), the weights step, the error of the
    updated prediction, the gain matrix (reset if it degenerated) and the estimates."""
    m = weights.shape[1]
    hb = local_array(p, BLOCK)         # the block's inputs phi
    gb = local_array(p, p, BLOCK)      # their gain matrices (upper triangle), then the new ones
    kb = local_array(p, BLOCK)         # their gain vectors
    okb = local_array(BLOCK)           # 0.0 where the new gain matrix degenerated
    h = local_array(p)
    g = local_array(p, p)
    gp = local_array(p)
    kv = local_array(p)
    lp = local_array(p)
    all_ok = True
    for start in range(0, n_match, BLOCK):
        cnt = min(BLOCK, n_match - start)
        for a in range(cnt):
            i = mset[start + a]
            prediction_input(inp, x, center, i, classic, x0, k)
            for j in range(p):
                hb[j, a] = inp[j]
            for r in range(p):          # gain matrices are exactly symmetric
                for j in range(r, p):
                    gb[r, j, a] = gain[i, r, j]
        for a in range(cnt):
            for j in range(p):
                h[j] = hb[j, a]
            for r in range(p):
                for j in range(r, p):
                    g[r, j] = gb[r, j, a]
                    g[j, r] = gb[r, j, a]
            ok = gain_step(g, h, gp, kv, lp, lam, p)
            for r in range(p):
                kb[r, a] = kv[r]
                for j in range(r, p):
                    gb[r, j, a] = g[r, j]
            okb[a] = 1.0 if ok else 0.0
        for a in range(cnt):
            i = mset[start + a]
            for j in range(p):
                h[j] = hb[j, a]
                kv[j] = kb[j, a]
            for o in range(m):
                pv[(start + a) * m + o] = linear_output(weights, i, o, h, p)
            weights_step(weights, i, h, kv, target, p)
            err = 0.0
            for o in range(m):
                err += abs(target[o] - linear_output(weights, i, o, h, p))
            for r in range(p):
                for j in range(r, p):
                    gain[i, r, j] = gb[r, j, a]
                    gain[i, j, r] = gb[r, j, a]
            if okb[a] == 0.0:
                reset_gain(gain[i], delta)
                all_ok = False
            experience[i] += 1
            rate = max(1.0 / experience[i], beta)
            error[i] += rate * (err / m - error[i])
            set_size[i] += rate * (micro_total - set_size[i])
    return all_ok


@njit_inline
def update_set(pop, prm, mset, n_match, x, phi, target, out, inp, kappa, pv, k, p):
    """The system prediction for the match set (into ``out``, from the classifiers as they are
    before this update), then experience, RLS weights, error, set-size estimate and fitness of
    every member. Work arrays: ``inp`` (p,), ``kappa`` and ``pv`` of at least ``n_match`` and
    ``n_match * m`` floats."""
    weights, gain, numerosity, fitness = pop.weights, pop.gain, pop.numerosity, pop.fitness
    # the members' rows lie all over the population: ask for their gain matrices and weights
    # first, so that the loads overlap instead of waiting for one another
    for a in range(n_match):
        prefetch_row(gain, mset[a])
        prefetch_row(weights, mset[a])
    if not prm.classic:
        for j in range(p):
            inp[j] = phi[j]
    micro_total = np.int64(0)   # not the literal 0: that would compile update_members a second time
    for a in range(n_match):
        micro_total += numerosity[mset[a]]
    update_members(weights, gain, pop.center, pop.error, pop.set_size, pop.experience, mset,
                   n_match, x, inp, target, prm.classic, prm.x0, prm.beta, prm.rls_lambda,
                   prm.rls_delta, micro_total, pv, k, p)
    # the members' predictions are weighted with the fitness values from before this update
    combine_predictions(fitness, mset, n_match, pv, out)
    # fitness from the relative accuracy within the match set
    eps0, alpha, nu, beta = prm.eps0, prm.alpha, prm.nu, prm.beta
    acc_sum = 0.0
    for a in range(n_match):
        i = mset[a]
        e = pop.error[i]
        kap = 1.0 if e <= eps0 else alpha * (eps0 / e) ** nu
        kappa[a] = kap * numerosity[i]
        acc_sum += kappa[a]
    for a in range(n_match):
        i = mset[a]
        # every accuracy can underflow to 0 (large nu, huge errors): then share by numerosity
        share = kappa[a] / acc_sum if acc_sum > 0.0 else numerosity[i] / micro_total
        fitness[i] += beta * (share - fitness[i])


@njit
def compaction_step(pop, prm, mset, n_match, ga_set, x, phi, target, out, scratch, inp, kappa, pv,
                    d2buf, k, p):
    """One compacting iteration of the modes other than the literal closest set (``mset[:n_match]``
    is the match set, ``d2buf`` every distance): the system prediction into ``out``, the updates,
    and the GA set into ``ga_set``; returns the GA set's size (0: no GA).

    * ``CLOSEST_MATCHED``: the closest set predicts and holds the GA; only its members whose
      condition contains ``x`` are updated (those outside would learn from inputs they do not cover).
    * ``MATCHING``: the match set, as before compaction, for all three.
    * ``MATCHING_NEAREST_GA``: the match set predicts and is updated; the GA runs in its most active
      members up to numerosity ``n_closest`` (the closest set within the match set), which is what
      makes closest-set condensation fast.
    * ``MATCHING_ACCURATE_GA``: as ``MATCHING_NEAREST_GA``, but the GA runs in the match set's
      members of lowest error up to numerosity ``n_closest``: condensation keeps the most accurate
      classifiers, where the closest part favours wide ones (their scaled distance is short).

    In the two match-set modes an input that no condition contains is predicted by the closest set
    and teaches nothing (updating classifiers there crushes their fitness, and deleting them leaves
    more such holes); no covering during compaction. With ``compaction_subsumption`` the match set
    first goes through ``evolution.set_subsumption`` (every iteration, as XCS's action-set
    subsumption), which removes the members its most general accurate member contains."""
    mode = prm.compaction_mode
    if mode == CLOSEST_MATCHED:
        n_set = closest(pop, prm, ga_set, d2buf)
        system_prediction(pop, prm, ga_set, n_set, x, phi, out, inp, k, p)
        n_in = np.int64(0)          # not the literal 0: see update_set's micro_total
        for a in range(n_set):
            if d2buf[ga_set[a]] < 1.0:
                mset[n_in] = ga_set[a]
                n_in += 1
        if n_in > 0:
            update_set(pop, prm, mset, n_in, x, phi, target, scratch, inp, kappa, pv, k, p)
        return n_set
    if n_match == 0:
        n_set = closest(pop, prm, mset, d2buf)
        system_prediction(pop, prm, mset, n_set, x, phi, out, inp, k, p)
        return 0
    if prm.compaction_subsumption:
        n_match = set_subsumption(pop, prm, mset, n_match, d2buf)
    update_set(pop, prm, mset, n_match, x, phi, target, out, inp, kappa, pv, k, p)
    if mode == MATCHING_NEAREST_GA:
        return closest_among(pop, prm, mset, n_match, ga_set, d2buf)
    if mode == MATCHING_ACCURATE_GA:
        return closest_among(pop, prm, mset, n_match, ga_set, pop.error)
    for a in range(n_match):
        ga_set[a] = mset[a]
    return n_match


@njit
def ga_due(pop, prm, mset, n_match, t):
    ts_sum = 0.0
    num_sum = 0
    for a in range(n_match):
        i = mset[a]
        ts_sum += pop.timestamp[i] * pop.numerosity[i]
        num_sum += pop.numerosity[i]
    return t - ts_sum / num_sum > prm.theta_ga


@njit_inline
def sample_input(prm, phis, row, phi, p):
    """The prediction input ``[x0, y]`` of sample ``row`` into ``phi`` (``[x0]`` in classic XCSF,
    whose classifiers add ``x - c`` themselves)."""
    phi[0] = prm.x0
    if not prm.classic:
        for j in range(1, p):
            phi[j] = phis[row, j - 1]


@njit_inline
def learn_from_set(pop, prm, mset, n_match, x, phi, y, pred, inp, kappa, pv, t, micro_buf, votes,
                   d2buf, rng, k, p):
    """The iteration on the set ``mset[:n_match]``: covering if it is empty, the update (the system
    prediction into ``pred``), the GA if due; returns the prediction's mean absolute error."""
    if n_match == 0:
        cover(pop, prm, x, t, rng)
        delete_excess(pop, prm, rng, votes)
        n_match = match(pop, prm, x, k, mset, d2buf)
        if n_match == 0:   # deletion took the new classifier: cover again without deleting
            mset[0] = cover(pop, prm, x, t, rng)
            n_match = 1
    update_set(pop, prm, mset, n_match, x, phi, y, pred, inp, kappa, pv, k, p)
    e = 0.0
    for o in range(y.shape[0]):
        e += abs(y[o] - pred[o])
    if ga_due(pop, prm, mset, n_match, t):
        run_ga(pop, prm, mset, n_match, t, micro_buf, votes, rng)
    return e / y.shape[0]


@njit
def learn_kernel(pop, prm, cond, phis, targets, order, t, rng, work_i, work_f, err_out, kdim, pdim):
    """``learn`` with ``k`` and ``p`` as compile-time constants (``_jit.static``), up to the
    compaction switch: returns the number of samples learnt from (all of ``order`` unless
    compaction is due before its end) and the iteration count. Knows nothing of compaction, so a
    run that never compacts never compiles it (``compact_kernel`` takes over after the switch)."""
    k, p = size(kdim), size(pdim)
    n_cap = pop.center.shape[0]
    mset, micro_buf = work_i[:n_cap], work_i[n_cap:]
    d2buf, votes = work_f[:n_cap], work_f[n_cap:]
    m = targets.shape[1]
    pred = np.empty(m)
    inp = local_array(p)
    phi = local_array(p)
    kappa = np.empty(n_cap)
    pv = np.empty(n_cap * m)
    for s in range(order.shape[0]):
        if 0 <= prm.compaction_at <= t:
            return s, t
        row = order[s]
        x = cond[row]
        sample_input(prm, phis, row, phi, p)
        n_match = match(pop, prm, x, k, mset, d2buf)
        err_out[s] = learn_from_set(pop, prm, mset, n_match, x, phi, targets[row], pred, inp, kappa,
                                    pv, t, micro_buf, votes, d2buf, rng, k, p)
        t += 1
    return order.shape[0], t


@njit
def compact_kernel(pop, prm, cond, phis, targets, order, t, rng, work_i, work_f, err_out, kdim,
                   pdim):
    """``learn_kernel`` after the compaction switch, to the end of ``order``: the closest set (SPEC
    section 1) or the sets of the other kinds (``compaction_step``); returns as it does."""
    k, p = size(kdim), size(pdim)
    n_cap = pop.center.shape[0]
    mset, micro_buf = work_i[:n_cap], work_i[n_cap:]
    d2buf, votes = work_f[:n_cap], work_f[n_cap:]
    m = targets.shape[1]
    pred = np.empty(m)
    scratch = np.empty(m)
    inp = local_array(p)
    phi = local_array(p)
    kappa = np.empty(n_cap)
    pv = np.empty(n_cap * m)
    ga_set = np.empty(n_cap, np.int64)
    for s in range(order.shape[0]):
        row = order[s]
        x = cond[row]
        y = targets[row]
        sample_input(prm, phis, row, phi, p)
        n_match = match(pop, prm, x, k, mset, d2buf)
        if pop.meta[N_MACRO] > 0 and prm.compaction_mode != CLOSEST:
            n_ga = compaction_step(pop, prm, mset, n_match, ga_set, x, phi, y, pred, scratch, inp,
                                   kappa, pv, d2buf, k, p)
            e = 0.0
            for o in range(m):
                e += abs(y[o] - pred[o])
            err_out[s] = e / m
            if n_ga > 0 and ga_due(pop, prm, ga_set, n_ga, t):
                run_ga(pop, prm, ga_set, n_ga, t, micro_buf, votes, rng)
        else:
            if pop.meta[N_MACRO] > 0:
                n_match = closest(pop, prm, mset, d2buf)
            err_out[s] = learn_from_set(pop, prm, mset, n_match, x, phi, y, pred, inp, kappa, pv, t,
                                        micro_buf, votes, d2buf, rng, k, p)
        t += 1
    return order.shape[0], t


@njit
def predict_kernel(pop, prm, cond, phis, out, work_i, work_f, kdim, pdim):
    k, p = size(kdim), size(pdim)
    n_cap = pop.center.shape[0]
    mset = work_i[:n_cap]
    inp = local_array(p)
    phi = local_array(p)
    for r in range(cond.shape[0]):
        x = cond[r]
        phi[0] = prm.x0
        if not prm.classic:
            for j in range(1, p):
                phi[j] = phis[r, j - 1]
        n_match = match(pop, prm, x, k, mset, work_f)
        if uses_closest_set(pop, prm, n_match):
            n_match = closest(pop, prm, mset, work_f)
        system_prediction(pop, prm, mset, n_match, x, phi, out[r], inp, k, p)


@njit
def match_set_kernel(pop, prm, x, work_i, work_f, kdim):
    k = size(kdim)
    n_cap = pop.center.shape[0]
    mset = work_i[:n_cap]
    n_match = match(pop, prm, x, k, mset, work_f)
    if uses_closest_set(pop, prm, n_match):
        n_match = closest(pop, prm, mset, work_f)
    return mset[:n_match].copy()


@njit
def match_sets_kernel(pop, prm, xs, work_i, work_f, kdim):
    k = size(kdim)
    n_cap = pop.center.shape[0]
    mset = work_i[:n_cap]
    offsets = np.zeros(xs.shape[0] + 1, np.int64)
    rows = np.empty(max(64, 32 * xs.shape[0]), np.int64)
    for r in range(xs.shape[0]):
        n_match = match(pop, prm, xs[r], k, mset, work_f)
        if uses_closest_set(pop, prm, n_match):
            n_match = closest(pop, prm, mset, work_f)
        start = offsets[r]
        if start + n_match > rows.shape[0]:
            grown = np.empty(max(2 * rows.shape[0], start + n_match), np.int64)
            grown[:start] = rows[:start]
            rows = grown
        rows[start:start + n_match] = mset[:n_match]
        offsets[r + 1] = start + n_match
    return rows[:offsets[-1]].copy(), offsets


@njit
def match_counts_kernel(pop, prm, xs, out, work_i, work_f, kdim):
    k = size(kdim)
    mset = work_i[:pop.center.shape[0]]
    for r in range(xs.shape[0]):
        out[r] = match(pop, prm, xs[r], k, mset, work_f)


@njit
def distances_kernel(pop, prm, x, out, kdim):
    k = size(kdim)
    for i in range(pop.meta[N_MACRO]):
        out[i] = distance2(x, pop.center, pop.stretch, pop.transform, i, prm.kind, k)


# ------------------------------------------------------------------------------ entry points
_noted = set()


def _dims(pop):
    k, p = pop.center.shape[1], pop.weights.shape[2]
    return static(k), static(p), k, p


def _first_call(kernel, k, p, *args):
    """A kernel's first call in this process for this ``k`` and ``p``: with a log line if numba
    has to compile it (not when it loads it from its cache)."""
    key = (kernel.__name__, k, p)
    if key in _noted:
        return kernel(*args)
    with compiling(f"the XCSF kernels ({kernel.__name__.replace('_kernel', '')}) "
                            f"for k={k}, p={p}"):
        out = kernel(*args)
    _noted.add(key)
    return out


def learn(pop, prm, cond, phis, targets, order, t, rng, work_i, work_f, err_out):
    """Learn from the samples ``order[0], order[1], ...`` (one per iteration) starting at iteration
    ``t``; returns the iteration count afterwards. ``err_out[s]`` gets the mean absolute error of the
    system prediction for sample ``s`` before learning from it."""
    kd, pd, k, p = _dims(pop)
    done = 0
    while True:
        kernel = compact_kernel if pop.meta[COMPACTING] != 0 else learn_kernel
        n, t = _first_call(kernel, k, p, pop, prm, cond, phis, targets, order[done:], t, rng,
                           work_i, work_f, err_out[done:], kd, pd)
        done += n
        if done == order.shape[0]:
            return t
        _first_call(compaction_kernel, k, p, pop, prm, kd)


def predict(pop, prm, cond, phis, out, work_i, work_f):
    """System predictions for every row; falls back to closest matching where nothing matches."""
    kd, pd, k, p = _dims(pop)
    return _first_call(predict_kernel, k, p, pop, prm, cond, phis, out, work_i, work_f, kd, pd)


def match_set(pop, prm, x, work_i, work_f):
    """The match set the learner would use for ``x`` (closest matching if compacting or empty)."""
    kd, _, k, p = _dims(pop)
    return _first_call(match_set_kernel, k, p, pop, prm, x, work_i, work_f, kd)


def match_sets(pop, prm, xs, work_i, work_f):
    """``match_set`` for every row of ``xs`` in one call: (rows, offsets), row r's match set being
    ``rows[offsets[r]:offsets[r + 1]]``. For control loops that run many episodes side by side."""
    kd, _, k, p = _dims(pop)
    return _first_call(match_sets_kernel, k, p, pop, prm, xs, work_i, work_f, kd)


def match_counts(pop, prm, xs, work_i, work_f):
    """For every row of ``xs``, the number of classifiers whose condition contains it (no closest
    fallback): 0 marks an input no classifier covers."""
    kd, _, k, p = _dims(pop)
    out = np.zeros(xs.shape[0], np.int64)
    _first_call(match_counts_kernel, k, p, pop, prm, xs, out, work_i, work_f, kd)
    return out


def distances(pop, prm, x, out):
    """``d2`` of ``x`` for every classifier (``conditions.distance2``) into ``out``."""
    kd, _, k, p = _dims(pop)
    return _first_call(distances_kernel, k, p, pop, prm, x, out, kd)

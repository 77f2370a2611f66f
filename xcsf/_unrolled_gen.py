"""Writes ``xcsf/_unrolled.py``: kernels with the condition dimension ``k`` fixed and the loops
over it written out, for k = 1 .. MAX_K.

Numba compiles a loop over a run-time ``k`` of 2 to 8 as a loop: counters, branches and reloads
cost more than the few multiply-adds. With ``k`` fixed in the source every operand stays in a
register. Matching runs in two loops, distances first, then the indices of the matching
classifiers: the first loop has no data-dependent store, so with the population's centres and
transforms stored classifier-fastest (Fortran order, ``population.allocate``) it vectorises across
classifiers. The generated code performs the floating-point operations of the generic code
(``conditions.distance2``, ``rls.rls_update``) in the same order, less some that cannot change a
result (see ``_match`` and ``_members``), so results are bit for bit the same; a test checks this
and that the file is up to date (``python -m xcsf._unrolled_gen`` rewrites it).
"""
from pathlib import Path

MAX_K = 8
MAX_P = MAX_K + 1
#: members per block in ``update_members`` (its work array holds one block)
LANE = 32
TARGET = Path(__file__).with_name("_unrolled.py")


def _match(k):
    """Matching for fixed ``k``. ``distance2`` starts both sums at 0.0; here each starts with its
    first term, one addition fewer per sum, and ``d2`` stays the same bit for bit: ``0.0 + t`` is
    ``t`` except for ``t = -0.0``, so the partial sums of ``z`` can differ only in the sign of a
    zero, which ``z * z`` drops, and ``d2``'s terms are squares, never ``-0.0``."""
    e = ", ".join(f"x{b}" for b in range(k))
    lines = [
        "@njit",
        f"def match_ellipsoid_{k}(center, transform, x, mset, d2buf, n):",
        f"    {e} = {', '.join(f'x[{b}]' for b in range(k))}",
        "    for i in range(n):",
    ]
    lines += [f"        e{b} = x{b} - center[i, {b}]" for b in range(k)]
    for a in range(k):
        lines.append(f"        z = transform[i, {a}, 0] * e0")
        lines += [f"        z += transform[i, {a}, {b}] * e{b}" for b in range(1, k)]
        lines.append("        d2 = z * z" if a == 0 else "        d2 += z * z")
    lines += [
        "        d2buf[i] = d2",
        "    count = 0",
        "    for i in range(n):",
        "        if d2buf[i] < 1.0:",
        "            mset[count] = i",
        "            count += 1",
        "    return count",
    ]
    return "\n".join(lines)


def upper(p):
    """The gain entries ``(r, j)``, ``r <= j``, in the order ``update_members`` keeps them."""
    return [(r, j) for r in range(p) for j in range(r, p)]


def lane_fields(p):
    """Offsets (in units of ``LANE`` floats) of the per-member fields in ``update_members``' work
    array: inputs ``h_j``, the upper triangle of the gain matrix, the gain vector ``k_j`` and the
    health flag; and the number of fields."""
    h = 0
    g = h + p
    kv = g + p * (p + 1) // 2
    ok = kv + p
    return h, g, kv, ok, ok + 1


def _joseph(p, f, gf, H, K, OK):
    """The loop of ``_members`` that computes the gain vectors and new gain matrices over
    ``lane``, as ``rls_update`` does with ``lam == 1``: its division by ``lam`` is left out (``x /
    1.0`` is ``x``); vectorised, it would be done for nothing."""
    R = range(p)
    ind = " " * 12
    L = [" " * 8 + "for a in range(cnt):"]
    L += [ind + f"h{j} = {f(H, j)}" for j in R]
    L += [ind + f"g{r}_{j} = {gf(r, j)}" for r, j in upper(p)]
    L += [ind + f"g{j}_{r} = g{r}_{j}" for r, j in upper(p) if r != j]
    # P phi (= phi^T P) and the denominator, in rls_update's order
    L.append(ind + "denom = lam")
    for r in R:
        L.append(ind + "acc = 0.0")
        L += [ind + f"acc += g{r}_{j} * h{j}" for j in R]
        L.append(ind + f"gp{r} = acc")
        L.append(ind + f"denom += h{r} * acc")
    for r in R:
        L.append(ind + f"k{r} = gp{r} / denom")
        L.append(ind + f"{f(K, r)} = k{r}")
    L += [ind + f"l{r}_{j} = g{r}_{j} - k{r} * gp{j}" for r in R for j in R]
    for r in R:
        L.append(ind + "acc = 0.0")
        L += [ind + f"acc += l{r}_{j} * h{j}" for j in R]
        L.append(ind + f"lp{r} = acc")
    L.append(ind + "healthy = True")
    for r, j in upper(p):
        # 0.5 * (a + b) / lam + k_r k_j
        L.append(ind + f"v = 0.5 * ((l{r}_{j} - lp{r} * k{j}) + (l{j}_{r} - lp{j} * k{r}))")
        L.append(ind + f"v += k{r} * k{j}")
        L.append(ind + "if not math.isfinite(v):")
        L.append(ind + "    healthy = False")
        if j == r:
            L.append(ind + "if not v > 0.0:")
            L.append(ind + "    healthy = False")
        L.append(ind + f"{gf(r, j)} = v")
    L.append(ind + f"{f(OK)} = 1.0 if healthy else 0.0")
    return L


def _members(p):
    """The loop over the match set of ``learning.update_kernel`` (experience, RLS step as in
    ``rls.rls_update``, error and set-size estimates) with the prediction input length ``p`` fixed.

    The members are taken ``LANE`` at a time. Their inputs and gain matrices are gathered into the
    work array ``lane`` (one field after the other, member-fastest); the gain vectors and new gain
    matrices are computed over ``lane`` alone (every access at a fixed offset, so that loop
    vectorises across members); then, member by member, the weights, the gain matrix and the
    estimates are written back. Each member gets exactly the operations of ``rls_update``, in the
    same order, but for the division by ``lam``: the kernels run only with ``lam == 1``.

    Gain matrices are exactly symmetric (``rls_update`` writes both halves with one value, and
    every other writer keeps that), so only the upper triangle is gathered, and ``phi^T P`` is
    ``P phi``: the same products (``a * b`` is ``b * a``), summed in the same order."""
    R = range(p)
    H, G, K, OK, _n = lane_fields(p)
    slot = {rj: G + n for n, rj in enumerate(upper(p))}

    def f(field, j=0):
        return f"lane[{(field + j) * LANE} + a]"

    def gf(r, j):
        return f(slot[(min(r, j), max(r, j))])

    i12, i16 = " " * 12, " " * 16
    L = [
        "@njit_vec",
        f"def update_members_{p}(weights, gain, center, error, set_size, experience, mset, n_match, x,",
        "                      inp, target, classic, x0, beta, lam, delta, micro_total, lane, pv):",
        "    m = weights.shape[1]",
        "    healthy_all = True",
        f"    for start in range(0, n_match, {LANE}):",
        f"        cnt = min({LANE}, n_match - start)",
        "        # gather: input and gain matrix",
        "        for a in range(cnt):",
        "            i = mset[start + a]",
        "            if classic:",
        f"                {f(H, 0)} = x0",
    ]
    L += [i16 + f"{f(H, j + 1)} = x[{j}] - center[i, {j}]" for j in range(p - 1)]
    L.append(i12 + "else:")
    L += [i16 + f"{f(H, j)} = inp[{j}]" for j in R]
    L += [i12 + f"{gf(r, j)} = gain[i, {r}, {j}]" for r, j in upper(p)]
    L.append("        # the gain vector and the new gain matrix (Joseph form, symmetrised)")
    L += _joseph(p, f, gf, H, K, OK)
    L += [
        "        # per member: its prediction (into pv), the weights and the error of the updated",
        "        # prediction, the gain matrix (reset if it degenerated), experience, error and",
        "        # set-size estimates",
        "        for a in range(cnt):",
        "            i = mset[start + a]",
    ]
    L += [i12 + f"h{j} = {f(H, j)}" for j in R]
    L += [i12 + f"k{j} = {f(K, j)}" for j in R]
    L += [
        i12 + "err_sum = 0.0",
        i12 + "for o in range(m):",
        i16 + "u = 0.0",
    ]
    L += [i16 + f"u += weights[i, o, {j}] * h{j}" for j in R]
    L += [
        i16 + "pv[(start + a) * m + o] = u",
        i16 + "t = target[o]",
        i16 + "err = t",
    ]
    L += [i16 + f"err -= weights[i, o, {j}] * h{j}" for j in R]
    L += [i16 + f"w{j} = weights[i, o, {j}] + k{j} * err" for j in R]
    L += [i16 + f"weights[i, o, {j}] = w{j}" for j in R]
    L.append(i16 + "v = 0.0")
    L += [i16 + f"v += w{j} * h{j}" for j in R]
    L.append(i16 + "err_sum += abs(t - v)")
    for r in R:
        for j in R:
            L.append(i12 + f"gain[i, {r}, {j}] = {gf(r, j)}")
    L += [
        i12 + f"if {f(OK)} == 0.0:",
        i12 + "    reset_gain(gain[i], delta)",
        i12 + "    healthy_all = False",
        i12 + "experience[i] += 1",
        i12 + "rate = max(1.0 / experience[i], beta)",
        i12 + "error[i] += rate * (err_sum / m - error[i])",
        i12 + "set_size[i] += rate * (micro_total - set_size[i])",
        "    return healthy_all",
    ]
    return "\n".join(L)


def source():
    parts = ['"""Generated by ``python -m xcsf._unrolled_gen``: do not edit (see that module)."""\n'
             "import math\n\nimport numba\n\nfrom ._jit import njit\nfrom .rls import reset_gain\n\n"
             "# The update kernels divide without Python's check for a zero divisor, which would stop\n"
             "# their loops from vectorising: a zero RLS denominator gives inf or nan, and the gain matrix\n"
             "# is then reset as degenerate.\n"
             'njit_vec = numba.njit(cache=True, nogil=True, error_model="numpy")']
    parts += [_match(k) for k in range(1, MAX_K + 1)]
    dispatch = [
        "@njit",
        "def match_ellipsoid(center, transform, x, mset, d2buf, n):",
        '    """Rotating-ellipsoid matching with the loops over ``k`` written out; -1 if ``k`` is',
        f'    larger than {MAX_K} (the caller then runs the generic loop)."""',
        "    k = x.shape[0]",
    ]
    for k in range(1, MAX_K + 1):
        dispatch += [f"    {'if' if k == 1 else 'elif'} k == {k}:",
                     f"        return match_ellipsoid_{k}(center, transform, x, mset, d2buf, n)"]
    dispatch.append("    return -1")
    parts.append("\n".join(dispatch))
    parts += [_members(p) for p in range(2, MAX_P + 1)]
    sizes = ", ".join(str(lane_fields(p)[-1]) for p in range(MAX_P + 1))
    parts.append("\n".join([
        f"LANE_FIELDS = ({sizes})",
        "",
        "",
        "@njit",
        "def lane_size(p):",
        '    """Length of the work array ``update_members`` needs for prediction input length ``p``."""',
        f"    return LANE_FIELDS[p] * {LANE} if p <= {MAX_P} else 1",
    ]))
    dispatch = [
        "@njit",
        "def update_members(weights, gain, center, error, set_size, experience, mset, n_match, x, inp,",
        "                   target, classic, x0, beta, lam, delta, micro_total, lane, pv):",
        '    """The match-set loop of ``learning.update_kernel`` with the loops over ``p`` written out;',
        f'    False if ``p`` is not in 2 .. {MAX_P}, in classic mode not ``k + 1``, or if ``lam`` is not 1',
        '    (the caller then runs the generic loop). ``lane``: a work array of ``lane_size(p)`` floats;',
        '    ``pv[a * m + o]`` gets output ``o`` of member ``a``\'s prediction from before its update."""',
        "    p = weights.shape[2]",
        "    if lam != 1.0 or (classic and p != x.shape[0] + 1):",
        "        return False",
    ]
    for p in range(2, MAX_P + 1):
        dispatch += [f"    {'if' if p == 2 else 'elif'} p == {p}:",
                     f"        update_members_{p}(weights, gain, center, error, set_size, experience, mset,",
                     "                         n_match, x, inp, target, classic, x0, beta, lam, delta,",
                     "                         micro_total, lane, pv)",
                     "        return True"]
    dispatch.append("    return False")
    parts.append("\n".join(dispatch))
    return "\n\n\n".join(parts) + "\n"


if __name__ == "__main__":
    TARGET.write_text(source())
    print("wrote", TARGET)

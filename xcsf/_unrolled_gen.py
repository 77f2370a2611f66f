"""Writes ``xcsf/_unrolled.py``: kernels with the condition dimension ``k`` fixed and the loops
over it written out, for k = 1 .. MAX_K.

Numba compiles a loop over a run-time ``k`` of 2 to 8 as a loop: counters, branches and reloads
cost more than the few multiply-adds. With ``k`` fixed in the source every operand stays in a
register. Matching runs in two loops, distances first, then the indices of the matching
classifiers: the first loop has no data-dependent store, so with the population's centres and
transforms stored classifier-fastest (Fortran order, ``population.allocate``) it vectorises across
classifiers. The generated code performs exactly the floating-point operations of the generic code
(``conditions.distance2``), in the same order, so results are bit for bit the same; a test checks
this and that the file is up to date (``python -m xcsf._unrolled_gen`` rewrites it).
"""
from pathlib import Path

MAX_K = 8
MAX_P = MAX_K + 1
TARGET = Path(__file__).with_name("_unrolled.py")


def _match(k):
    e = ", ".join(f"x{b}" for b in range(k))
    lines = [
        "@njit",
        f"def match_ellipsoid_{k}(center, transform, x, mset, d2buf, n):",
        f"    {e} = {', '.join(f'x[{b}]' for b in range(k))}",
        "    for i in range(n):",
    ]
    lines += [f"        e{b} = x{b} - center[i, {b}]" for b in range(k)]
    lines.append("        d2 = 0.0")
    for a in range(k):
        lines.append("        z = 0.0")
        lines += [f"        z += transform[i, {a}, {b}] * e{b}" for b in range(k)]
        lines.append("        d2 += z * z")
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


def _members(p):
    """The loop over the match set of ``learning.update_kernel`` (experience, RLS step as in
    ``rls.rls_update``, error and set-size estimates) with the prediction input length ``p`` fixed:
    the gain matrix is held in scalars ``g_r_j``."""
    R = range(p)
    ind = " " * 8
    L = [
        "@njit",
        f"def update_members_{p}(weights, gain, center, error, set_size, experience, mset, n_match, x,",
        "                      inp, target, classic, x0, beta, lam, delta, micro_total):",
        "    m = weights.shape[1]",
        "    k = x.shape[0]",
        "    healthy_all = True",
        "    divide = lam != 1.0",
        "    for a in range(n_match):",
        "        i = mset[a]",
        "        experience[i] += 1",
        "        rate = max(1.0 / experience[i], beta)",
        "        if classic:",
        "            inp[0] = x0",
        "            for j in range(k):",
        "                inp[j + 1] = x[j] - center[i, j]",
    ]
    L += [ind + f"h{j} = inp[{j}]" for j in R]
    L += [ind + f"g{r}_{j} = gain[i, {r}, {j}]" for r in R for j in R]
    # P phi, phi^T P and the denominator, in rls_update's order
    L.append(ind + "denom = lam")
    for r in R:
        L.append(ind + "acc = 0.0")
        L.append(ind + "acc2 = 0.0")
        for j in R:
            L.append(ind + f"acc += g{r}_{j} * h{j}")
            L.append(ind + f"acc2 += h{j} * g{j}_{r}")
        L.append(ind + f"gp{r} = acc")
        L.append(ind + f"pg{r} = acc2")
        L.append(ind + f"denom += h{r} * acc")
    L += [ind + f"k{r} = gp{r} / denom" for r in R]
    L.append(ind + "for o in range(m):")
    L.append(ind + "    err = target[o]")
    L += [ind + f"    err -= weights[i, o, {j}] * h{j}" for j in R]
    L += [ind + f"    weights[i, o, {j}] += k{j} * err" for j in R]
    L += [ind + f"l{r}_{j} = g{r}_{j} - k{r} * pg{j}" for r in R for j in R]
    for r in R:
        L.append(ind + "acc = 0.0")
        L += [ind + f"acc += l{r}_{j} * h{j}" for j in R]
        L.append(ind + f"lp{r} = acc")
    L.append(ind + "healthy = True")
    for r in R:
        for j in range(r, p):
            # 0.5 * (a + b) / lam + k_r k_j; x / 1.0 is x exactly, so the division is skipped
            # when lam == 1 (the usual case)
            L.append(ind + f"v = 0.5 * ((l{r}_{j} - lp{r} * k{j}) + (l{j}_{r} - lp{j} * k{r}))")
            L.append(ind + "if divide:")
            L.append(ind + "    v = v / lam")
            L.append(ind + f"v += k{r} * k{j}")
            L.append(ind + "if not math.isfinite(v):")
            L.append(ind + "    healthy = False")
            L.append(ind + f"gain[i, {r}, {j}] = v")
            if j != r:
                L.append(ind + f"gain[i, {j}, {r}] = v")
            else:
                L.append(ind + "if not v > 0.0:")
                L.append(ind + "    healthy = False")
    L += [
        ind + "if not healthy:",
        ind + "    reset_gain(gain[i], delta)",
        ind + "    healthy_all = False",
        ind + "err = 0.0",
        ind + "for o in range(m):",
        ind + "    v = 0.0",
    ]
    L += [ind + f"    v += weights[i, o, {j}] * h{j}" for j in R]
    L += [
        ind + "    err += abs(target[o] - v)",
        ind + "err /= m",
        ind + "error[i] += rate * (err - error[i])",
        ind + "set_size[i] += rate * (micro_total - set_size[i])",
        "    return healthy_all",
    ]
    return "\n".join(L)


def source():
    parts = ['"""Generated by ``python -m xcsf._unrolled_gen``: do not edit (see that module)."""\n'
             "import math\n\nfrom ._jit import njit\nfrom .rls import reset_gain"]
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
    dispatch = [
        "@njit",
        "def update_members(weights, gain, center, error, set_size, experience, mset, n_match, x, inp,",
        "                   target, classic, x0, beta, lam, delta, micro_total):",
        '    """The match-set loop of ``learning.update_kernel`` with the loops over ``p`` written out;',
        f'    False if ``p`` is not in 2 .. {MAX_P} (the caller then runs the generic loop)."""',
        "    p = weights.shape[2]",
    ]
    for p in range(2, MAX_P + 1):
        dispatch += [f"    {'if' if p == 2 else 'elif'} p == {p}:",
                     f"        update_members_{p}(weights, gain, center, error, set_size, experience, mset,",
                     "                         n_match, x, inp, target, classic, x0, beta, lam, delta,",
                     "                         micro_total)",
                     "        return True"]
    dispatch.append("    return False")
    parts.append("\n".join(dispatch))
    return "\n\n\n".join(parts) + "\n"


if __name__ == "__main__":
    TARGET.write_text(source())
    print("wrote", TARGET)

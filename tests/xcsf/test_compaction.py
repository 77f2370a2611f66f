"""The compaction variants (``compaction=``): which classifiers each one updates, which set its GA
runs in and which set predicts, checked on one learning step of a compacting population."""
import warnings

import numpy as np
import pytest

from xcsf import XCSF, learning
from xcsf.estimator import COMPACTION_KINDS
from xcsf.population import COMPACTIONS

SWITCH = 2000


def compacting_model(compaction, seed=0, n_closest=20, n=2500):
    """A small separated-input model (f1-like), 500 iterations into compaction; then GA every
    step and no deletion (``n_max`` huge), so the rows stay where they are for one more step."""
    rng = np.random.default_rng(seed)
    c, y = rng.random((n, 2)), rng.random((n, 2))
    t = c[:, :1] + y[:, :1] + y[:, 1:]
    model = XCSF(n_max=300, compaction_iteration=SWITCH, compaction=compaction,
                 n_closest=n_closest, random_state=seed)
    model.fit(y, t, context=c)
    assert model.compacting_ == (n > SWITCH)
    model.params_ = model.params_._replace(theta_ga=0.0, n_max=10**6)
    return model


def distances(model, context):
    out = np.zeros(model.population_.center.shape[0])
    learning.distances(model.population_, model.params_, np.asarray(context, float), out)
    return out[:model.n_macro_]


def most_active(rows, d2, numerosity, want=20):
    """``rows`` by rising distance, cut where their numerosity reaches ``want``."""
    rows = np.asarray(rows)[np.argsort(d2[rows], kind="stable")]
    return rows[:int(np.searchsorted(np.cumsum(numerosity[rows]), want) + 1)]


def one_step(model, context):
    """Learn from one sample at ``context``; returns (updated rows, rows of the GA set)."""
    pop, n = model.population_, model.n_macro_
    exp, weights = pop.experience[:n].copy(), pop.weights[:n].copy()
    t = model.n_iter_
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.partial_fit(np.array([[0.3, 0.6]]), np.array([[1.5]]), context=np.array([context]))
    assert model.n_macro_ == n     # offspring are copies that merge into their parents
    updated = np.flatnonzero(pop.experience[:n] != exp)
    np.testing.assert_array_equal(pop.weights[:n][pop.experience[:n] == exp], weights[pop.experience[:n] == exp])
    assert np.all(pop.experience[updated] == exp[updated] + 1)
    return updated, np.flatnonzero(pop.timestamp[:n] == t)


def expected_sets(model, context):
    d2 = distances(model, context)
    num = model.population_.numerosity[:model.n_macro_]
    matching = np.flatnonzero(d2 < 1.0)
    closest = most_active(np.arange(d2.size), d2, num, model.n_closest)
    return d2, matching, closest, num


@pytest.fixture(scope="module", params=sorted(k for k in COMPACTIONS if not k.endswith(("greedy", "subsume", "merge"))))
def variant(request):
    return request.param


def test_names_are_validated_and_listed():
    assert set(COMPACTION_KINDS) == set(COMPACTIONS)
    assert XCSF().compaction == "matching"       # the default chosen on the comparison (README, "Compaction kinds")
    with pytest.raises(ValueError, match="compaction='matched'"):
        XCSF(compaction="matched").fit(np.zeros((2, 1)), np.zeros(2))


CANDIDATES = [tuple(x) for x in np.random.default_rng(9).random((50, 2))]


def telling_input(model, variant):
    """The first candidate input where the variant's sets differ from the literal ones: the GA set
    is a strict part of the match set (nearest-ga), or the closest set reaches beyond it (others)."""
    for x in CANDIDATES:
        d2, matching, closest, num = expected_sets(model, x)
        if not matching.size:
            continue
        nearest = most_active(matching, d2, num, model.n_closest)
        error = model.population_.error[:model.n_macro_]
        accurate = most_active(matching, error, num, model.n_closest)
        if (0 < nearest.size < matching.size if variant == "nearest-ga"
                else 0 < accurate.size < matching.size if variant == "accurate-ga"
                else np.setdiff1d(closest, matching).size > 0):
            return x
    pytest.fail("no candidate input tells the sets apart")


def test_each_variant_updates_and_selects_the_sets_it_promises(variant):
    model = compacting_model(variant, n_closest=5 if variant in ("nearest-ga", "accurate-ga") else 20)
    x = telling_input(model, variant)
    d2, matching, closest, num = expected_sets(model, x)
    updated, ga = one_step(model, x)
    if variant == "closest":                  # SPEC read literally: the closest set for everything
        want_updated, want_ga = closest, closest
    elif variant == "closest-matched":        # the closest set, but only its matching members learn
        want_updated, want_ga = np.intersect1d(closest, matching), closest
    elif variant == "matching":               # the match set, as before compaction
        want_updated, want_ga = matching, matching
    elif variant == "nearest-ga":             # the match set learns, GA in its closest part
        want_updated, want_ga = matching, most_active(matching, d2, num, model.n_closest)
    else:                                     # accurate-ga: the match set learns, GA in its most accurate part
        error = model.population_.error[:model.n_macro_]     # as the update just left them
        want_updated, want_ga = matching, most_active(matching, error, num, model.n_closest)
    np.testing.assert_array_equal(updated, np.sort(want_updated))
    np.testing.assert_array_equal(ga, np.sort(want_ga))


def test_closest_matched_updates_no_member_outside_its_condition():
    model = compacting_model("closest-matched")
    x = telling_input(model, "closest-matched")
    d2, matching, closest, _ = expected_sets(model, x)
    outside = np.setdiff1d(closest, matching)
    updated, _ = one_step(model, x)
    assert not np.intersect1d(updated, outside).size
    assert np.all(d2[updated] < 1.0)


@pytest.mark.parametrize("name", ["matching", "nearest-ga", "accurate-ga"])
def test_an_input_no_condition_contains_teaches_nothing_and_is_predicted_by_the_closest_set(name):
    model = compacting_model(name)
    far = (3.0, 3.0)
    d2, matching, closest, _ = expected_sets(model, far)
    assert matching.size == 0
    np.testing.assert_array_equal(np.sort(model.match_set(np.array(far))), np.sort(closest))
    updated, ga = one_step(model, far)
    assert updated.size == 0 and ga.size == 0


def test_prediction_uses_the_set_the_variant_learns_with(variant):
    model = compacting_model(variant)
    x = np.array([0.4, 0.7])
    d2, matching, closest, _ = expected_sets(model, x)
    rows = np.sort(model.match_set(x))
    np.testing.assert_array_equal(rows, np.sort(closest if variant.startswith("closest") else matching))
    lm = model.local_models(x)
    phi = np.array([1.0, 0.3, 0.6])
    want = (lm["fitness"] @ (lm["weights"][:, 0, :] @ phi)) / lm["fitness"].sum()
    assert model.predict(np.array([[0.3, 0.6]]), context=x[None])[0] == pytest.approx(want, rel=1e-12)


def test_match_counts_count_conditions_that_contain_the_input():
    model = compacting_model("matching")
    xs = np.array([[0.5, 0.5], [0.1, 0.9], [3.0, 3.0]])
    want = [int(np.sum(distances(model, x) < 1.0)) for x in xs]
    np.testing.assert_array_equal(model.match_counts(xs), want)
    assert want[2] == 0 and want[0] > 0


@pytest.mark.parametrize("name", ["matching-greedy", "nearest-ga-greedy", "matching-merge"])
def test_greedy_pass_at_the_switch_merges_classifiers_and_keeps_the_micro_count(name):
    rng = np.random.default_rng(4)
    c, y = rng.random((2001, 2)), rng.random((2001, 2))
    t = c[:, 0] + y[:, 0] + y[:, 1]
    plain = XCSF(n_max=300, compaction_iteration=2000, compaction=name.split("-")[0] if name.startswith(
        "matching") else "nearest-ga",
                 random_state=4).fit(y, t, context=c)
    greedy = XCSF(n_max=300, compaction_iteration=2000, compaction=name, random_state=4).fit(y, t, context=c)
    assert greedy.n_macro_ < (0.95 if name.endswith("merge") else 0.8) * plain.n_macro_
    assert greedy.n_micro_ == plain.n_micro_   # the absorbed micro-classifiers live on
    if name.endswith("merge"):                 # near-duplicates only: fewer merges than greedy
        full = XCSF(n_max=300, compaction_iteration=2000, compaction="matching-greedy",
                    random_state=4).fit(y, t, context=c)
        assert greedy.n_macro_ > full.n_macro_


def test_set_subsumption_folds_contained_members_into_the_most_general_accurate_one():
    from tests.xcsf.test_xcsf_mechanisms import params
    from xcsf.conditions import write_transform
    from xcsf.evolution import set_subsumption
    from xcsf.population import allocate

    pop = allocate(20, 2, 1, 1, 3)
    rows = [  # centre, stretch, error, experience, numerosity
        ((0.5, 0.5), (0.10, 0.10), 0.001, 50, 2),   # inside the big one: absorbed
        ((0.95, 0.95), (0.30, 0.30), 0.001, 50, 1),  # reaches outside it: kept
        ((0.5, 0.5), (0.45, 0.45), 0.005, 50, 3),   # the most general accurate one: the subsumer
        ((0.6, 0.5), (0.05, 0.05), 0.500, 1, 1),    # inside, inaccurate and new: absorbed all the same
        ((0.5, 0.5), (0.60, 0.60), 0.050, 50, 1),   # more general but inaccurate: not a subsumer, kept
    ]
    for i, (c, s, e, x, num) in enumerate(rows):
        pop.center[i], pop.stretch[i], pop.error[i], pop.experience[i], pop.numerosity[i] = c, s, e, x, num
        write_transform(pop.transform[i], pop.stretch[i], pop.angle[i], 0)
    pop.meta[0], pop.meta[1] = 5, 8
    mset = np.array([0, 1, 2, 3, 4], np.int64)
    d2buf = np.array([0.0, 1.0, 2.0, 3.0, 4.0] + [9.0] * 18)
    n = set_subsumption(pop, params(), mset, 5, d2buf)
    assert (n, pop.meta[0], pop.meta[1]) == (3, 3, 8)    # rows gone, micro-classifiers kept
    kept = {tuple(np.round(pop.stretch[i], 2)): (pop.numerosity[i], d2buf[i]) for i in mset[:n]}
    assert kept == {(0.45, 0.45): (6, 2.0), (0.3, 0.3): (1, 1.0), (0.6, 0.6): (1, 4.0)}
    assert sorted(mset[:n]) == [0, 1, 2]
    # nothing accurate and experienced: nothing happens
    pop.error[:3] = 0.5
    assert set_subsumption(pop, params(), mset, 3, d2buf) == 3 and pop.meta[0] == 3


def test_subsume_kinds_fold_what_the_most_general_accurate_member_contains():
    from xcsf.conditions import contains

    model = compacting_model("matching-subsume", n=SWITCH)   # the next step is the first to compact
    model.params_ = model.params_._replace(eps0=1.0)         # every experienced member may subsume
    pop, prm = model.population_, model.params_
    for x in CANDIDATES:
        d2, matching, _, _ = expected_sets(model, x)
        accurate = [i for i in matching if pop.experience[i] > prm.theta_sub and pop.error[i] < prm.eps0]
        if not accurate:
            continue
        best = max(accurate, key=lambda i: np.prod(pop.stretch[i]))
        inside = [j for j in matching if j != best and contains(
            pop.center[best], pop.stretch[best], pop.transform[best], pop.center[j], pop.stretch[j],
            pop.angle[j], prm.kind)]
        if inside:
            break
    else:
        pytest.fail("no candidate input has a member to subsume")
    n, micro, absorbed = model.n_macro_, model.n_micro_, pop.numerosity[inside].sum()
    num_best, center_best, stretch_best = pop.numerosity[best], pop.center[best].copy(), pop.stretch[best].copy()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model.partial_fit(np.array([[0.3, 0.6]]), np.array([[1.5]]), context=np.array([x]))
    assert model.n_macro_ == n - len(inside)
    assert model.n_micro_ in (micro, micro + 2)    # the absorbed live on; a GA adds two copies
    same = np.all(pop.center[:model.n_macro_] == center_best, axis=1) & np.all(
        pop.stretch[:model.n_macro_] == stretch_best, axis=1)
    row = int(np.flatnonzero(same)[0])
    assert pop.numerosity[row] >= num_best + absorbed
    assert model.n_micro_ == pop.numerosity[:model.n_macro_].sum()


def test_a_model_file_from_before_compaction_kinds_keeps_the_literal_kind(tmp_path):
    """Files written before ``compaction=`` existed lack it in their parameters: they compacted by
    the closest set, and go on doing so after loading, whatever the default is now."""
    import json

    model = XCSF(n_max=50, compaction_iteration=10, random_state=0).fit(
        np.random.default_rng(0).random((20, 1)), np.zeros(20), context=np.random.default_rng(1).random((20, 2)))
    path = tmp_path / "m.npz"
    model.save(path)
    with np.load(path) as data:
        arrays = dict(data)
    header = json.loads(bytes(arrays["header"]).decode())
    del header["params"]["compaction"], header["digest"]   # an old file: no kind and no digest
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    np.savez(path, **arrays)
    assert XCSF.load(path).compaction == "closest"
    assert model.compaction == "matching"


def test_a_fitted_model_is_switched_to_another_kind_for_the_learning_that_follows():
    from xcsf.population import COMPACTIONS as modes
    from xcsf.retune import set_learning_params

    model = compacting_model("matching")
    set_learning_params(model, compaction="accurate-ga", n_closest=7)
    assert model.params_.compaction_mode == modes["accurate-ga"][0] and model.params_.n_closest == 7
    with pytest.raises(ValueError, match="compaction"):
        set_learning_params(model, compaction="lazy")
    assert model.compaction == "accurate-ga" and model.params_.compaction_mode == modes["accurate-ga"][0]

"""scikit-learn's conventions on XCSF (issues 6 and 10): its own ``check_estimator`` suite with no
expected failure, parameters stored as given and validated when learning starts, and the run
options (``n_iter``, ``progress``) as constructor parameters that ``clone`` and ``GridSearchCV`` set.

scikit-learn itself skips ``check_array_api_input`` (unless SCIPY_ARRAY_API=1) and
``check_regressor_data_not_an_array`` when pandas is missing.
"""
import json

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV
from sklearn.utils.estimator_checks import parametrize_with_checks

from xcsf import XCSF


@parametrize_with_checks([XCSF(random_state=0)])
def test_scikit_learn_estimator_checks(estimator, check):
    check(estimator)


def _data(n=120, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.uniform(size=(n, 2))
    return X, np.sin(3 * X[:, 0]) + X[:, 1]


def _arrays(model):
    return {f: getattr(model.population_, f).copy() for f in model.population_._fields}


def _assert_same_population(a, b):
    for f, arr in _arrays(a).items():
        np.testing.assert_array_equal(arr, getattr(b.population_, f), err_msg=f)


def test_bad_parameters_are_stored_and_refused_when_learning_starts():
    X, y = _data()
    model = XCSF(n_max=-1)                      # stored as given, as scikit-learn wants
    assert model.n_max == -1
    for learn in (model.fit, model.partial_fit):
        with pytest.raises(ValueError, match=r"^n_max=-1 is invalid: must be an integer >= 1"):
            learn(X, y)
        assert not hasattr(model, "population_")
    # set_params stores a bad value too; learning refuses it before it changes anything
    fitted = XCSF(n_max=20, random_state=0).fit(X, y)
    before, n_iter = _arrays(fitted), fitted.n_iter_
    assert fitted.set_params(tau=0) is fitted and fitted.tau == 0
    with pytest.raises(ValueError, match=r"^tau=0 is invalid: must be in \(0, 1\]"):
        fitted.partial_fit(X, y)
    assert fitted.n_iter_ == n_iter
    for f, arr in before.items():
        np.testing.assert_array_equal(getattr(fitted.population_, f), arr, err_msg=f)
    with pytest.raises(ValueError, match="tau=0 is invalid"):
        fitted.fit(X, y)
    for kwargs, words in [(dict(n_iter=0), "n_iter=0 is invalid"), (dict(n_iter=2.5), "n_iter=2.5"),
                          (dict(progress="yes"), "progress='yes' is invalid")]:
        with pytest.raises(ValueError, match=words):
            XCSF(**kwargs).fit(X, y)


def test_grid_search_sets_n_iter_and_eps0_and_clone_keeps_the_run_options():
    X, y = _data()
    # the score reports what each candidate really learnt with: its iterations and its eps0
    search = GridSearchCV(XCSF(n_max=30, random_state=0), {"n_iter": [40, 300], "eps0": [0.01, 0.5]},
                          cv=2, scoring=lambda m, X, y: m.n_iter_ + m.params_.eps0)
    search.fit(X, y)
    for params, score in zip(search.cv_results_["params"], search.cv_results_["mean_test_score"]):
        assert score == params["n_iter"] + params["eps0"]
    assert search.best_params_ == {"n_iter": 300, "eps0": 0.5}
    best = search.best_estimator_
    assert best.n_iter == 300 and best.n_iter_ == 300
    _assert_same_population(best, XCSF(n_max=30, random_state=0, n_iter=300, eps0=0.5).fit(X, y))
    model = XCSF(n_max=30, n_iter=250, progress=False, random_state=3)
    twin = clone(model)
    assert twin.get_params() == model.get_params() and twin.n_iter == 250
    model.fit(X, y)
    twin.fit(X, y)
    assert model.n_iter_ == twin.n_iter_ == 250
    _assert_same_population(model, twin)


def test_fit_keywords_override_the_run_options_for_one_call():
    X, y = _data()
    a = XCSF(n_max=30, n_iter=500, random_state=1).fit(X, y)
    b = XCSF(n_max=30, random_state=1).fit(X, y, n_iter=500)
    c = XCSF(n_max=30, n_iter=80, random_state=1)
    c.fit(X, y, n_iter=500)
    assert a.n_iter_ == b.n_iter_ == c.n_iter_ == 500
    assert c.n_iter == 80                       # the parameter stays as it was
    _assert_same_population(a, b)
    _assert_same_population(a, c)
    assert c.fit(X, y).n_iter_ == 80
    assert XCSF(n_max=30, random_state=1).fit(X, y).n_iter_ == len(X)     # default: one per sample
    with pytest.raises(ValueError, match="n_iter=0 is invalid"):
        XCSF(n_max=30).fit(X, y, n_iter=0)


def test_run_options_are_saved_only_where_they_differ_from_their_defaults(tmp_path):
    X, y = _data()
    for kwargs, run in [({}, None), (dict(n_iter=90), {"n_iter": 90}),
                        (dict(n_iter=90, progress=True), {"n_iter": 90, "progress": True})]:
        model = XCSF(n_max=20, random_state=0, **kwargs).fit(X, y, progress=False)
        path = tmp_path / "m.npz"
        model.save(path)
        with np.load(path) as z:
            header = json.loads(z["header"].tobytes().decode())
        assert header.get("run") == run
        assert "n_iter" not in header["params"] and "progress" not in header["params"]
        loaded = XCSF.load(path)
        assert loaded.get_params() == model.get_params()
        _assert_same_population(loaded, model)


def test_set_params_on_a_fitted_model_takes_effect_or_is_refused_by_name(tmp_path):
    """The learning knobs take effect at once, in memory as in the saved file; a parameter that the
    fit fixed is refused by name by partial_fit and save until it is set back or the model is
    fitted again (a saved n_max=50 over a population of 203 rows did not load; an eps0 set after
    fitting was used by the reloaded model only)."""
    X, y = _data()
    model = XCSF(n_max=30, random_state=0).fit(X, y)
    path = tmp_path / "m.npz"
    model.set_params(eps0=0.5, n_closest=7)
    assert model.params_.eps0 == 0.5 and model.params_.n_closest == 7
    model.save(path)
    reloaded = XCSF.load(path)
    for m in (model, reloaded):
        m.partial_fit(X[:40], y[:40])
    _assert_same_population(model, reloaded)
    assert reloaded.params_.eps0 == 0.5
    for name, value in (("n_max", 50), ("condition", "interval"), ("x0", 2.0), ("random_state", 9),
                        ("compaction_iteration", 10), ("condition_range", (0.0, 2.0))):
        fitted = getattr(model, name)
        model.set_params(**{name: value})
        assert getattr(model, name) == value                 # stored, as scikit-learn wants
        for act in (lambda: model.partial_fit(X[:5], y[:5]), lambda: model.save(tmp_path / "x.npz")):
            with pytest.raises(ValueError, match=rf"^(cannot save \S+: )?{name}=.* cannot change after fitting"):
                act()
        assert not (tmp_path / "x.npz").exists()
        model.set_params(**{name: fitted})
    model.partial_fit(X[:5], y[:5])
    model.save(tmp_path / "x.npz")
    # fit starts over with the new value, as scikit-learn's fit does
    model.set_params(n_max=50).fit(X, y)
    assert model.population_.center.shape[0] == 53
    model.save(path)
    assert XCSF.load(path).n_max == 50


def test_values_the_kernels_cannot_hold_are_refused_by_name_before_learning():
    """An integer beyond int64 reached numba as an untyped object (a TypingError from inside
    numba, at fit or, through set_learning_params, at predict); a fitness above 1 or a normalisation
    that overflows reached the arithmetic."""
    from xcsf.retune import set_learning_params
    X, y = _data()
    for name in ("n_closest", "n_max", "compaction_iteration"):
        with pytest.raises(ValueError, match=rf"^{name}={10 ** 30} is invalid: .*at most 2\*\*62"):
            XCSF(**{name: 10 ** 30}).fit(X, y)
    model = XCSF(n_max=20, random_state=0).fit(X, y)
    with pytest.raises(ValueError, match=r"^n_closest=10{30} is invalid"):
        set_learning_params(model, n_closest=10 ** 30)
    assert np.all(np.isfinite(model.predict(X)))
    with pytest.raises(ValueError, match=r"^init_fitness=2 is invalid: must be in \(0, 1\]"):
        XCSF(init_fitness=2).fit(X, y)
    with pytest.raises(ValueError, match=r"^condition_range=.* needs bounds with \|value\| <= 1e\+150"):
        XCSF(condition_range=(-1e300, 1e300)).fit(X, y)
    with pytest.raises(ValueError, match=r"X column 0 lies beyond \|value\| <= 1e\+150 once mapped"):
        XCSF(condition_range=(0.0, 1e-300)).fit(X, y)

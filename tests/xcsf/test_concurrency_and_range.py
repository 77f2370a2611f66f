"""One estimator, one thread at a time (issue 15, item 2), and condition inputs outside
``condition_range`` named in a warning (item 6)."""

import pickle
import threading
import warnings

import numpy as np
import pytest
from sklearn.base import clone

from xcsf import XCSF
from xcsf.estimator import ConditionRangeWarning, ModelInUseError


def _data(n=400, seed=0):
    rng = np.random.default_rng(seed)
    c = rng.random((n, 2))
    x = rng.random((n, 2))
    return x, c[:, 0] + x[:, 0], c


def test_a_second_thread_cannot_train_a_model_in_use_and_the_state_stays_whole():
    x, y, c = _data()
    model = XCSF(n_max=60, random_state=0).fit(x, y, context=c)
    inside, release, seen = threading.Event(), threading.Event(), []

    def callback(m, it, e):          # holds the first fit inside the model's lock
        inside.set()
        release.wait(10)

    first = threading.Thread(target=lambda: model.fit(x, y, context=c, callback=callback, callback_every=200))
    first.start()
    assert inside.wait(10)
    for call in (lambda: model.fit(x, y, context=c), lambda: model.partial_fit(x, y, context=c)):
        with pytest.raises(ModelInUseError, match="another thread"):
            call()
    reader = threading.Thread(target=lambda: seen.append(model.predict(x[:5], context=c[:5])))
    reader.start()                   # a reader waits for the learner instead of reading half a state
    reader.join(0.3)
    assert reader.is_alive() and not seen
    release.set()
    first.join(10)
    reader.join(10)
    assert len(seen) == 1
    ref = XCSF(n_max=60, random_state=0)
    ref.fit(x, y, context=c)
    ref.fit(x, y, context=c)         # what the first thread's fit gives, undisturbed
    np.testing.assert_array_equal(model.population_.weights, ref.population_.weights)
    assert model.n_micro_ <= 60


def test_the_lock_is_reentrant_and_never_copied():
    x, y, c = _data()
    seen = []
    model = XCSF(n_max=40, random_state=0)
    model.fit(x, y, context=c, callback=lambda m, it, e: seen.append(m.predict(x[:2], context=c[:2])),
              callback_every=100)
    assert len(seen) == 4
    copy = pickle.loads(pickle.dumps(model))
    assert copy.__dict__.get("_lock") is not model.__dict__.get("_lock")
    clone(model).fit(x, y, context=c)


def test_context_outside_the_condition_range_is_named_in_a_warning():
    x, y, c = _data()
    with pytest.warns(ConditionRangeWarning, match=r"context column 1 .* outside condition_range \[0, 1\]"):
        XCSF(n_max=40, random_state=0).fit(x, y, context=c * [1.0, 100.0])
    with pytest.warns(ConditionRangeWarning, match="X column 0"):
        XCSF(n_max=40, random_state=0).fit(x - 2.0, y)
    with pytest.warns(ConditionRangeWarning, match=r"context column 0 has values in \[0\.\d+, 1\.4\d*\]"):
        XCSF(n_max=40, random_state=0).fit(x, y, context=c * [1.5, 1.0])   # a little above
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConditionRangeWarning)
        XCSF(n_max=40, random_state=0).fit(x, y, context=c)                      # inside: silent
        model = XCSF(n_max=40, condition_range="data", random_state=0).fit(x, y, context=c * 100)
    with pytest.warns(ConditionRangeWarning, match="context column 0"):
        model.partial_fit(x, y, context=c * 100 + [1e4, 0])

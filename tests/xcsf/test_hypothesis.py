"""Property-based tests of the learner (issue 6): random bad and edge inputs thrown at fit,
partial_fit, predict, the parameters and save/load. Each example must end in a clear error (an
exception of the documented kind whose message names the argument) or in a correct result (finite
predictions of the right shape, the very same model), never in a crash of another kind or a hang.
Bounded: the whole file runs in well under a minute (``max_examples`` per test, no deadline,
derandomised so a run is reproducible). The arm side's are in ``tests/test_hypothesis.py``."""
from __future__ import annotations

import functools
import json
import math
import re

import numpy as np
import pytest
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from tests._strategies import SETTINGS, TEXT
from xcsf import XCSF, ModelFileError
from xcsf.estimator import MAX_ABS_VALUE

EDGE = [0.0, -0.0, 1.0, -1.0, 5e-324, -1e-300, 1e100, -MAX_ABS_VALUE, MAX_ABS_VALUE, 1.0000001e150,
        -1e300, 1.7976931348623157e308, math.nan, math.inf, -math.inf]


CLEAN = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
NOT_ARRAYS = st.sampled_from([None, "abc", [[1.0, 2.0], [3.0]], {"a": 1}, [[1 + 2j, 0j]], [["x", "y"]],
                              [[True, False]]])


@st.composite
def maybe_bad_array(draw, rows, cols=None, one_d=False):
    """Mostly a clean float array of ``rows`` rows; sometimes one edge value planted in it,
    sometimes another shape, sometimes not an array at all."""
    kind = draw(st.sampled_from(["clean", "clean", "edge", "edge", "shape", "other"]))
    if kind == "other":
        return draw(NOT_ARRAYS)
    if kind == "shape":
        return draw(hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4),
                               elements=CLEAN))
    if one_d and draw(st.booleans()):
        shape = (rows,)
    else:
        shape = (rows, draw(st.integers(1, 3)) if cols is None else cols)
    a = draw(hnp.arrays(np.float64, shape, elements=CLEAN))
    if kind == "edge" and a.size:
        a.flat[draw(st.integers(0, a.size - 1))] = draw(st.sampled_from(EDGE))
    return a


def valid_2d(a, rows, cols=None, one_d=False):
    """Would XCSF accept ``a``? (its documented rules, written independently: real numbers, 2-D
    (targets: 1-D too), ``rows`` rows, at least one column, finite, |value| <= MAX_ABS_VALUE)"""
    try:
        a = np.asarray(a)
    except ValueError:                    # ragged
        return False
    if a.dtype.kind not in "biuf":
        return False
    if a.ndim == 1 and one_d:
        a = a.reshape(-1, 1)
    if a.ndim != 2 or a.shape[0] != rows or a.shape[0] == 0 or a.shape[1] == 0:
        return False
    if cols is not None and a.shape[1] != cols:
        return False
    return bool(np.all(np.abs(a) <= MAX_ABS_VALUE))


def rows_of(X) -> int:
    try:
        return np.asarray(X).shape[0] if np.ndim(X) >= 1 else -1
    except ValueError:                    # ragged
        return -1


def assert_clear_error(exc, names=("X", "y", "context")):
    msg = str(exc)
    assert isinstance(exc, (ValueError, TypeError)), repr(exc)
    assert re.search(r"\b(%s)\b" % "|".join(names), msg), msg


@st.composite
def datasets(draw):
    n = draw(st.integers(0, 12))
    rows = lambda: draw(st.sampled_from([n, n, n, n, n + 1, max(n - 1, 0)]))  # noqa: E731
    X = draw(maybe_bad_array(n))
    y = draw(maybe_bad_array(rows(), one_d=True))
    context = draw(st.one_of(st.none(), maybe_bad_array(rows())))
    return X, y, context


def check_fit(model, X, y, context, method="fit"):
    """Runs fit/partial_fit and checks the outcome against the independent rules."""
    n = rows_of(X)
    ok = valid_2d(X, n) and valid_2d(y, n, one_d=True) and (context is None or valid_2d(context, n))
    try:
        getattr(model, method)(X, y, context=context)
    except (ValueError, TypeError) as exc:
        assert not ok, f"valid input refused: {exc}"
        assert_clear_error(exc)
        event(f"fit: refused ({type(exc).__name__})")
        return None
    assert ok, "invalid input accepted"
    event("fit: accepted")
    pred = model.predict(X, context=context)
    y = np.asarray(y)
    assert pred.shape == ((n,) if y.ndim == 1 else (n, y.shape[1]))
    assert np.all(np.isfinite(pred))
    return pred


@settings(max_examples=300, **SETTINGS)
@given(datasets())
def test_fit_gives_a_clear_error_or_finite_predictions(data):
    X, y, context = data
    check_fit(XCSF(n_max=10, random_state=0), X, y, context)


def _arrays(model):
    return {f: getattr(model.population_, f).copy() for f in model.population_._fields}


@functools.lru_cache(maxsize=None)
def _fitted(separated: bool):
    rng = np.random.default_rng(0)
    X = rng.uniform(-1, 1, (200, 2))
    c = rng.uniform(0, 1, (200, 2))
    y = np.stack([X[:, 0] * c[:, 0], X[:, 1] + c[:, 1]], axis=1)
    model = XCSF(n_max=30, random_state=0)
    return model.fit(X, y, context=c if separated else None)


@settings(max_examples=200, **SETTINGS)
@given(separated=st.booleans(), data=st.data())
def test_partial_fit_refuses_a_bad_batch_and_leaves_the_model_as_it_was(separated, data):
    import copy
    model = copy.deepcopy(_fitted(separated))
    before = _arrays(model)
    n = data.draw(st.integers(0, 8))
    X = data.draw(maybe_bad_array(n, cols=data.draw(st.sampled_from([2, 2, 2, 3]))))
    y = data.draw(maybe_bad_array(n, cols=data.draw(st.sampled_from([2, 2, 1]))))
    context = data.draw(maybe_bad_array(n, cols=2)) if separated or data.draw(st.booleans()) else None
    n = rows_of(X)
    ok = (valid_2d(X, n, 2) and valid_2d(y, n, 2)
          and ((context is None) != separated) and (context is None or valid_2d(context, n, 2)))
    try:
        model.partial_fit(X, y, context=context)
    except (ValueError, TypeError) as exc:
        event("partial_fit: refused")
        assert not ok, f"valid batch refused: {exc}"
        assert_clear_error(exc)
        after = _arrays(model)
        for f, a in before.items():
            np.testing.assert_array_equal(after[f], a)    # a refused batch changes nothing
        return
    assert ok, "invalid batch accepted"
    event("partial_fit: accepted")
    assert np.all(np.isfinite(model.predict(X, context=context)))


@settings(max_examples=300, **SETTINGS)
@given(separated=st.booleans(), data=st.data())
def test_predict_gives_a_clear_error_or_finite_predictions(separated, data):
    model = _fitted(separated)
    n = data.draw(st.integers(0, 10))
    X = data.draw(maybe_bad_array(n, cols=data.draw(st.sampled_from([2, 2, 2, 1, 3]))))
    context = data.draw(st.one_of(st.none(), maybe_bad_array(n, cols=data.draw(st.sampled_from([2, 2, 3])))))
    n = rows_of(X)
    ok = valid_2d(X, n, 2) and ((context is None) != separated) and (context is None or valid_2d(context, n, 2))
    try:
        pred = model.predict(X, context=context)
    except (ValueError, TypeError) as exc:
        event("predict: refused")
        assert not ok, f"valid input refused: {exc}"
        assert_clear_error(exc)
        if separated and context is None and valid_2d(X, n, 2):
            assert "context is missing" in str(exc)
        return
    assert ok, "invalid input accepted"
    assert pred.shape == (n, 2) and np.all(np.isfinite(pred))
    event("predict: accepted")


PARAM_VALUES = st.one_of(
    st.integers(-5, 100), st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(
        [None, True, False, "data", "ellipsoid", "interval", "cube", "closest", "greedy", (0.0, 1.0),
         (1.0, 0.0), (0, math.inf), [0.0, 2.0], 0, 1, 0.5, 1e-9, -1e-9, np.int64(3), np.float64(0.2)]))
PARAMS = ["n_max", "beta", "alpha", "nu", "eps0", "theta_ga", "tau", "chi", "mu", "theta_del", "delta",
          "theta_sub", "subsumption", "r0", "rls_delta", "rls_lambda", "x0", "init_fitness",
          "fitness_reduction", "angle_step", "condition", "compaction_iteration", "compaction",
          "n_closest", "condition_range", "random_state", "n_iter", "progress"]


@settings(max_examples=300, **SETTINGS)
@given(name=st.sampled_from(PARAMS), value=PARAM_VALUES)
def test_learning_refuses_out_of_range_parameters_by_name(name, value):
    model = XCSF(n_max=20, **{name: value}) if name != "n_max" else XCSF(n_max=value)
    assert getattr(model, name) is value            # stored as given
    rng = np.random.default_rng(1)
    X = rng.uniform(0, 1, (60, 2))
    try:
        pred = model.fit(X, X.sum(axis=1)).predict(X)
    except ValueError as exc:
        event("parameter: refused")
        assert str(exc).startswith(f"{name}=") or name in str(exc), str(exc)
        assert not hasattr(model, "population_")    # refused before any learning
        with pytest.raises(ValueError, match=name):    # set_params, then partial_fit, the same way
            XCSF().set_params(**{name: value}).partial_fit(X, X.sum(axis=1))
        return
    # accepted: the short fit worked and predicts finite values
    assert np.all(np.isfinite(pred))
    event("parameter: accepted, fitted")


# ------------------------------------------------------------------------------ model files
@functools.lru_cache(maxsize=None)
def _model_bytes():
    import tempfile
    from pathlib import Path
    path = Path(tempfile.mkdtemp()) / "m.npz"
    _fitted(True).save(path)
    return path.read_bytes()


@settings(max_examples=200, **SETTINGS)
@given(edits=st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)), min_size=1, max_size=4),
       cut=st.one_of(st.none(), st.integers(0, 10**6)), tail=st.binary(max_size=20))
def test_load_refuses_damaged_files_or_gives_the_same_model(tmp_path_factory, edits, cut, tail):
    raw = bytearray(_model_bytes())
    for pos, value in edits:
        raw[pos % len(raw)] = value
    if cut is not None:
        raw = raw[: cut % (len(raw) + 1)]
    raw += tail
    assume(bytes(raw) != _model_bytes())
    path = tmp_path_factory.mktemp("damaged") / "m.npz"
    path.write_bytes(bytes(raw))
    try:
        loaded = XCSF.load(path)
    except ModelFileError as exc:
        assert str(path) in str(exc)
        event("damaged file: refused")
        return
    event("damaged file: loaded, identical")
    good = _fitted(True)
    for f in good.population_._fields:
        np.testing.assert_array_equal(getattr(loaded.population_, f), getattr(good.population_, f))
    assert loaded.get_params() == good.get_params()


@settings(max_examples=100, **SETTINGS)
@given(content=st.one_of(st.binary(max_size=300), st.binary(max_size=300).map(lambda b: b"PK\x03\x04" + b)))
def test_load_refuses_arbitrary_bytes(tmp_path_factory, content):
    path = tmp_path_factory.mktemp("junk") / "junk.npz"
    path.write_bytes(content)
    with pytest.raises(ModelFileError):
        XCSF.load(path)


@settings(max_examples=100, **SETTINGS)
@given(header=st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | TEXT(max_size=5),
                           lambda kids: st.lists(kids, max_size=3) | st.dictionaries(TEXT(max_size=8), kids,
                                                                                      max_size=4),
                           max_leaves=10),
       keep=st.sampled_from(["format", "format+version", "all"]))
def test_load_refuses_random_headers(tmp_path_factory, header, keep):
    """A valid archive with a random (JSON) header, sometimes grafted onto the real one."""
    import io as _io
    with np.load(_io.BytesIO(_model_bytes())) as z:
        data = {k: z[k] for k in z.files}
    real = json.loads(data["header"].tobytes().decode())
    if isinstance(header, dict):
        base = {"format": real["format"]}
        if keep != "format":
            base["version"] = real["version"]
        if keep == "all":
            base = dict(real)
        header = {**base, **header}
        assume(header != real)
    data["header"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    path = tmp_path_factory.mktemp("hdr") / "m.npz"
    np.savez(path, **data)
    try:
        loaded = XCSF.load(path)
    except ModelFileError:
        event("random header: refused")
        return
    event("random header: loaded, identical")
    # only extra, unknown keys can leave a loadable file: then it is the same model
    np.testing.assert_array_equal(loaded.population_.weights, _fitted(True).population_.weights)

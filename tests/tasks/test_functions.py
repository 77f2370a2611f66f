"""The test functions f1, f2, f3 of Butz & Herbort (2008), section 3, and their sampler."""
import math

import numpy as np
import pytest

from tasks.experiments.functions import FUNCTIONS, f1, f2, f3, sample


def test_f1_hand_computed():
    x = np.array([[0.5, 0.9]])          # x2 must not matter
    y = np.array([[0.2, 0.3]])
    out = f1(x, y, m=2, a=2, b=1)
    assert out.shape == (1, 2)
    np.testing.assert_allclose(out, [[2 * (0.5 + 0.2 + 0.3), 2 * (0.5 + 0.2 + 0.6)]])
    np.testing.assert_allclose(f1(np.array([[0.5, 0.1]]), y, m=2, a=2, b=1), out)


def test_f1_b_scales_x1_only():
    x = np.array([[0.25, 0.0]])
    y = np.array([[0.1, 0.4]])
    np.testing.assert_allclose(f1(x, y, m=1, a=1, b=3), [[3 * 0.25 + 0.1 + 0.4]])


def test_f2_hand_computed():
    x = np.array([[0.1, 0.2, 0.3]])
    y = np.array([[0.4, 0.5]])
    out = f2(x, y, m=3, a=1, b=2)
    np.testing.assert_allclose(out, [[1.2 + 0.4 + 0.5, 1.2 + 0.4 + 1.0, 1.2 + 0.4 + 1.5]])
    np.testing.assert_allclose(f2(x, y, m=1, a=-0.5, b=1), [[-0.5 * (0.6 + 0.4 + 0.5)]])


def test_f3_hand_computed():
    x = np.array([[0.1, 0.7]])
    y = np.array([[0.2, 0.3]])
    out = f3(x, y, m=2, a=1.5, b=math.pi)
    expect = [1.5 * (math.sin(0.1 * math.pi) + 0.2 + 0.3), 1.5 * (math.sin(0.7 * math.pi) + 0.2 + 0.6)]
    np.testing.assert_allclose(out, [expect])


def test_f3_output_j_uses_x_j():
    rng = np.random.default_rng(0)
    x = rng.random((50, 3))
    y = rng.random((50, 2))
    base = f3(x, y, m=3, b=2 * math.pi)
    for j in range(3):
        x2 = x.copy()
        x2[:, j] = rng.random(50)
        changed = f3(x2, y, m=3, b=2 * math.pi)
        for o in range(3):
            if o == j:
                assert np.all(np.abs(changed[:, o] - base[:, o]) > 0)
            else:
                np.testing.assert_array_equal(changed[:, o], base[:, o])
    # m = 1 uses x_1 only
    np.testing.assert_allclose(f3(x, y, m=1, b=1), np.sin(x[:, :1]) + y[:, :1] + y[:, 1:])


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_vectorised_matches_rowwise(name):
    f = FUNCTIONS[name]
    rng = np.random.default_rng(1)
    x = rng.random((20, 3))
    y = rng.random((20, 2))
    out = f(x, y, m=3, a=2, b=1.5)
    assert out.shape == (20, 3)
    for r in range(20):
        for j in range(1, 4):
            if name == "f1":
                ctx = 1.5 * x[r, 0]
            elif name == "f2":
                ctx = 1.5 * x[r].sum()
            else:
                ctx = math.sin(1.5 * x[r, j - 1])
            assert out[r, j - 1] == pytest.approx(2 * (ctx + y[r, 0] + j * y[r, 1]))


@pytest.mark.parametrize("kwargs, match", [
    (dict(x=np.zeros((3, 2)), y=np.zeros((3, 3)), m=1), "2 columns"),
    (dict(x=np.zeros((3, 2)), y=np.zeros((4, 2)), m=1), "3 rows but y has 4"),
    (dict(x=np.zeros(3), y=np.zeros((3, 2)), m=1), "x must be a 2-D"),
    (dict(x=np.zeros((3, 0)), y=np.zeros((3, 2)), m=1), "0 condition dimensions"),
    (dict(x=np.zeros((3, 2)), y=np.zeros((3, 2)), m=0), "m=0"),
    (dict(x=np.zeros((3, 2)), y=np.zeros((3, 2)), m=1.5), "m=1.5"),
    (dict(x=np.full((3, 2), np.nan), y=np.zeros((3, 2)), m=1), "x contains NaN"),
    (dict(x=np.zeros((3, 2)), y=np.zeros((3, 2)), m=1, a=np.inf), "a=inf"),
    (dict(x=[["a", "b"]], y=np.zeros((1, 2)), m=1), "x must be numeric"),
])
@pytest.mark.parametrize("f", [f1, f2, f3])
def test_bad_inputs(f, kwargs, match):
    with pytest.raises(ValueError, match=match):
        f(**kwargs)


def test_f3_needs_m_at_most_n():
    with pytest.raises(ValueError, match="m <= n"):
        f3(np.zeros((2, 2)), np.zeros((2, 2)), m=3)
    f1(np.zeros((2, 2)), np.zeros((2, 2)), m=3)   # f1/f2 have no such limit
    f2(np.zeros((2, 2)), np.zeros((2, 2)), m=3)


def test_sample_shapes_ranges_and_seed():
    ctx, inp, out = sample("f2", 500, 3, 2, a=2, b=1, rng=7)
    assert ctx.shape == (500, 3) and inp.shape == (500, 2) and out.shape == (500, 2)
    assert ctx.min() >= 0 and ctx.max() < 1 and inp.min() >= 0 and inp.max() < 1
    np.testing.assert_array_equal(out, f2(ctx, inp, 2, 2, 1))
    again = sample("f2", 500, 3, 2, a=2, b=1, rng=np.random.default_rng(7))
    for u, v in zip((ctx, inp, out), again):
        np.testing.assert_array_equal(u, v)
    other = sample("f2", 500, 3, 2, a=2, b=1, rng=8)
    assert not np.array_equal(ctx, other[0])
    ctx3, inp3, out3 = sample(f3, 10, 2, 2, rng=0)
    np.testing.assert_array_equal(out3, f3(ctx3, inp3, 2))


@pytest.mark.parametrize("args, match", [
    (("f4", 10, 2, 1), "unknown function"),
    (("f3", 10, 2, 3), "m <= n"),
    (("f1", 0, 2, 1), "n=0"),
    (("f1", 10, 0, 1), "k=0"),
    (("f1", 10, 2, 0), "m=0"),
])
def test_sample_bad_arguments(args, match):
    with pytest.raises(ValueError, match=match):
        sample(*args, rng=0)

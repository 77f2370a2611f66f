"""Property-based tests across the arm side (issue 6): random bad and edge inputs thrown at the
tests-file reader, the arm model, the reaching loop and the MJCF loader. Each example must end in a
clear error (an exception of the documented kind whose message names the argument) or in a correct
result (finite Jacobians, a record with a known outcome), never in a crash of another kind or a
hang. Bounded (``max_examples`` per test, no deadline, derandomised). The learner's own
property-based tests are in ``tests/xcsf/test_hypothesis.py``."""
from __future__ import annotations

import functools
import json
import math

import numpy as np
import pytest
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st

from tests._strategies import SETTINGS, TEXT

# ------------------------------------------------------------------------------ the arm side
NUMBERS = st.one_of(st.floats(-200, 200), st.sampled_from([math.nan, math.inf, -60.0, 150.0, 150.0001,
                                                           -10.0, 0.0, 3.6, -3.6, 1e300]))
ENTRY = st.one_of(
    st.fixed_dictionaries({"start": st.lists(NUMBERS, min_size=2, max_size=4),
                           "goal": st.lists(NUMBERS, min_size=1, max_size=3)}),
    st.fixed_dictionaries({"start": st.lists(st.floats(-60, 150), min_size=3, max_size=3),
                           "goal": st.lists(st.floats(-4, 4), min_size=2, max_size=2)}),
    st.dictionaries(st.sampled_from(["start", "goal", "begin", "target"]), NUMBERS | TEXT(max_size=3),
                    max_size=3),
    st.none(), st.integers(), TEXT(max_size=5))


@st.composite
def valid_entry(draw):
    """A test as documented: a start inside the joint ranges, a goal the hand reaches (the hand
    position of another posture inside the ranges), not already at the start's hand."""
    from tasks import paper_arm
    start = draw(VALID_POSTURE)
    goal = paper_arm.forward_kinematics(np.array(draw(VALID_POSTURE)))
    assume(np.linalg.norm(paper_arm.forward_kinematics(np.array(start)) - goal) > 0.06)
    return {"start": start, "goal": [float(v) for v in goal]}


@settings(max_examples=150, **SETTINGS)
@given(content=st.one_of(st.lists(st.one_of(valid_entry(), valid_entry(), valid_entry(), ENTRY), min_size=1,
                                  max_size=4).map(json.dumps),
                         st.lists(ENTRY, max_size=4).map(json.dumps),
                         TEXT(max_size=40), st.dictionaries(TEXT(max_size=4), ENTRY).map(json.dumps)))
def test_tests_files_are_the_documented_json_or_refused(tmp_path_factory, content):
    from tasks import paper_arm
    from tasks.reaching import load_tests

    path = tmp_path_factory.mktemp("tests") / "t.json"
    path.write_text(content)
    try:
        tests = load_tests(path)
    except ValueError as exc:
        assert str(path) in str(exc)
        event("tests file: refused")
        return
    event("tests file: accepted")
    assert tests
    lo, hi = paper_arm.JOINT_RANGES_DEG.T
    for t in tests:
        assert np.all(t.start >= lo) and np.all(t.start <= hi)
        assert np.hypot(*t.goal) <= paper_arm.REACH + 1e-9


@functools.lru_cache(maxsize=None)
def _arm_model():
    from tasks.training import train_arm_model
    return train_arm_model(1500, seed=0, n_max=60)


def _hand(posture):
    from tasks import paper_arm
    return [float(v) for v in paper_arm.forward_kinematics(np.array(posture))]


VALID_POSTURE = st.tuples(st.floats(-60, 150), st.floats(0, 150), st.floats(-10, 150)).map(list)
POSTURE = st.one_of(VALID_POSTURE, VALID_POSTURE, st.lists(
    st.one_of(st.floats(-80, 170), st.sampled_from([math.nan, -math.inf, -60.0, 150.0, 0.0])), min_size=1, max_size=4))


@settings(max_examples=100, **SETTINGS)
@given(start=POSTURE, goal=st.one_of(VALID_POSTURE.map(_hand), VALID_POSTURE.map(_hand),
                                     st.tuples(st.floats(-3, 3), st.floats(-3, 3)).map(list),
                                     st.lists(st.one_of(st.floats(-5, 5), st.just(math.nan)), min_size=1, max_size=3)),
       method=st.sampled_from(["zero", "transpose", "pinv", "oracle"]))
def test_reaching_gives_a_clear_error_or_an_outcome(start, goal, method):
    from tasks import paper_arm
    from tasks.closed_loop import run_test
    from tasks.reaching import OUTCOMES, ReachTest

    try:
        test = ReachTest(start=start, goal=goal)
        rec = run_test(_arm_model(), test, method, max_steps=60)
    except ValueError as exc:
        msg = str(exc)
        s = np.asarray(start)
        bad_start = (s.shape != (3,) or not np.all(np.isfinite(s))
                     or np.any(s < paper_arm.JOINT_RANGES_DEG[:, 0]) or np.any(s > paper_arm.JOINT_RANGES_DEG[:, 1]))
        bad_goal = len(goal) != 2 or not np.all(np.isfinite(goal))
        assert bad_start or bad_goal, msg
        assert any(w in msg for w in ("start", "goal", "posture", "shoulder", "elbow", "wrist")), msg
        event("reach: refused")
        return
    event(f"reach: {rec['outcome']}")
    assert rec["outcome"] in OUTCOMES and 0 <= rec["steps"] <= 60
    postures = np.array(rec["postures"])
    assert np.all(postures >= paper_arm.JOINT_RANGES_DEG[:, 0] - 1e-6)
    assert np.all(postures <= paper_arm.JOINT_RANGES_DEG[:, 1] + 1e-6)


@settings(max_examples=100, **SETTINGS)
@given(posture=st.one_of(POSTURE, st.just("elbow"), st.just([[0.0, 10.0, 0.0]])))
def test_arm_model_gives_a_clear_error_or_finite_jacobians(posture):
    from tasks import paper_arm
    model = _arm_model()
    try:
        J, num, fit = model.jacobians(posture)
    except ValueError as exc:
        assert "posture_deg" in str(exc)
        event("jacobians: refused")
        return
    event("jacobians: accepted")
    p = np.asarray(posture, dtype=float).reshape(3)
    assert np.all(p >= paper_arm.JOINT_RANGES_DEG[:, 0] - 0.01) and np.all(p <= paper_arm.JOINT_RANGES_DEG[:, 1] + 0.01)
    assert J.shape[1:] == (2, 3) and J.shape[0] == num.shape[0] >= 1 and np.all(np.isfinite(J))


@settings(max_examples=25, **SETTINGS)
@given(xml=st.one_of(TEXT(max_size=60), st.sampled_from([
    "<mujoco/>", "<mujoco><worldbody/></mujoco>", "<mujoco><worldbody><body>",
    "<mujoco><worldbody><body name='a'><joint name='shoulder'/><geom size='.1'/></body></worldbody></mujoco>"])))
def test_malformed_mjcf_is_refused_by_name(tmp_path_factory, xml):
    from tasks.physics import load_physics
    path = tmp_path_factory.mktemp("mjcf") / "arm.xml"
    path.write_text(xml)
    with pytest.raises(ValueError, match="arm.xml"):
        load_physics(path)

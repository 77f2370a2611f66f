"""Both engines of the closed loop give the same records, every method of the testbed on every arm it
names: the paper's, the two shipped 3-D arms and the four of other projects. Each record field is
compared (the planners' planning seconds aside: a wall-clock time), and the tests are chosen so
that episodes end at different steps (reached, timed out, stalled) while others run on."""
from __future__ import annotations

import numpy as np
import pytest

from tasks import closed_loop, reaching
from tasks.arm_spec import ArmSpec
from tasks.arms import named_arm
from tasks.methods import METHODS
from tasks.physics import true_kinematics
from tasks.training import train_arm_model
from tests._feeds import FakeFeed

ARMS = ("planar", "arm_4dof", "arm_7dof", "dm_control:reacher", "dm_control:manipulator", "gymnasium:reacher",
        "gymnasium:pusher")
#: the arms whose direct inverse is a trained model; the others' a stand-in of the true kinematics
TRAINED_INVERSE = ("planar", "arm_4dof")
MAX_STEPS = 60

_CACHE: dict = {}


def _spec(arm):
    if arm == "planar":
        return None
    path, choices = named_arm(arm)
    return ArmSpec.from_mjcf(path, **choices)


class TrueInverse(FakeFeed):
    """A stand-in direct inverse model: the pseudo-inverse of the true Jacobian at the posture, as
    two classifiers of different weights, one slightly off."""

    def __init__(self, spec):
        self.kinematics = true_kinematics(spec)

    def maps(self, posture_deg):
        B = np.linalg.pinv(self.kinematics.jacobian(posture_deg))
        return np.stack([B, 1.1 * B]), np.array([2.0, 1.0]), np.array([0.7, 0.3])


def _arm(arm):
    """(spec, forward model, inverse model or stand-in, tests) of an arm, made once per module."""
    if arm not in _CACHE:
        spec = _spec(arm)
        forward = train_arm_model(2500, seed=0, n_max=400, arm=spec)
        inverse = (train_arm_model(2500, seed=0, n_max=400, arm=spec, inverse=True) if arm in TRAINED_INVERSE
                   else TrueInverse(spec))
        tests = reaching.suite_tests(0.3, spec)[:4] + reaching.suite_tests(0.1, spec)[-3:]
        goal = true_kinematics(spec).hand(tests[0].start) + 1e-4  # reached before the first step
        tests.append(reaching.ReachTest(tests[0].start, goal[:len(tests[0].goal)], index=99))
        _CACHE[arm] = (spec, forward, inverse, tests)
    return _CACHE[arm]


def _comparable(record):
    record = dict(record)
    if "controller" in record:
        record["controller"] = {k: v for k, v in record["controller"].items() if k != "planning_s"}
    return record


def _both_engines(model, method, tests, spec, **kw):
    _, sequential = closed_loop.run_suite(model, method, tests, arm=spec, engine="sequential", max_steps=MAX_STEPS,
                                          **kw)
    _, batched = closed_loop.run_suite(model, method, tests, arm=spec, engine="batched", max_steps=MAX_STEPS, **kw)
    return sequential, batched


def _applies(method, spec):
    """Whether ``method`` runs on the arm (the zero-joint method needs n = d or d + 1 joints)."""
    if method != "zero" or spec is None:
        return True
    return spec.n_joints - spec.hand_dims in (0, 1)


@pytest.mark.parametrize("method", list(METHODS))
@pytest.mark.parametrize("arm", ARMS)
def test_the_batched_engine_gives_the_sequential_records(arm, method):
    spec, forward, inverse, tests = _arm(arm)
    model = {"forward": forward, "inverse": inverse, None: None}[METHODS[method].model_kind]
    if not _applies(method, spec):
        for engine in ("sequential", "batched"):
            with pytest.raises(ValueError, match="zero-joint method needs"):
                closed_loop.run_suite(model, method, tests, arm=spec, engine=engine, max_steps=MAX_STEPS)
        return
    sequential, batched = _both_engines(model, method, tests, spec)
    assert [r["index"] for r in batched] == [t.index for t in tests]
    for a, b in zip(sequential, batched):
        assert _comparable(a) == _comparable(b), (arm, method, a["index"])
    assert batched[-1]["steps"] == 0 and batched[-1]["success"]
    assert len({r["steps"] for r in batched}) >= 2  # episodes end at different steps while others run on
    if method in ("plan", "plan-oracle"):
        assert all("plans" in r["controller"] for r in batched)


def test_the_planners_episodes_keep_their_own_state_side_by_side():
    """On the paper's arm at test border 0.1 the planner over a small model detours on some tests
    and not on others, re-planning a different number of times: each test's record (plans,
    re-plans, steps followed) is its own, as in a run of that test alone."""
    spec, forward, _, _ = _arm("planar")
    tests = reaching.suite_tests(0.1)[::6]
    sequential, batched = _both_engines(forward, "plan", tests, spec)
    assert [_comparable(r) for r in sequential] == [_comparable(r) for r in batched]
    detours = [r["controller"]["detour"] for r in batched]
    assert any(detours) and not all(detours)
    assert len({r["controller"]["plans"] for r in batched}) >= 3  # each episode counts its own plans
    assert all(r["controller"]["plans"] == 0 for r in batched if not r["controller"]["detour"])


def test_a_direct_inverse_that_sees_the_wanted_direction_in_both_engines():
    model = train_arm_model(2500, seed=1, n_max=400, inverse=True, inverse_context="posture+direction")
    tests = reaching.suite_tests(0.3)[::9]
    sequential, batched = _both_engines(model, "inverse-xcsf", tests, None)
    assert sequential == batched
    assert len({r["outcome"] for r in batched}) >= 1 and any(r["steps"] for r in batched)


def test_locked_joints_in_both_engines_for_the_methods_that_take_them():
    spec, forward, _, tests = _arm("arm_4dof")
    for method in ("pinv", "oracle", "transpose"):
        sequential, batched = _both_engines(forward if METHODS[method].needs_model else None, method, tests, spec,
                                            locked_joints=("wrist",))
        assert sequential == batched, method
        assert all(np.ptp(np.array(r["postures"])[:, 3]) == 0 for r in batched)


def test_auto_takes_the_batched_engine_for_every_method_on_a_kinematic_plant(monkeypatch):
    spec, forward, inverse, tests = _arm("planar")
    calls = []
    original = closed_loop._batched_records  # run_suite's batched engine (run_batched is its list form)
    monkeypatch.setattr(closed_loop, "_batched_records", lambda *a: calls.append(1) or original(*a))
    for name, method in METHODS.items():
        model = {"forward": forward, "inverse": inverse, None: None}[method.model_kind]
        closed_loop.run_suite(model, name, tests[:2], max_steps=5)
    assert len(calls) == len(METHODS)

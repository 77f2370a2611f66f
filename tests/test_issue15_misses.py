"""Tests for the four planted bugs that the suite missed in issue 15: GA subsumption by a less
general parent, the suite runner's default success radius, a checkpoint that drops a pending
training error off the report step, and the accuracy exponent ``nu`` ignored."""

import inspect

import numpy as np
import pytest

from tasks import closed_loop, reaching
from tasks.training import train_arm_model
from tests import _ckpt_child as child
from xcsf import XCSF, evolution
from xcsf.population import N_MACRO, N_MICRO, Population


def _experienced_model():
    x, y, c = child.fit_data()
    return XCSF(n_max=60, random_state=0, eps0=1.0).fit(x, y, context=c, n_iter=3000)


@pytest.mark.parametrize("factor, subsumed", [(0.5, True), (2.0, False)])
def test_only_a_more_general_parent_subsumes_its_offspring(factor, subsumed):
    model = _experienced_model()
    pop, prm = model.population_, model.params_
    n = int(pop.meta[N_MACRO])
    parent = int(np.argmax(pop.experience[:n]))
    assert pop.experience[parent] > prm.theta_sub and pop.error[parent] < prm.eps0
    child_row = n                                    # the first free row, where the GA writes
    for f in Population._fields:
        if f != "meta":
            getattr(pop, f)[child_row] = getattr(pop, f)[parent]
    pop.stretch[child_row] *= factor                 # 0.5: inside the parent; 2: more general
    pop.numerosity[child_row] = 1
    before = int(pop.numerosity[parent]), int(pop.meta[N_MICRO])
    evolution.insert_offspring(pop, prm, child_row, parent, parent)
    if subsumed:
        assert int(pop.numerosity[parent]) == before[0] + 1 and int(pop.meta[N_MACRO]) == n
    else:
        assert int(pop.numerosity[parent]) == before[0] and int(pop.meta[N_MACRO]) == n + 1
    assert int(pop.meta[N_MICRO]) == before[1] + 1


def test_every_recorded_success_ends_within_the_tasks_radius():
    assert reaching.SUCCESS_RADIUS == 0.05       # the paper's radius, documented in docs/API.md
    for fn in (closed_loop.run_suite, closed_loop.run_test):
        assert inspect.signature(fn).parameters["radius"].default is None, fn  # None: the arm's radius
    assert reaching.success_radius() == reaching.SUCCESS_RADIUS  # the paper's arm's is the paper's
    model = train_arm_model(6000, seed=0)
    for engine in ("batched", "sequential"):
        _, records = closed_loop.run_suite(model, "pinv", reaching.suite_tests(0.3)[:30], engine=engine)
        assert any(r["success"] for r in records)
        for r in records:
            assert r["success"] == (r["final_distance"] <= reaching.SUCCESS_RADIUS), r["index"]


class _Stop(Exception):
    pass


def test_a_resumed_fit_off_the_report_step_keeps_every_pending_error(tmp_path):
    x, y, c = child.fit_data()
    seen_ref, seen = [], []
    XCSF(n_max=40, random_state=1).fit(x, y, context=c, n_iter=1500, callback_every=300,
                                       callback=lambda m, it, e: seen_ref.append((it, e.copy())))
    ck = tmp_path / "ck.npz"

    def stop_at_600(m, it, e):
        if it == 600:
            raise _Stop   # the last checkpoint is at 400, with errors 301..400 pending
        seen.append((it, e.copy()))

    with pytest.raises(_Stop):
        XCSF(n_max=40, random_state=1).fit(x, y, context=c, n_iter=1500, callback_every=300,
                                           callback=stop_at_600, checkpoint=ck, checkpoint_every=200)
    XCSF(n_max=40, random_state=1).fit(x, y, context=c, n_iter=1500, callback_every=300,
                                       callback=lambda m, it, e: seen.append((it, e.copy())),
                                       checkpoint=ck, checkpoint_every=200, resume=True)
    assert [it for it, _ in seen] == [it for it, _ in seen_ref] == [300, 600, 900, 1200, 1500]
    for (_, a), (_, b) in zip(seen, seen_ref):
        np.testing.assert_array_equal(a, b)


def test_the_accuracy_exponent_nu_shapes_the_fitness():
    x, y, c = child.fit_data()
    fits = [XCSF(n_max=60, nu=nu, eps0=0.001, random_state=0).fit(x, y, context=c, n_iter=2000)
            for nu in (1.0, 5.0)]
    # same seed, same samples: only nu differs, so the fitness (and from it the GA) must differ
    a, b = (m.population_ for m in fits)
    n = min(int(a.meta[N_MACRO]), int(b.meta[N_MACRO]))
    assert not np.array_equal(a.fitness[:n], b.fitness[:n])
    # with nu, an inaccurate classifier's accuracy (eps0/eps)**nu is far below its share at nu=1:
    # the fitness spread across the population grows with nu
    spread = [np.ptp(np.log(m.population_.fitness[:m.n_macro_] + 1e-300)) for m in fits]
    assert spread[1] > spread[0]

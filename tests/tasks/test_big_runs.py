"""Large tests files and runs (issue 15, item 5): vectorised validation that names the first bad test,
duplicate keys refused, bounded lockstep blocks with the same records, records without
trajectories, a progress bar."""

import json

import numpy as np
import pytest

from tasks import reachability, reaching, tests_file
from tasks.closed_loop import TRAJECTORY_KEYS, run_suite
from tasks.training import train_arm_model


@pytest.fixture(scope="module")
def model():
    return train_arm_model(6000, seed=0)


def _write(tmp_path, entries, name="t.json"):
    p = tmp_path / name
    p.write_text(json.dumps(entries) if not isinstance(entries, str) else entries)
    return p


def test_the_batched_reachability_check_agrees_with_the_one_goal_method():
    rng = np.random.default_rng(3)
    goals = rng.uniform(-3.7, 3.7, size=(150, 2))
    one = np.array([reachability.closest_posture(g)[1] for g in goals])
    np.testing.assert_allclose(reaching.closest_distances(goals), one, rtol=0, atol=1e-12)
    fast = reaching.closest_distances(goals, stop_below=0.05)
    assert np.array_equal(fast > 0.05, one > 0.05)


def test_the_first_bad_test_is_named_whatever_check_it_fails(tmp_path, monkeypatch):
    good = [t.to_json() for t in reaching.random_tests(12, 0.3, np.random.default_rng(1))]
    far = [dict(good[i]) for i in range(12)]
    far[7] = {**far[7], "start": [400.0, 50.0, 50.0]}         # out of range at test 7
    far[5] = {**far[5], "goal": [3.5, 2.0]}                   # beyond reach at test 5
    monkeypatch.setattr(tests_file, "LOAD_BLOCK", 4)          # the checks span blocks
    with pytest.raises(ValueError, match=r"test 5: goal .* beyond the arm's reach"):
        reaching.load_tests(_write(tmp_path, far))
    far[3] = {**far[3], "start": [0, "x", 0]}                 # a structure error comes first
    with pytest.raises(ValueError, match=r"test 3: 'start' must be a list of 3 joint angles"):
        reaching.load_tests(_write(tmp_path, far))
    loaded = reaching.load_tests(_write(tmp_path, good))
    assert [t.index for t in loaded] == list(range(12))
    np.testing.assert_array_equal(loaded[4].goal, good[4]["goal"])


def test_a_duplicate_key_in_a_tests_file_is_refused(tmp_path):
    text = '[{"start": [0, 50, 50], "goal": [1.0, 1.0], "goal": [2.0, 0.5]}]'
    with pytest.raises(ValueError, match="duplicate key 'goal'"):
        reaching.load_tests(_write(tmp_path, text))


def test_blocks_and_no_trajectories_change_no_record(model, capsys):
    tests = reaching.random_tests(40, 0.2, np.random.default_rng(2))
    s1, full = run_suite(model, "pinv", tests)
    s2, blocked = run_suite(model, "pinv", tests, block=7, trajectories=False, progress=True)
    assert "40/40" in capsys.readouterr().err          # the progress bar, on stderr
    assert len(blocked) == 40
    for a, b in zip(full, blocked):
        assert not set(TRAJECTORY_KEYS) & set(b)
        assert {k: v for k, v in a.items() if k not in TRAJECTORY_KEYS} == b
    assert {k: v for k, v in s1.items() if k != "wall_time_s"} == {k: v for k, v in s2.items()
                                                                  if k != "wall_time_s"}


def test_goals_just_out_of_reach_are_refused_with_the_right_reason(tmp_path):
    start = [0.0, 50.0, 50.0]
    # the hand gets no closer than about 0.072 to this goal (a hole the joint limits leave):
    # refining must not stop before the success radius 0.05 is decided
    with pytest.raises(ValueError, match="test 0: goal .* unreachable within the joint ranges"):
        reaching.load_tests(_write(tmp_path, [{"start": start, "goal": [-0.3415, -1.3987]}]))
    with pytest.raises(ValueError, match="beyond the arm's reach 3.6"):          # 3.62 > 3.6
        reaching.load_tests(_write(tmp_path, [{"start": start, "goal": [3.62, 0.0]}]))


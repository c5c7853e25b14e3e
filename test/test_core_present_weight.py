"""`present_weight: gate` (beyond the paper): present teachers whose running w_n is below 0 stop shaping the
policy. In-process checks of the rule on a corridor, and seeded reduced runs of the merge experiments: (g)
drops the adversary present beside a perfect teacher, with the measured relation to naive; trials the gate
never touches are bit-identical to the gate off."""
from dataclasses import replace

import numpy as np
import pytest

from mtaps_ros.core.config import config_dir, load_config
from mtaps_ros.core.learner import Learner, LearnerParams
from mtaps_ros.core.policy import shaped_policy
from test_core_weights import measure_tool

GATE = LearnerParams(algorithm="dm_taps", learning_rate=0.5, gamma=0.9, present_weight="gate")
TRIALS, EPISODES, SEED = 12, 60, 3  # the configs' 100 episodes scaled to 60: (g)'s teachers leave at 30
CORRIDOR = 5  # states 0..4, action 1 moves on (into a goal from 4), action 0 bumps a wall; actions 2, 3 untried


def walk_corridor(learner, approvals):
    """One pass over the corridor's tried moves, each teacher giving approvals[teacher](action) on every one."""
    for state in range(CORRIDOR):
        for action in (0, 1):
            for teacher_id, approve in approvals.items():
                learner.feedback(teacher_id, [state] * learner.batch, [action] * learner.batch, approve(action))
            done = state == CORRIDOR - 1 and action == 1
            next_state = state + 1 if action == 1 else state
            learner.learn([state] * learner.batch, [action] * learner.batch,
                          [1.0 if done else -0.5] * learner.batch, [next_state] * learner.batch, [done] * learner.batch)


def good(action):
    return 1 if action == 1 else -1


def bad(action):
    return -good(action)


def test_a_teacher_with_a_negative_running_weight_stops_shaping_in_that_trial_only():
    learner = Learner(CORRIDOR + 1, 4, GATE, batch=2)
    learner.arrive("good", 0)
    learner.arrive("bad", 0)
    learner.begin_episode(0)
    assert learner.distrusted_teachers() == {}  # nothing tried yet: nothing judged, w_n = 0, both shape
    walk_corridor(learner, {"good": good, "bad": bad})
    learner.teachers["bad"].f[1] = learner.teachers["good"].f[1]  # in trial 1 "bad" agrees with "good"
    learner.begin_episode(1)
    distrusted = learner.distrusted_teachers()
    assert list(distrusted) == ["bad"] and distrusted["bad"].tolist() == [True, False]
    states = np.arange(CORRIDOR)
    pi = np.stack([learner.policy(np.full(2, state)) for state in states], axis=1)  # (trials, states, A)
    q, f_good, f_bad = learner.q_global, learner.teachers["good"].f, learner.teachers["bad"].f
    np.testing.assert_array_equal(pi[0], shaped_policy(q[0, states], [f_good[0, states]], GATE.tau, GATE.confidence))
    np.testing.assert_array_equal(pi[1], shaped_policy(q[1, states], [f_good[1, states], f_bad[1, states]],
                                                       GATE.tau, GATE.confidence))


def test_the_gate_is_recomputed_at_episode_starts_only_and_a_teacher_recovers():
    learner = Learner(CORRIDOR + 1, 4, GATE)
    learner.arrive("bad", 0)
    learner.begin_episode(0)
    walk_corridor(learner, {"bad": bad})
    learner.begin_episode(1)
    assert learner.distrusted_teachers()["bad"].tolist() == [True]
    # no present teacher trusted: the policy is shaped by F_g, as when no teacher is present
    learner.f_global[0, 0] = [-1.0, -1.0, -1.0, 1.0]
    assert learner.policy([0])[0].tolist() == [0.0, 0.0, 0.0, 1.0]
    for _ in range(3):
        walk_corridor(learner, {"bad": good})  # it mends its ways: its F turns positive on the best moves
    assert learner.policy([0])[0].tolist() == [0.0, 0.0, 0.0, 1.0]  # still F_g within the episode
    learner.begin_episode(2)
    assert learner.distrusted_teachers() == {}
    q, f = learner.q_global[:, 0], learner.teachers["bad"].f[:, 0]
    np.testing.assert_array_equal(learner.policy([0]), shaped_policy(q, [f], GATE.tau, GATE.confidence))

def test_the_gate_off_takes_the_ungated_path():
    learner = Learner(CORRIDOR + 1, 4, replace(GATE, present_weight="off"))
    learner.arrive("bad", 0)
    learner.begin_episode(0)
    walk_corridor(learner, {"bad": bad})
    learner.begin_episode(1)
    assert learner.distrusted_teachers()["bad"].tolist() == [True]  # it would be gated ...
    assert learner.feedback_gates() == [] and learner.feedback_tables() == [learner.teachers["bad"].f]  # ... is not


def run(panel, name, present_weight):
    """A reduced condition's result and its gate log (tools/measure.py's run_with_gate_log)."""
    config = load_config(config_dir() / "experiments" / f"{panel}.yaml")
    condition = config.conditions[name]
    config = replace(config, conditions={name: replace(condition, learner=replace(condition.learner,
                                                                                  present_weight=present_weight))})
    return measure_tool().run_with_gate_log(config, name, TRIALS, SEED, episodes=EPISODES)


def test_g_the_gate_drops_the_adversary_beside_a_perfect_teacher_and_beats_naive_and_dm_taps():
    gated, log = run("fig2g", "dm_taps_gate", "gate")
    others = {name: run("fig2g", name, "off")[0] for name in ("naive", "dm_taps")}
    leave = EPISODES // 2
    # from episode 5 on: the adversary out of every trial, the perfect teacher out of none
    for episode, distrusted in enumerate(log[5:leave], start=5):
        assert distrusted["adversary"].all() and not distrusted["perfect"].any(), (episode, distrusted)
    assert sum(distrusted["perfect"].sum() for distrusted in log[:5]) <= TRIALS // 4
    for name, other in others.items():
        for span in (slice(0, leave), slice(0, EPISODES)):  # while both are present, and over the whole run
            gate_sum, other_sum = gated.rewards[:, span].sum(axis=1), other.rewards[:, span].sum(axis=1)
            gap = gate_sum.mean() - other_sum.mean()
            standard_error = np.hypot(gate_sum.std(), other_sum.std()) / np.sqrt(TRIALS)
            assert gap > 3 * standard_error, (name, span, gap, standard_error)

@pytest.mark.parametrize("panel, name", [("fig2a", "dm_taps"), ("fig2d", "dm_taps")])
def test_trials_the_gate_never_touches_are_bit_identical_to_the_gate_off(panel, name):
    gated, log = run(panel, name, "gate")
    ungated, _ = run(panel, name, "off")
    touched = np.zeros(TRIALS, bool)
    for distrusted in log:
        for rows in distrusted.values():
            touched |= rows
    assert 0 < touched.sum() < TRIALS, touched  # both kinds of trial are there to compare
    for field in ("rewards", "q_diff", "steps"):
        np.testing.assert_array_equal(getattr(gated, field)[~touched], getattr(ungated, field)[~touched])

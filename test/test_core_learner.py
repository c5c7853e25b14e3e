"""The batched learner: Q-learning, Alg. 1-3, w_n, events, input validation, status fields, persistence."""
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mtaps_ros.core.config import config_dir, load_config
from mtaps_ros.core.experiment import run_condition
from mtaps_ros.core.learner import (Learner, LearnerParams, agreement_weight, experienced_values, experienced_weight,
                                    minmax_merge)

ROOT = Path(__file__).resolve().parent.parent
DM_TAPS = LearnerParams(algorithm="dm_taps", learning_rate=0.5, gamma=0.9)


def test_q_learning_step_matches_hand_computation():
    learner = Learner(3, 4, DM_TAPS)
    learner.q_global[0, 1] = [0.0, 2.0, -1.0, 0.5]
    learner.learn([0], [1], [-0.5], [1], [False])
    # Q(0,1) += .5 * (-.5 + .9 * 2 - 0)
    assert learner.q_global[0, 0, 1] == pytest.approx(0.5 * (-0.5 + 0.9 * 2.0))
    learner.learn([0], [1], [1.0], [1], [True])  # done: no bootstrap
    assert learner.q_global[0, 0, 1] == pytest.approx(0.65 + 0.5 * (1.0 - 0.65))


def test_minmax_merge_is_algorithm_2():
    q_global = np.array([-1.0, -3.0, 2.0, -2.0, 0.0])
    q_teacher = np.array([-2.0, -1.0, 1.0, 3.0, -4.0])
    # both negative -> min; otherwise max
    np.testing.assert_array_equal(minmax_merge(q_global, q_teacher), [-2.0, -3.0, 2.0, 3.0, 0.0])


def test_agreement_weight_against_hand_computation():
    q = np.array([[[1.0, 0.0, 0.0, -3.0]]])  # advantages 1.5, .5, .5, -2.5 -> signs + + + -
    f = np.array([[[2.0, 0.0, -1.0, -1.0]]])  # 2 * 1 + 0 - 1 * 1 + (-1) * (-1) = 2, over |F| = 4
    np.testing.assert_allclose(agreement_weight(f, q), [0.5])
    np.testing.assert_allclose(agreement_weight(np.zeros_like(f), q), [0.0])


def test_experienced_values_are_value_iteration_over_the_tried_transitions_alone():
    # states 0, 1, 2 (2 is a goal, never left); (0, 0) -> 1, (0, 1) -> 0 (a wall), (1, 0) -> 2 done; (1, 1) untried
    next_cells = np.array([[[1, 0], [2, -1], [-1, -1]]])
    rewards = np.array([[[-0.5, -0.5], [1.0, 0.0], [0.0, 0.0]]])
    bootstrap = np.array([[[0.9, 0.9], [0.0, 0.0], [0.0, 0.0]]])
    q = experienced_values(next_cells, rewards, bootstrap)
    # Q(1,0) = 1; Q(0,0) = -.5 + .9 * 1 = .4; Q(0,1) = -.5 + .9 * max(.4, Q(0,1)) = -.14; untried: -inf, not 0
    np.testing.assert_allclose(q[0, :2], [[0.4, -0.14], [1.0, -np.inf]])
    assert np.isneginf(q[0, 2]).all()


def test_experienced_weight_judges_only_states_with_known_unequal_values():
    q = np.array([[[0.4, -0.14, -np.inf], [1.0, -np.inf, -np.inf], [-2.0, -2.0, -np.inf]]])
    f = np.array([[[2.0, 1.0, 0.0], [5.0, 0.0, 0.0], [3.0, -3.0, 0.0]]])
    # state 0: +2 on the best (agrees), +1 on a worse one (disagrees); states 1 (one known action) and
    # 2 (equal values) are not judged
    np.testing.assert_allclose(experienced_weight(f, q), [(2 - 1) / 3])
    np.testing.assert_allclose(experienced_weight(np.zeros_like(f), q), [0.0])


def test_experienced_weight_keeps_a_good_teacher_that_the_advantage_formula_drops():
    # a 5-move corridor 0 -> 1 -> ... -> goal 5 (action 1), a wall bump at 0 (action 0); actions 2, 3 untried
    rewards = {(state, 1): (-0.5, state + 1, False) for state in range(4)}
    rewards.update({(4, 1): (1.0, 5, True), (0, 0): (-0.5, 0, False)})
    weights = {}
    for weight in ("experienced", "advantage"):
        learner = Learner(6, 4, replace(DM_TAPS, weight=weight))
        learner.arrive("good", 0, leave_episode=1)
        learner.begin_episode(0)
        for _ in range(6):
            for (state, action), (reward, next_state, done) in rewards.items():
                learner.feedback("good", [state], [action], [1 if action == 1 else -1])
                learner.learn([state], [action], [reward], [next_state], [done])
        learner.begin_episode(1)
        weights[weight] = learner.merged_weights[0][0]
    assert weights["experienced"] == 1.0
    assert weights["advantage"] <= 0  # the approved moves sank below the untried ones at Q = 0


def test_first_merge_copy_takes_the_first_teachers_tables_in_unweighted():
    learner = Learner(1, 4, replace(DM_TAPS, weight="advantage", first_merge="copy"))
    learner.arrive("a", 0, leave_episode=1)
    learner.arrive("b", 1, leave_episode=2)
    learner.begin_episode(0)
    learner.teachers["a"].q[0, 0] = [1.0, 0.0, 0.0, -3.0]
    learner.teachers["a"].f[0, 0] = [-2.0, 0.0, 0.0, 0.0]  # w = -1, copied in all the same
    learner.begin_episode(1)
    np.testing.assert_array_equal(learner.f_global[0, 0], [-2.0, 0.0, 0.0, 0.0])
    learner.teachers["b"].f[0, 0] = [-1.0, 0.0, 0.0, 0.0]  # the second teacher: weighted, w = -1, ignored
    learner.begin_episode(2)
    np.testing.assert_array_equal(learner.f_global[0, 0], [-2.0, 0.0, 0.0, 0.0])
    assert [w[0] for w in learner.merged_weights] == [-1.0, -1.0]


def test_departure_merges_with_algorithm_3_weighted_by_w():
    learner = Learner(1, 4, replace(DM_TAPS, update_f="weighted", weight="advantage"), batch=2)
    learner.f_global[:] = 1.0
    learner.arrive("a", 0)
    learner.begin_episode(0)
    slot = learner.teachers["a"]
    slot.q[:] = [[[1.0, 0.0, 0.0, -3.0]], [[1.0, 0.0, 0.0, -3.0]]]
    slot.f[0] = [[2.0, 0.0, -1.0, -1.0]]  # w = .5
    slot.f[1] = [[-2.0, 0.0, 0.0, 0.0]]  # w = -1: ignored
    learner.leave("a", 1)
    learner.begin_episode(1)
    np.testing.assert_allclose(learner.f_global[0, 0], [1 + 0.5 * 2, 1, 1 - 0.5, 1 - 0.5])
    np.testing.assert_allclose(learner.f_global[1, 0], [1, 1, 1, 1])
    assert learner.status(0)["merged_teacher_ids"] == ["a"]
    assert learner.status(0)["merged_weights"] == [0.5] and learner.status(1)["merged_weights"] == [-1.0]


def test_copied_q_merges_with_algorithm_2_on_departure():
    learner = Learner(1, 4, replace(DM_TAPS, q_init="copy", update_q="minmax"))
    learner.q_global[0, 0] = [-1.0, -3.0, 2.0, -2.0]
    learner.arrive("a", 0, leave_episode=1)
    learner.begin_episode(0)
    assert learner.acting_q() is not learner.q_global
    learner.teachers["a"].q[0, 0] = [-2.0, -1.0, 1.0, 3.0]
    learner.begin_episode(1)
    np.testing.assert_array_equal(learner.q_global[0, 0], [-2.0, -3.0, 2.0, 3.0])
    assert learner.present_teachers() == []


def test_events_wait_for_their_episode_and_bad_ones_are_counted():
    learner = Learner(2, 4, DM_TAPS)
    learner.arrive("a", 2)
    learner.begin_episode(0)
    assert learner.present_teachers() == []
    learner.begin_episode(2)
    assert learner.present_teachers() == ["a"]
    learner.arrive("a", 2)  # already present: applied at once (episode begun) and refused
    learner.leave("nobody", 2)
    learner.arrive("b", -1)
    assert learner.rejected["events"] == 3
    learner.lost("a", 1)  # an episode that has begun: at once
    assert learner.present_teachers() == [] and learner.merged_ids == ["a"]


def test_feedback_and_transitions_out_of_range_are_rejected_and_counted_never_raised():
    learner = Learner(3, 4, DM_TAPS)
    learner.arrive("a", 0)
    learner.begin_episode(0)
    assert not learner.feedback("ghost", [0], [0], [1]).any()
    assert not learner.feedback("a", [7], [0], [1]).any()
    assert not learner.feedback("a", [0], [9], [1]).any()
    assert not learner.feedback("a", [0], [0], [2]).any()
    assert learner.feedback("a", [0], [1], [-1]).all()
    assert learner.rejected["feedback"] == 4 and learner.teachers["a"].f[0, 0, 1] == -1
    assert not learner.learn([0], [0], [float("nan")], [1], [False]).any()
    assert not learner.learn([0], [0], [-0.5], [3], [False]).any()
    assert not learner.learn([-1], [0], [-0.5], [1], [False]).any()
    assert learner.rejected["transitions"] == 3 and not learner.q_global.any()


def test_policy_multiplies_the_feedback_of_every_present_teacher():
    learner = Learner(1, 4, replace(DM_TAPS, confidence=0.8, tau=1.0))
    for teacher_id in ("a", "b"):
        learner.arrive(teacher_id, 0)
    learner.begin_episode(0)
    learner.feedback("a", [0], [0], [1])
    learner.feedback("b", [0], [0], [1])
    learner.feedback("b", [0], [3], [-1])
    product = np.array([0.8 * 0.8, 0.5 * 0.5, 0.5 * 0.5, 0.5 * 0.2])
    np.testing.assert_allclose(learner.policy(np.array([0]))[0], product / product.sum())


def test_adversarial_teacher_ends_with_nonpositive_weight_and_is_disregarded():
    config = load_config(config_dir() / "experiments" / "smoke.yaml")
    teachers = {**config.teachers, "adversary": replace(config.teachers["perfect"], model="adversarial",
                                                        join_episode=0, leave_episode=30)}
    condition = replace(config.conditions["dm_taps"], teachers=("adversary",))
    config = replace(config, teachers=teachers, conditions={"dm_taps": condition}, episodes=40)
    statuses = {}

    class LastStatus:
        def __getattr__(self, name):
            return lambda *args: None

        def learner_status(self, trial, episode, status):
            statuses[trial] = status

    run_condition(config, "dm_taps", trial_ids=range(4), observer=LastStatus())
    for status in statuses.values():
        assert status["merged_teacher_ids"] == ["adversary"]
        assert status["merged_weights"][0] <= 0
        assert not any(status["global_f"])  # max(w, 0) * F_n added nothing


def test_status_has_exactly_the_learner_status_message_fields():
    text = (ROOT / "msg_schemas" / "msg" / "LearnerStatus.msg").read_text()
    fields = {m.group(2) for m in re.finditer(r"^\s*([\w/\[\]]+)\s+(\w+)\s*$", text, re.M)} - {"header"}
    learner = Learner(3, 4, DM_TAPS)
    learner.arrive("a", 0)
    learner.begin_episode(0)
    status = learner.status(0)
    assert set(status) == fields
    assert set(status["teachers"][0]) == {"teacher_id", "q", "f", "feedback_count"}
    assert len(status["global_q"]) == 12 and isinstance(status["global_q"], list)


def test_save_and_load_keep_the_global_tables(tmp_path):
    learner = Learner(3, 4, DM_TAPS)
    learner.q_global[0, 1, 2], learner.f_global[0, 2, 3] = -0.7, 4.0
    learner.save(tmp_path / "tables.npz")
    restored = Learner(3, 4, DM_TAPS)
    restored.load(tmp_path / "tables.npz")
    np.testing.assert_array_equal(restored.q_global, learner.q_global)
    np.testing.assert_array_equal(restored.f_global, learner.f_global)
    with pytest.raises(ValueError, match="shape"):
        Learner(5, 4, DM_TAPS).load(tmp_path / "tables.npz")
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(ValueError, match="junk.npz: not a learner tables file"):
        restored.load(tmp_path / "junk.npz")


class Recorder:
    """Every observer call, per trial, in order."""

    def __init__(self):
        self.calls = []

    def __getattr__(self, name):
        return lambda *args: self.calls.append((name, *args))


def steps_and_tables(calls):
    """The behaviour (actions, feedback, transitions) and the tables the learner acts with, per step/episode
    (the global tables differ by design while a teacher is present: DM-TAPS writes F_n, plain writes F_g)."""
    out = []
    for name, *args in calls:
        if name in ("action", "feedback", "transition"):
            out.append((name, *args))
        elif name == "learner_status":
            status = args[2]
            acting = status["teachers"][-1] if status["teachers"] else {"q": status["global_q"], "f": status["global_f"]}
            out.append((name, args[0], args[1], acting["q"], acting["f"]))
    return out


@pytest.mark.parametrize("q_init", ["shared", "copy"])
def test_dm_taps_with_identity_updates_and_global_init_is_plain_policy_shaping_step_for_step(q_init):
    config = load_config(config_dir() / "experiments" / "smoke.yaml")
    plain = replace(config.conditions["naive"].learner, algorithm="plain")
    reduced = replace(plain, algorithm="dm_taps", q_init=q_init, f_init="global", update_q="identity",
                      update_f="identity")
    teachers = config.conditions["naive"].teachers
    conditions = {"plain": replace(config.conditions["naive"], name="plain", learner=plain),
                  "reduced": replace(config.conditions["naive"], name="reduced", learner=reduced, teachers=teachers)}
    config = replace(config, conditions=conditions)
    records = {}
    for name in conditions:
        recorder = Recorder()
        result = run_condition(config, name, trial_ids=range(3), episodes=20, seed=11, observer=recorder)
        records[name] = (steps_and_tables(recorder.calls), result)
    (plain_steps, plain_result), (reduced_steps, reduced_result) = records["plain"], records["reduced"]
    assert len(plain_steps) > 500
    for plain_step, reduced_step in zip(plain_steps, reduced_steps):
        assert plain_step == reduced_step
    np.testing.assert_array_equal(plain_result.rewards, reduced_result.rewards)
    # and the real DM-TAPS differs: the reduction is not vacuous
    dm_taps = run_condition(config_with_dm_taps(config), "dm_taps", trial_ids=range(3), episodes=20, seed=11)
    assert not np.array_equal(dm_taps.q_diff, plain_result.q_diff)


def config_with_dm_taps(config):
    condition = config.conditions["plain"]
    return replace(config, conditions={"dm_taps": replace(condition, name="dm_taps",
                                                          learner=replace(condition.learner, algorithm="dm_taps"))})

"""Many present teachers: the stacked tables give bit for bit what a loop over teachers gives, and
feedback_step() of a step's messages equals one feedback() call per message."""
import numpy as np
import pytest

from mtaps_ros.core.learner import Learner, LearnerParams
from mtaps_ros.core.policy import boltzmann_weights, feedback_policy

S, A = 30, 4


def loop_policy(learner, cells):
    """pi_R times each present teacher's pi_F, one teacher at a time: the reference."""
    p = learner.params
    product = boltzmann_weights(learner.acting_q().reshape(-1, A).take(cells, axis=0), p.tau)
    for table in learner.feedback_tables():
        product = product * feedback_policy(table.reshape(-1, A).take(cells, axis=0), p.confidence)
    total = product.sum(axis=-1, keepdims=True)
    product = np.where(total > 0, product, boltzmann_weights(learner.acting_q().reshape(-1, A).take(cells, axis=0),
                                                             p.tau))
    return product / product.sum(axis=-1, keepdims=True)


def schedule(learner):
    """Nine teachers coming and going, up to seven present at once."""
    for n, (join, leave) in enumerate([(0, 6), (0, -1), (1, 4), (1, 9), (2, 8), (2, -1), (3, 5), (5, -1), (7, 9)]):
        learner.arrive(f"t{n}", join, leave)


@pytest.mark.parametrize("params", [
    LearnerParams(confidence=0.8, q_init="copy", f_init="global", update_q="minmax"),
    LearnerParams(confidence=1.0),
    LearnerParams(algorithm="plain", confidence=0.7),
], ids=["copy-C.8", "shared-C1", "plain"])
def test_stacked_tables_equal_a_loop_over_teachers_and_feedback_step_equals_feedback_calls(params):
    batch = 3
    one_by_one, stepped = Learner(S, A, params, batch), Learner(S, A, params, batch)
    for learner in (one_by_one, stepped):
        schedule(learner)
    rng = np.random.default_rng(4)
    ids = [f"t{n}" for n in range(9)] + ["nobody"]
    most_present = 0
    for episode in range(10):
        for learner in (one_by_one, stepped):
            learner.begin_episode(episode)
        most_present = max(most_present, len(stepped.present_teachers()))
        for _ in range(25):
            states = rng.integers(0, S, batch)
            cells = np.arange(batch) * S + states
            for learner in (one_by_one, stepped):
                assert np.array_equal(learner.policy_at(cells), loop_policy(learner, cells))
            actions = stepped.act(states, rng.random((batch, 2)))
            values = rng.choice([-1.0, 0.0, 1.0, 2.0, 0.5], (len(ids), batch), p=[.4, .2, .3, .05, .05])
            mask = rng.random(batch) < 0.9
            accepted = [one_by_one.feedback(t, states, actions, v, mask) for t, v in zip(ids, values)]
            assert np.array_equal(stepped.feedback_step(ids, states, actions, values, mask), accepted)
            next_states, rewards = rng.integers(0, S, batch), rng.choice([-0.5, 1.0], batch)
            for learner in (one_by_one, stepped):
                learner.learn(states, actions, rewards, next_states, next_states < 3)
        assert one_by_one.status(1) == stepped.status(1)
    assert most_present == 7
    assert one_by_one.rejected == stepped.rejected and stepped.rejected["feedback"] > 0
    for a, b in [(one_by_one.q_global, stepped.q_global), (one_by_one.f_global, stepped.f_global)]:
        assert np.array_equal(a, b)


def test_every_present_teachers_table_is_a_row_of_one_stack_and_updates_reach_the_policy():
    learner = Learner(S, A, LearnerParams(q_init="copy"))
    for n in range(4):
        learner.arrive(f"t{n}", 0)
    learner.begin_episode(0)
    slots = list(learner.teachers.values())
    assert len({id(slot.f.base) for slot in slots}) == 1 and len({id(slot.q.base) for slot in slots}) == 1
    learner.apply_feedback("t2", [5], [3], [-1.0])        # the runner's path, through the slot's view
    assert learner.feedback_tables()[2][0, 5, 3] == -1.0
    assert learner.policy([5])[0, 3] == 0.0                # C = 1: a punished action is never taken
    learner.leave("t0", 0)
    assert learner.present_teachers() == ["t1", "t2", "t3"]
    assert learner.teachers["t2"].f[0, 5, 3] == -1.0 and learner.teachers["t2"].feedback_count[0] == 1

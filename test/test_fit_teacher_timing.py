"""fit-teacher on a person's presses: undone presses are left out, and Feedback.moves_late tells timing
slips (the sign is right for the move on screen at the press) from inaccuracy (right for neither). The bag
is written with our BagWriter from known presses, so the counts are known exactly."""
import numpy as np

from mtaps_ros import topics
from mtaps_ros.bag.fit_teacher import fit_session
from mtaps_ros.bag.score import optimal_actions
from mtaps_ros.bag.session import load_session
from mtaps_ros.bag.writer import BagWriter
from mtaps_ros.core.config import resolve_map
from mtaps_ros.core.gridworld import load_map, true_q


def test_undone_presses_are_left_out_and_late_slips_are_told_from_inaccuracy(tmp_path):
    grid = load_map(resolve_map("env_b"))
    q = true_q(grid, 0.9)
    good = optimal_actions(q)
    rng = np.random.default_rng(3)
    free = [s for s in range(grid.num_states) if not grid.terminal[s]]
    moves = [(int(rng.choice(free)), int(rng.integers(4))) for _ in range(300)]
    presses, slips, wrong = [], 0, 0
    for i, ((state, action), (next_state, next_action)) in enumerate(zip(moves, moves[1:])):
        right = bool(good[state, action])
        if i % 20 == 0 and right != bool(good[next_state, next_action]):
            presses.append((i, not right, 1, False))      # the sign of the next move: a timing slip
            slips += 1
        elif i % 20 == 10 and right == bool(good[next_state, next_action]):
            presses.append((i, not right, 1, False))      # wrong for both: inaccuracy
            wrong += 1
        else:
            presses.append((i, right, 0, False))
        if i % 50 == 5:
            presses += [(i, not right, 0, False), (i, not right, 0, True)]     # a wrong press, undone
    with BagWriter(tmp_path / "bag") as bag:
        for topic in (topics.ENV_INFO, topics.TEACHER_EVENTS, topics.TRANSITION, topics.FEEDBACK):
            bag.add_topic(topic.name, topic.type_name)
        time_ns = 10 ** 9
        bag.write_message(topics.ENV_INFO.name, {
            "map_name": grid.name, "map_text": grid.text, "rows": grid.rows, "cols": grid.cols, "num_actions": 4,
            "start_state": grid.start, "max_moves": 40, "gamma": 0.9, "true_q": q.ravel().tolist()}, time_ns)
        bag.write_message(topics.TEACHER_EVENTS.name, {"teacher_id": "alice", "kind": 0, "episode": 0,
                                                       "description": "human"}, time_ns + 1)
        for i, (state, action) in enumerate(moves):
            bag.write_message(topics.TRANSITION.name, {"episode": 0, "step": i, "state": state, "action": action,
                                                       "reward": -0.5, "next_state": state}, time_ns + 10 * i + 2)
        for n, (i, positive, late, retraction) in enumerate(presses):
            value = (1 if positive else -1) * (-1 if retraction else 1)
            state, action = moves[i]
            bag.write_message(topics.FEEDBACK.name, {
                "teacher_id": "alice", "episode": 0, "step": i, "state": state, "action": action,
                "value": value, "moves_late": late, "retraction": retraction}, time_ns + 10 * len(moves) + n)
    params, report = fit_session(load_session(tmp_path / "bag"), "alice")
    assert params.model == "perfect" and slips >= 3 and wrong >= 3
    assert report["undone"] == 6 and report["judged"] == len(moves) - 1
    assert report["timing"] == {"credited_late": slips + wrong, "disagreeing": slips + wrong,
                                "timing_slips": slips, "inaccurate": wrong}

"""Maps: parsing, every error, the transition tables, value iteration on a tiny map, the shipped maps."""
import numpy as np
import pytest

from mtaps_ros.core.config import config_dir
from mtaps_ros.core.gridworld import (BatchedGrid, MapError, env_step, load_map, map_contradiction, parse_map,
                                     q_difference, true_q)


@pytest.mark.parametrize("grid, message", [
    ("S.X\n..G", "unknown character 'X' at row 0, column 2"),
    ("...\n..G", "exactly one start 'S', found 0"),
    ("S.S\n..G", "exactly one start 'S', found 2"),
    ("S..\n...", "no goal"),
    ("S.H\n.HG\nH..", "no goal can be reached"),
    ("S..\n..G.\n...", "ragged grid: row 1 has 4 cells, row 0 has 3"),
    ("\n\n", "the grid is empty"),
])
def test_bad_maps_are_refused_naming_the_file_and_the_problem(tmp_path, grid, message):
    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\ngrid: |\n" + "".join(f"  {line}\n" for line in grid.split("\n")))
    if not grid.strip():
        path.write_text("name: bad\ngrid: ''\n")
    with pytest.raises(MapError) as error:
        load_map(path)
    assert str(path) in str(error.value) and message in str(error.value)


@pytest.mark.parametrize("text, message", [
    ("just: [a, list", "not valid YAML"), ("name: x\n", "needs a 'grid' key"), ("grid: [1, 2]", "block of text rows")])
def test_map_files_that_are_not_maps_are_refused(tmp_path, text, message):
    path = tmp_path / "odd.yaml"
    path.write_text(text)
    with pytest.raises(MapError, match=message):
        load_map(path)


def test_missing_map_file_is_refused_naming_it(tmp_path):
    with pytest.raises(MapError, match="nowhere.yaml: cannot read"):
        load_map(tmp_path / "nowhere.yaml")


def test_transition_tables_follow_the_design():
    grid = parse_map("S.G\n.H.")
    up, right, down, left = range(4)
    assert grid.next_state[0, up] == 0 and grid.next_state[0, left] == 0  # off the grid: stay
    assert grid.next_state[0, right] == 1 and grid.next_state[1, down] == 4
    assert grid.reward[1, right] == 1.0 and grid.reward[1, down] == -1.0 and grid.reward[0, down] == -0.5
    np.testing.assert_array_equal(grid.terminal, [False, False, True, False, True, False])
    assert grid.next_state[2, left] == 2 and grid.reward[2, left] == 0.0  # terminal: absorbing, no reward


def test_move_cost_on_terminal_charges_the_move_into_a_goal_or_hole_too():
    grid = parse_map("S.G\n.H.", move_cost_on_terminal=True)
    up, right, down, left = range(4)
    assert grid.reward[1, right] == 0.5 and grid.reward[1, down] == -1.5 and grid.reward[0, down] == -0.5
    assert grid.with_goals([2]).reward[1, right] == 0.5  # a biased teacher's map keeps the option
    assert true_q(grid, 0.9)[1, right] == 0.5


def test_value_iteration_on_a_tiny_map_matches_hand_computation():
    grid = parse_map("S.G")
    q = true_q(grid, 0.9)
    # V(1) = 1 (right into the goal); Q(0, right) = -.5 + .9 * 1 = .4 = V(0); staying costs -.5 + .9 * V(s)
    expected = np.array([
        [-0.5 + 0.9 * 0.4, 0.4, -0.5 + 0.9 * 0.4, -0.5 + 0.9 * 0.4],
        [-0.5 + 0.9 * 1.0, 1.0, -0.5 + 0.9 * 1.0, -0.5 + 0.9 * 0.4],
        [0.0, 0.0, 0.0, 0.0]])
    np.testing.assert_allclose(q, expected, atol=1e-10)


def test_q_difference_is_the_mse_over_non_terminal_states_single_and_batched():
    grid = parse_map("S.G")
    reference = np.zeros((3, 4))
    q = np.zeros((3, 4))
    q[0, 0], q[1, 3], q[2, 1] = 2.0, -1.0, 100.0  # the terminal state's error is left out
    assert q_difference(q, reference, grid) == pytest.approx((4.0 + 1.0) / 8)
    batched = q_difference(np.stack([q, reference]), reference, grid)
    np.testing.assert_allclose(batched, [(4.0 + 1.0) / 8, 0.0])


def greedy_path(grid, q, limit=50):
    state, path = grid.start, [grid.start]
    while not grid.terminal[state] and len(path) < limit:
        state = int(grid.next_state[state, int(np.argmax(q[state]))])
        path.append(state)
    return path


def optimal_paths(grid, q, goals, state=None):
    """How many shortest optimal paths lead from the start into `goals`."""
    state = grid.start if state is None else state
    if state in goals:
        return 1
    if grid.terminal[state]:
        return 0
    best = np.flatnonzero(q[state] >= q[state].max() - 1e-9)
    return sum(optimal_paths(grid, q, goals, int(grid.next_state[state, a])) for a in best)


@pytest.mark.parametrize("name, moves, min_paths", [("env_a", 4, 1), ("env_b", 6, 3)])
def test_shipped_maps_have_equally_short_optimal_paths_to_each_side(name, moves, min_paths):
    grid = load_map(config_dir() / "maps" / f"{name}.yaml")
    q = true_q(grid, 0.9)
    for side in ("left", "right"):
        side_goals = grid.goals_on_side(side)
        side_q = true_q(grid.with_goals(side_goals), 0.9)
        path = greedy_path(grid, side_q)
        assert path[-1] in side_goals and len(path) - 1 == moves
        assert optimal_paths(grid, q, set(side_goals)) >= min_paths
    assert greedy_path(grid, q)[-1] in grid.goals
    # from the start, optimal play reaches a goal on either side, never a hole
    assert q[grid.start].max() == pytest.approx(true_q(grid.with_goals(grid.goals_on_side("left")), 0.9)[grid.start].max())


@pytest.mark.parametrize("name, left_moves, right_moves", [("env_c", 7, 9), ("env_d", 6, 6)])
def test_our_maps_path_lengths_per_side_and_optimal_play_never_prefers_a_hole(name, left_moves, right_moves):
    grid = load_map(config_dir() / "maps" / f"{name}.yaml")
    for side, moves in (("left", left_moves), ("right", right_moves)):
        side_goals = grid.goals_on_side(side)
        path = greedy_path(grid, true_q(grid.with_goals(side_goals), 0.9))
        assert path[-1] in side_goals and len(path) - 1 == moves
    q = true_q(grid, 0.9)
    holes = set(grid.states_of("H"))
    for state in np.flatnonzero(~grid.terminal):
        best = np.flatnonzero(q[state] >= q[state].max() - 1e-9)
        assert not holes & {int(grid.next_state[state, a]) for a in best}, divmod(int(state), grid.cols)


def test_env_d_is_a_detour_the_straight_way_to_either_goal_ends_in_a_hole():
    grid = load_map(config_dir() / "maps" / "env_d.yaml")
    right, left = 1, 3
    for action, moves in ((left, 3), (right, 3)):
        state = grid.start
        for _ in range(moves):
            state = int(grid.next_state[state, action])
        assert state in grid.states_of("H")


def test_map_contradiction_names_the_first_field_the_map_contradicts():
    grid = load_map(config_dir() / "maps" / "env_a.yaml")
    env, state, action = BatchedGrid(grid), grid.start, 1
    moved = env_step(env, np.array([state]), np.array([action]), 0, 40)
    reported = dict(next_state=int(moved.next_cells[0]), reward=float(moved.rewards[0]), done=bool(moved.done[0]),
                    truncated=bool(moved.truncated[0]))
    assert map_contradiction(env, 0, 40, state, action, **reported) is None
    assert map_contradiction(env, 39, 40, state, action, **reported) == ("truncated", False, True)
    assert map_contradiction(env, 0, 40, state, action, **dict(reported, reward=float("nan")))[0] == "reward"
    assert map_contradiction(env, 0, 40, state, action, **dict(reported, next_state=10**6))[:2] == ("next_state", 10**6)
    assert map_contradiction(env, 0, 40, 2**32 - 1, action, **reported)[:2] == ("state", 2**32 - 1)
    assert map_contradiction(env, 0, 40, state, 255, **reported)[:2] == ("action", 255)

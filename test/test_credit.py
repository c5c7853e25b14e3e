"""The credit rule for people (mtaps_ros/credit.py), in process: a press goes to the move drawn a human
reaction delay before it, never to one not drawn yet."""
import pytest

from mtaps_ros.credit import CreditWindow, credited_index

WINDOW = CreditWindow(0.2, 1.5)


def paced(period, count):
    return [i * period for i in range(count)]


@pytest.mark.parametrize("delay", [0.3, 0.5, 0.7, 0.9, 1.1, 1.3, 1.5])
def test_at_half_a_hertz_every_reaction_delay_of_the_window_finds_the_move(delay):
    drawn = paced(2.0, 10)
    assert credited_index(drawn, drawn[4] + delay, WINDOW) == 4


@pytest.mark.parametrize("delay", [0.6, 0.8, 1.1])
def test_at_one_hertz_a_press_after_the_next_move_appeared_still_finds_the_judged_one(delay):
    drawn = paced(1.0, 10)
    assert credited_index(drawn, drawn[4] + delay, WINDOW) == 4


def test_of_several_candidates_the_delay_nearest_the_middle_of_the_window_wins():
    drawn = paced(0.5, 10)                     # 2 Hz: moves 3 (1.0 s ago), 4 (0.5 s) and 5 (0.0 s) drawn
    assert credited_index(drawn, drawn[3] + 1.0, WINDOW) == 3
    assert credited_index(drawn, drawn[3] + 1.25, WINDOW) == 4      # 1.25 and 0.75 s ago: 0.75 is nearer 0.85


def test_a_move_already_judged_is_passed_over_for_another_candidate_but_not_for_none():
    drawn = [0.0, 0.6]                         # move 0 judged at 0.3 s, so it was replaced at the next tick
    assert credited_index(drawn, 1.1, WINDOW) == 0                  # 1.1 s and 0.5 s ago: 1.1 is nearer 0.85
    assert credited_index(drawn, 1.1, WINDOW, judged={0}) == 1      # judged already: the move on screen
    assert credited_index([0.0, 5.0], 1.0, WINDOW, judged={0}) == 0  # the only candidate stays credited


def test_a_move_never_drawn_or_drawn_after_the_press_is_never_credited():
    assert credited_index([], 5.0, WINDOW) is None
    assert credited_index([10.0], 5.0, WINDOW) is None
    assert credited_index([1.0, 10.0], 5.0, WINDOW) == 0


def test_a_long_shown_move_and_a_press_too_soon_after_a_new_one_fall_back_to_the_screen_over_the_window():
    drawn = [0.0, 4.0]                          # a slow pace: each move shown 4 s
    assert credited_index(drawn, 3.0, WINDOW) == 0       # no onset in the window: the move on screen then
    assert credited_index(drawn, 4.1, WINDOW) == 0       # 0.1 s after move 1 appeared: still judging move 0
    assert credited_index([0.0], 0.05, WINDOW) == 0      # nothing overlaps: the move on screen


def test_a_window_must_have_earliest_before_latest():
    with pytest.raises(ValueError):
        CreditWindow(1.0, 0.5)

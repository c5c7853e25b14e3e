"""Policy Shaping formulas against hand-computed values, and their properties for any delta and C."""
import numpy as np
import pytest

from mtaps_ros.core.policy import boltzmann, choose_action, feedback_policy, shaped_policy


@pytest.mark.parametrize("delta, confidence, expected", [
    (2, 0.8, 0.64 / (0.64 + 0.04)),
    (-1, 0.8, 0.2 / (0.2 + 0.8)),
    (3, 0.6, 0.216 / (0.216 + 0.064)),
    (0, 0.7, 0.5),
    (5, 0.5, 0.5),
])
def test_feedback_policy_matches_hand_computed_ratio(delta, confidence, expected):
    assert feedback_policy(delta, confidence) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("confidence, delta, expected", [
    (1.0, 3, 1.0), (1.0, -2, 0.0), (1.0, 0, 0.5), (0.0, 3, 0.0), (0.0, -2, 1.0), (0.0, 0, 0.5)])
def test_feedback_policy_is_exact_at_full_and_zero_confidence(confidence, delta, expected):
    assert feedback_policy(delta, confidence) == expected


def test_feedback_policy_never_overflows_or_gives_nan():
    deltas = np.array([-1e6, -800, -1, 0, 1, 800, 1e6])
    for confidence in np.concatenate([[0.0, 1.0, 1e-12, 1 - 1e-12], np.linspace(0.01, 0.99, 15)]):
        values = feedback_policy(deltas, confidence)
        assert np.all(np.isfinite(values)) and np.all((0 <= values) & (values <= 1))
        # monotone in delta: more positive feedback never lowers pi_F when C > 0.5
        if confidence > 0.5:
            assert np.all(np.diff(values) >= 0)


def test_boltzmann_is_the_softmax_over_tau():
    q = np.array([0.0, -1.0, -2.0, 1.0])
    expected = np.exp(q / 0.5) / np.exp(q / 0.5).sum()
    np.testing.assert_allclose(boltzmann(q, 0.5), expected, rtol=1e-12)
    assert np.all(np.isfinite(boltzmann(np.array([1e6, -1e6, 0.0, 3.0]), 1e-6)))


def test_shaped_policy_is_the_normalised_product_of_teachers():
    q = np.zeros(4)
    c = 0.8
    f_a, f_b = np.array([1.0, 0, 0, -1]), np.array([1.0, 1, 0, 0])
    # pi_R uniform; pi_F(1) = .8, pi_F(0) = .5, pi_F(-1) = .2
    product = np.array([0.8 * 0.8, 0.5 * 0.8, 0.5 * 0.5, 0.2 * 0.5]) * 0.25
    np.testing.assert_allclose(shaped_policy(q, [f_a, f_b], 1.0, c), product / product.sum(), rtol=1e-12)


def test_shaped_policy_falls_back_to_pi_r_when_every_action_was_punished():
    q = np.array([0.0, 1.0, 0.0, 0.0])
    pi = shaped_policy(q, [np.array([-1.0, -2, -1, -3])], 1.0, 1.0)
    np.testing.assert_allclose(pi, boltzmann(q, 1.0))


def test_shaped_policy_sums_to_one_for_random_inputs():
    rng = np.random.default_rng(7)
    for confidence in (0.0, 0.3, 0.5, 0.9, 1.0):
        q = rng.normal(0, 5, (200, 4))
        deltas = [rng.integers(-50, 50, (200, 4)) for _ in range(3)]
        pi = shaped_policy(q, deltas, 0.1, confidence)
        assert not np.any(np.isnan(pi))
        np.testing.assert_allclose(pi.sum(axis=1), 1.0)


def test_choose_action_explores_below_theta_and_follows_cumulative_pi_otherwise():
    pi = np.array([[0.1, 0.2, 0.3, 0.4]] * 5)
    u_explore = np.array([0.5, 0.5, 0.5, 0.5, 0.05])
    u_pick = np.array([0.05, 0.1, 0.35, 0.99, 0.6])
    # 0.1 -> cumulative [.1, .3, .6, 1.]: first exceeding 0.1 is action 1; exploring with u_pick .6 -> int(2.4) = 2
    np.testing.assert_array_equal(choose_action(pi, 0.1, u_explore, u_pick), [0, 1, 2, 3, 2])
    assert choose_action(np.array([0.25] * 4), 1.0, 0.0, 0.999999999) == 3


def test_choose_action_frequencies_are_theta_mixed_with_pi():
    rng = np.random.default_rng(1)
    n, theta = 200_000, 0.2
    pi = np.array([0.1, 0.6, 0.0, 0.3])
    actions = choose_action(np.broadcast_to(pi, (n, 4)), theta, rng.random(n), rng.random(n))
    expected = (1 - theta) * pi + theta / 4
    measured = np.bincount(actions, minlength=4) / n
    np.testing.assert_allclose(measured, expected, atol=4 * np.sqrt(0.25 / n))

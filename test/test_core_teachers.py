"""Section 4 teacher models: rates match L and A within sampling error, presets judge as they should."""
import numpy as np
import pytest

from mtaps_ros.core.config import ConfigError, config_dir
from mtaps_ros.core.gridworld import load_map, true_q
from mtaps_ros.core.rng import episode_uniforms
from mtaps_ros.core.config import teacher_from_description
from mtaps_ros.core.teachers import TeacherModel, TeacherParams, good_probability

GAMMA = 0.9
ENV_A = load_map(config_dir() / "maps" / "env_a.yaml")
ENV_B = load_map(config_dir() / "maps" / "env_b.yaml")
UP, RIGHT, DOWN, LEFT = range(4)


def sample(model, n, seed=3, episode=0):
    """n random non-terminal (state, action) pairs and the teacher's answers to them."""
    rng = np.random.default_rng(seed)
    live = np.flatnonzero(~model.grid.terminal)
    states = rng.choice(live, n)
    actions = rng.integers(0, 4, n)
    values = model.respond(states, actions, episode, episode_uniforms(seed, 0, "teacher", episode, (n, 2)))
    return states, actions, values


def within_sampling_error(measured, expected, n, sigmas=4.0):
    return abs(measured - expected) <= sigmas * np.sqrt(expected * (1 - expected) / n) + 1e-12


@pytest.mark.parametrize("likelihood, accuracy", [(0.9, 1.0), (0.7, 0.8), (0.3, 0.6)])
def test_perfect_oracle_feedback_rate_and_accuracy_match_l_and_a(likelihood, accuracy):
    model = TeacherModel(TeacherParams(model="perfect", likelihood=likelihood, accuracy=accuracy), ENV_B, GAMMA)
    n = 20_000
    states, actions, values = sample(model, n)
    q = true_q(ENV_B, GAMMA)
    optimal = q[states, actions] >= q[states].max(axis=1) - 1e-9
    given = values != 0
    correct = np.where(optimal, values == 1, values == -1)[given]
    assert within_sampling_error(given.mean(), likelihood, n)
    assert within_sampling_error(correct.mean(), accuracy, given.sum())


def test_diminishing_returns_decay_the_feedback_rate_with_the_episode():
    model = TeacherModel(TeacherParams(likelihood=0.8, decay=0.9), ENV_A, GAMMA)
    n = 20_000
    for episode in (0, 10):
        _, _, values = sample(model, n, episode=episode)
        assert within_sampling_error((values != 0).mean(), 0.8 * 0.9 ** episode, n)


def test_biased_teachers_prefer_their_side_at_the_start():
    start = ENV_A.start
    for prefer, good, bad in (("right", RIGHT, LEFT), ("left", LEFT, RIGHT)):
        model = TeacherModel(TeacherParams(model="biased", prefer=prefer, likelihood=1.0), ENV_A, GAMMA)
        assert model.good[start, good] == 1.0 and model.good[start, bad] == 0.0
    perfect = TeacherModel(TeacherParams(model="perfect"), ENV_A, GAMMA)
    assert perfect.good[start, LEFT] == perfect.good[start, RIGHT] == 1.0


def test_biased_rows_limit_the_bias_and_elsewhere_act_as_the_perfect_oracle():
    biased = TeacherModel(TeacherParams(model="biased", prefer="right", rows=(0, 1)), ENV_B, GAMMA)
    perfect = TeacherModel(TeacherParams(model="perfect"), ENV_B, GAMMA)
    rows = np.arange(ENV_B.num_states) // ENV_B.cols
    np.testing.assert_array_equal(biased.good[rows >= 2], perfect.good[rows >= 2])
    assert biased.good[ENV_B.start, LEFT] == 0.0 and perfect.good[ENV_B.start, LEFT] == 1.0


def test_random_and_adversarial_presets():
    random_teacher = TeacherModel(TeacherParams(model="random", likelihood=1.0), ENV_A, GAMMA)
    n = 20_000
    _, _, values = sample(random_teacher, n)
    assert within_sampling_error((values == 1).mean(), 0.5, n)
    perfect = TeacherModel(TeacherParams(model="perfect"), ENV_A, GAMMA)
    adversary = TeacherModel(TeacherParams(model="adversarial"), ENV_A, GAMMA)
    np.testing.assert_array_equal(adversary.good, 1.0 - perfect.good)


def test_soft_threshold_is_a_sigmoid_of_the_excess_over_t():
    ae = np.array([[0.0, -0.1, -0.3, 0.0]])
    np.testing.assert_allclose(good_probability(ae, "soft", 0.1, 0.1),
                               1 / (1 + np.exp(-np.array([[0.1, 0.0, -0.2, 0.1]]) / 0.1)))
    np.testing.assert_array_equal(good_probability(ae, "hard", 0.1, 0.1), [[1.0, 1.0, 0.0, 1.0]])


def test_describe_round_trips_through_yaml():
    params = TeacherParams(model="biased", prefer="left", rows=(0, 1), likelihood=0.7, accuracy=0.8,
                           threshold="soft", temperature=0.2, decay=0.99)
    model = TeacherModel(params, ENV_B, GAMMA)
    again = teacher_from_description(model.describe(), ENV_B, GAMMA)
    assert again.params == params
    np.testing.assert_array_equal(again.positive_probability, model.positive_probability)


@pytest.mark.parametrize("description, message", [
    ("model: wise\n", "described.model: not allowed: 'wise'"), ("likelihood: 2\n", "described.likelihood: out of range"),
    ("[unclosed\n", "described: not valid YAML")])
def test_a_bad_description_is_refused_naming_the_key(description, message):
    with pytest.raises(ConfigError, match=message):
        teacher_from_description(description, ENV_A, GAMMA, source="described")

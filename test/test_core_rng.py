"""The stateless random blocks: a batch row equals the trial drawn alone, every tuple gets its own numbers."""
import numpy as np

from mtaps_ros.core.rng import batch_uniforms, episode_uniforms


def test_a_batch_row_is_the_trial_drawn_alone_and_blocks_repeat():
    batch = batch_uniforms(7, [0, 5, 9], "learner", 12, (40, 2))
    np.testing.assert_array_equal(batch[1], episode_uniforms(7, 5, "learner", 12, (40, 2)))
    np.testing.assert_array_equal(episode_uniforms(7, 5, "learner", 12, (40, 2)),
                                  episode_uniforms(7, 5, "learner", 12, (40, 2)))


def test_every_seed_trial_stream_episode_draws_different_numbers():
    firsts = {tuple(batch_uniforms(seed, range(20), stream, episode, 2)[trial])
              for seed in range(10) for stream in ("learner", "biased_left", "biased_right")
              for episode in range(10) for trial in range(20)}
    assert len(firsts) == 10 * 3 * 10 * 20


def test_uniforms_are_uniform_and_uncorrelated():
    values = batch_uniforms(3, range(400), "perfect", 0, (500,))
    assert values.min() >= 0.0 and values.max() < 1.0
    n = values.size
    assert abs(values.mean() - 0.5) < 4 * np.sqrt(1 / 12 / n)
    assert abs(values.var() - 1 / 12) < 0.002
    counts = np.histogram(values, bins=20, range=(0, 1))[0]
    chi2 = ((counts - n / 20) ** 2 / (n / 20)).sum()
    assert chi2 < 50  # 19 degrees of freedom: p < 1e-4 above 45
    assert abs(np.corrcoef(values[:, :-1].ravel(), values[:, 1:].ravel())[0, 1]) < 0.01
    assert abs(np.corrcoef(values[:-1].ravel(), values[1:].ravel())[0, 1]) < 0.01


def test_episode_blocks_equal_episode_uniforms_bit_for_bit_in_any_order():
    from mtaps_ros.core.rng import EpisodeBlocks
    blocks = EpisodeBlocks(7, 3, "biased_left", (40, 2), ahead=8)
    for episode in (0, 1, 7, 8, 30, 2, 9999, 5):
        np.testing.assert_array_equal(blocks.block(episode), episode_uniforms(7, 3, "biased_left", episode, (40, 2)))

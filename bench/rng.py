"""The counter-based generator as a live node uses it, one block an episode: episode_uniforms() called per
episode against EpisodeBlocks drawing 64 episodes per call, side by side in one run, checked equal."""
import time

import numpy as np

from mtaps_ros.core.rng import EpisodeBlocks, episode_uniforms

EPISODES, SHAPE = 4000, (40, 2)


def per_block(draw):
    started = time.perf_counter()
    blocks = [draw(episode) for episode in range(EPISODES)]
    return (time.perf_counter() - started) / EPISODES, blocks


def main():
    one_call, reference = per_block(lambda episode: episode_uniforms(0, 0, "learner", episode, SHAPE))
    blocks = EpisodeBlocks(0, 0, "learner", SHAPE)
    ahead, drawn = per_block(blocks.block)
    assert all(np.array_equal(a, b) for a, b in zip(reference, drawn)), "EpisodeBlocks differs from episode_uniforms"
    print(f"rng, {EPISODES} blocks of {SHAPE}: episode_uniforms {one_call * 1e6:.1f} us/block, "
          f"EpisodeBlocks {ahead * 1e6:.1f} us/block: {one_call / ahead:.1f}x (bit-identical)")


if __name__ == "__main__":
    main()

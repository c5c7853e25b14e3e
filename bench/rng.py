"""The counter-based generator, one block an episode, four ways side by side in one run, each checked equal
to episode_uniforms() bit for bit:
- episode_uniforms() called per episode (the old way: tens of numpy operations on 80 values);
- EpisodeBlocks drawing 64 episodes per call (what a live node uses);
- the compiled runner's draws (core/kernel.py's SplitMix64 per value), all episodes in one call, as the kernel
  draws them inside its loop, and one call per episode (a numba call's own cost included).
Each is timed --rounds times, round-robin, best kept. Usage: .venv/bin/python bench/rng.py [--rounds N]"""
import argparse
import time

import numba
import numpy as np

from mtaps_ros.core.kernel import _mix, _uniform
from mtaps_ros.core.rng import GOLDEN_GAMMA, EpisodeBlocks, episode_uniforms

EPISODES, SHAPE = 4000, (40, 2)


@numba.njit
def compiled_blocks(stream_key, first, count, size, out):
    """Blocks of episodes first .. first + count into out (count, size), value by value as the kernel draws."""
    for e in range(count):
        episode_key = _mix((stream_key ^ np.uint64(first + e)) + GOLDEN_GAMMA)
        for i in range(size):
            out[e, i] = _uniform(episode_key, i)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3, help="timed rounds of every way (best kept)")
    args = parser.parse_args(argv)
    size = int(np.prod(SHAPE))
    key = EpisodeBlocks(0, 0, "learner", SHAPE).stream_key[0]
    compiled_blocks(key, 0, 1, size, np.empty((1, size)))       # compile before timing

    def one_call_each():
        return [episode_uniforms(0, 0, "learner", episode, SHAPE) for episode in range(EPISODES)]

    def episode_blocks():
        blocks = EpisodeBlocks(0, 0, "learner", SHAPE)
        return [blocks.block(episode) for episode in range(EPISODES)]

    def compiled_all():
        out = np.empty((EPISODES, size))
        compiled_blocks(key, 0, EPISODES, size, out)
        return list(out.reshape((EPISODES,) + SHAPE))

    def compiled_each():
        blocks = []
        for episode in range(EPISODES):
            out = np.empty((1, size))
            compiled_blocks(key, episode, 1, size, out)
            blocks.append(out.reshape(SHAPE))
        return blocks

    ways = {"episode_uniforms per episode": one_call_each, "EpisodeBlocks (64 ahead)": episode_blocks,
            "compiled, one call for all": compiled_all, "compiled, one call per episode": compiled_each}
    best, drawn = dict.fromkeys(ways, float("inf")), {}
    for _ in range(args.rounds):
        for name, way in ways.items():
            started = time.perf_counter()
            drawn[name] = way()
            best[name] = min(best[name], time.perf_counter() - started)
    reference = drawn["episode_uniforms per episode"]
    print(f"rng, {EPISODES} blocks of {SHAPE}, best of {args.rounds} rounds:")
    for name in ways:
        same = all(np.array_equal(a, b) for a, b in zip(reference, drawn[name]))
        assert same and len(drawn[name]) == EPISODES, f"{name} differs from episode_uniforms"
        per_block = best[name] / EPISODES
        print(f"  {name:31} {per_block * 1e6:8.2f} us/block  "
              f"{best['episode_uniforms per episode'] / best[name]:7.1f}x  (bit-identical)")


if __name__ == "__main__":
    main()

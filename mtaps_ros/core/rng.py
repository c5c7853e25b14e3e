"""Stateless random streams: every block depends only on (seed, trial, stream, episode).

A late-joining process, a live session and the batched headless runner therefore draw the same numbers.
The block is SplitMix64 (Steele et al. 2014, the seeder of numpy's and Java's generators): a 64-bit key
mixed from (seed, trial, crc32(stream), episode), then value i = mix(key + (i + 1) * golden gamma).
Being counter based, the blocks of all trials come from a handful of vectorised numpy operations."""
import zlib

import numpy as np

GOLDEN_GAMMA = np.uint64(0x9E3779B97F4A7C15)
MIX_1, MIX_2 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)
SHIFT_30, SHIFT_27, SHIFT_31, SHIFT_11 = (np.uint64(n) for n in (30, 27, 31, 11))
TO_UNIT = 2.0 ** -53


def stream_key(stream):
    """A stable 32-bit number for a stream name (Python's hash() changes between runs)."""
    return zlib.crc32(str(stream).encode("utf-8"))


def _mix(z):
    """SplitMix64's finaliser on a uint64 array (wrapping arithmetic)."""
    z = (z ^ (z >> SHIFT_30)) * MIX_1
    z = (z ^ (z >> SHIFT_27)) * MIX_2
    return z ^ (z >> SHIFT_31)


def _fold(keys, part):
    """An already mixed key with one more part folded in, so no two tuples collide by arithmetic (seed ^ trial
    would)."""
    return _mix((keys ^ np.asarray(part, dtype=np.uint64)) + GOLDEN_GAMMA)


def _trial_keys(seed, trials):
    keys = _mix(np.full(len(trials), int(seed) & 0xFFFFFFFFFFFFFFFF, dtype=np.uint64) + GOLDEN_GAMMA)
    return _fold(keys, np.asarray(trials, dtype=np.uint64))


def _uniforms(keys, counters, shape):
    """Value i of each key: mix(key + counter_i) as a uniform in [0, 1) (its top 53 bits)."""
    bits = _mix(keys[..., None] + counters)
    return ((bits >> SHIFT_11).astype(np.float64) * TO_UNIT).reshape(shape)


def _counters(count):
    return np.arange(1, count + 1, dtype=np.uint64) * GOLDEN_GAMMA


class UniformStreams:
    """The blocks of (seed, trials, stream) for several streams and any episode, drawn by one set of
    vectorised operations. The per-trial keys and the counters are made once, and a block can be drawn a few
    rows at a time (the runner draws the steps an episode reaches)."""

    def __init__(self, seed, trials, streams, shape):
        self.names = tuple(streams)
        self.shape = (len(self.names), len(trials)) + tuple(np.atleast_1d(shape))
        self.row_size = int(np.prod(self.shape[3:]))
        stream_keys = np.array([[stream_key(stream)] for stream in self.names], dtype=np.uint64)
        self.keys = _fold(_trial_keys(seed, trials)[None, :], stream_keys)
        self.counters = _counters(self.shape[2] * self.row_size)

    def episode_keys(self, episode):
        return _fold(self.keys, int(episode))

    def rows(self, episode_keys, start, stop):
        """Rows [start, stop) of the first axis of `shape` of the episode's blocks:
        (len(streams), len(trials), stop - start, ...)."""
        counters = self.counters[start * self.row_size:stop * self.row_size]
        return _uniforms(episode_keys, counters, self.shape[:2] + (stop - start,) + self.shape[3:])


class EpisodeBlocks:
    """The blocks of one (seed, trial, stream), episode after episode, drawn `ahead` episodes per call.

    A live node needs one block an episode, and one call's fixed cost (tens of numpy operations on a few
    values) dwarfs the block itself; drawn 64 episodes at once, a block costs a fraction of that
    (bench/rng.py). Every block equals episode_uniforms() of its episode, bit for bit."""

    def __init__(self, seed: int, trial: int, stream: str, shape, ahead: int = 64):
        self.shape = tuple(np.atleast_1d(shape))
        self.ahead = int(ahead)
        self.stream_key = _fold(_trial_keys(seed, [trial]), stream_key(stream))
        self.counters = _counters(int(np.prod(self.shape)))
        self.first = -self.ahead - 1                  # no episode's block drawn yet
        self.blocks = np.empty((0,) + self.shape)

    def block(self, episode: int) -> np.ndarray:
        """episode_uniforms(seed, trial, stream, episode, shape)."""
        episode = int(episode)
        if not self.first <= episode < self.first + self.ahead:
            self.first = episode
            episodes = np.arange(episode, episode + self.ahead, dtype=np.uint64)
            self.blocks = _uniforms(_fold(self.stream_key, episodes), self.counters, (self.ahead,) + self.shape)
        return self.blocks[episode - self.first]


def batch_uniforms(seed, trials, stream, episode, shape):
    """Uniforms in [0, 1) of shape (len(trials), *shape); row b equals trial trials[b] drawn alone."""
    shape = tuple(np.atleast_1d(shape))
    keys = _fold(_fold(_trial_keys(seed, trials), stream_key(stream)), int(episode))
    return _uniforms(keys, _counters(int(np.prod(shape))), (len(trials),) + shape)


def episode_uniforms(seed, trial, stream, episode, shape):
    """Uniforms in [0, 1) of `shape` for one (seed, trial, stream, episode); row `step` serves one step."""
    return batch_uniforms(seed, [trial], stream, episode, shape)[0]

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


def _keys(seed, trials, stream, episode):
    """One key per trial: each part is folded into an already mixed key, so no two tuples collide by
    arithmetic (seed ^ trial would)."""
    keys = _mix(np.full(len(trials), int(seed) & 0xFFFFFFFFFFFFFFFF, dtype=np.uint64) + GOLDEN_GAMMA)
    for part in (np.asarray(trials, dtype=np.uint64), stream_key(stream), int(episode)):
        keys = _mix((keys ^ np.asarray(part, dtype=np.uint64)) + GOLDEN_GAMMA)
    return keys


def batch_uniforms(seed, trials, stream, episode, shape):
    """Uniforms in [0, 1) of shape (len(trials), *shape); row b equals trial trials[b] drawn alone."""
    shape = tuple(np.atleast_1d(shape))
    count = int(np.prod(shape))
    counters = np.arange(1, count + 1, dtype=np.uint64) * GOLDEN_GAMMA
    bits = _mix(_keys(seed, trials, stream, episode)[:, None] + counters[None, :])
    return ((bits >> SHIFT_11).astype(np.float64) * TO_UNIT).reshape((len(trials),) + shape)


def episode_uniforms(seed, trial, stream, episode, shape):
    """Uniforms in [0, 1) of `shape` for one (seed, trial, stream, episode); row `step` serves one step."""
    return batch_uniforms(seed, [trial], stream, episode, shape)[0]

"""Stateless random streams: every block depends only on (seed, trial, stream, episode).

A late-joining process, a live session and the batched headless runner therefore draw the same numbers."""
import zlib

import numpy as np


def stream_key(stream):
    """A stable 32-bit number for a stream name (Python's hash() changes between runs)."""
    return zlib.crc32(str(stream).encode("utf-8"))


def episode_uniforms(seed, trial, stream, episode, shape):
    """Uniforms in [0, 1) of `shape` for one (seed, trial, stream, episode); row `step` serves one step."""
    sequence = np.random.SeedSequence([int(seed), int(trial), stream_key(stream), int(episode)])
    return np.random.Generator(np.random.PCG64(sequence)).random(shape)


def batch_uniforms(seed, trials, stream, episode, shape):
    """The blocks of several trials stacked: (len(trials), *shape); row b equals trial trials[b] alone."""
    return np.stack([episode_uniforms(seed, trial, stream, episode, shape) for trial in trials])

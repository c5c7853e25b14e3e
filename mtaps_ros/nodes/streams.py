"""A node's view of one core.rng stream: the (max_moves, 2) block of each episode, drawn once per episode,
the same block the headless runner draws, so a live step uses exactly the runner's numbers."""
from mtaps_ros.core.rng import episode_uniforms


class StepStream:
    def __init__(self, seed, trial, stream, max_moves):
        self.key = (seed, trial, stream)
        self.max_moves = max_moves
        self.episode, self.block = None, None

    def row(self, episode, step):
        """The uniforms (u_0, u_1) of one step."""
        if self.episode != episode:
            self.episode, self.block = episode, episode_uniforms(*self.key, episode, (self.max_moves, 2))
        return self.block[step]

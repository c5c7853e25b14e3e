# Smoke test: a tiny, fast fig2a (4 trials, 10 episodes) for tests and CI.
/**:
  ros__parameters:
    map: env_a
    seed: 0
    gamma: 0.9
    max_moves: 40
learner_node:
  ros__parameters:
    algorithm: dm_taps
    learning_rate: 0.7
    tau: 0.1
    theta: 0.01
    confidence: 1.0
    q_init: shared
    f_init: fresh
    update_q: identity
    update_f: weighted
perfect:
  ros__parameters: {model: perfect, likelihood: 0.9, accuracy: 1.0, join_episode: 0, leave_episode: -1}
biased_right:
  ros__parameters: {model: biased, prefer: right, likelihood: 0.9, accuracy: 1.0,
                    join_episode: 0, leave_episode: 5}
biased_left:
  ros__parameters: {model: biased, prefer: left, likelihood: 0.9, accuracy: 1.0,
                    join_episode: 5, leave_episode: -1}
mtaps:
  ros__parameters:
    episodes: 10
    trials: 4
    teachers: [biased_right, biased_left]
    conditions:
      naive: {algorithm: plain, teachers: [biased_right, biased_left]}
      single: {algorithm: plain, teachers: [perfect]}
      dm_taps: {algorithm: dm_taps, teachers: [biased_right, biased_left]}

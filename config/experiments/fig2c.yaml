# Figure 2 (fig2c): env_b, theta=0.01, L=0.7, A=0.8. Learning rate .7, max moves 40, C=1 (paper).
# The paper is silent on gamma, tau and the number of episodes: gamma .9, tau .1 (pi_R near-greedy, so theta
# is the exploration rate), 100 episodes with the switch from biased-right to biased-left at the half.
/**:
  ros__parameters:
    map: env_b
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
  ros__parameters: {model: perfect, likelihood: 0.7, accuracy: 0.8, join_episode: 0, leave_episode: -1}
biased_right:
  ros__parameters: {model: biased, prefer: right, rows: [0, 1], likelihood: 0.7, accuracy: 0.8,
                    join_episode: 0, leave_episode: 50}
biased_left:
  ros__parameters: {model: biased, prefer: left, rows: [0, 1], likelihood: 0.7, accuracy: 0.8,
                    join_episode: 50, leave_episode: -1}
mtaps:
  ros__parameters:
    episodes: 100
    trials: 40
    teachers: [biased_right, biased_left]
    conditions:
      naive: {algorithm: plain, teachers: [biased_right, biased_left]}
      single: {algorithm: plain, teachers: [perfect]}
      dm_taps: {algorithm: dm_taps, teachers: [biased_right, biased_left]}

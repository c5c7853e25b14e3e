# Merge experiment (g), beyond Figure 2: perfect and adversary present together for episodes 0-49, then nobody.
# env_b, theta=.01, L=.9, A=1, 100 episodes, 40 trials; the learner as in fig2a-c. Conditions: naive and
# single (plain Policy Shaping, single taught by the perfect oracle throughout), dm_taps with the weighted
# UPDATEF (w_n `experienced`), with `identity`, with the old w_n (`advantage`), with Alg. 1's copy of the
# first departing teacher (`alg1`), with the running w_n
# gating the present teachers (`gate`: present_weight, beyond the paper), and plain Q-learning with no teacher.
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
    weight: experienced
    first_merge: weighted
perfect_always:
  ros__parameters: {model: perfect, likelihood: 0.9, accuracy: 1.0, join_episode: 0, leave_episode: -1}
perfect:
  ros__parameters: {model: perfect, likelihood: 0.9, accuracy: 1.0, join_episode: 0, leave_episode: 50}
adversary:
  ros__parameters: {model: adversarial, likelihood: 0.9, accuracy: 1.0, join_episode: 0, leave_episode: 50}
mtaps:
  ros__parameters:
    episodes: 100
    trials: 40
    teachers: [perfect, adversary]
    conditions:
      naive: {algorithm: plain, teachers: [perfect, adversary]}
      dm_taps: {algorithm: dm_taps, update_f: weighted, teachers: [perfect, adversary]}
      dm_taps_identity: {algorithm: dm_taps, update_f: identity, teachers: [perfect, adversary]}
      dm_taps_advantage: {algorithm: dm_taps, update_f: weighted, weight: advantage, teachers: [perfect, adversary]}
      dm_taps_alg1: {algorithm: dm_taps, update_f: weighted, first_merge: copy, teachers: [perfect, adversary]}
      dm_taps_gate: {algorithm: dm_taps, update_f: weighted, present_weight: gate, teachers: [perfect, adversary]}
      single: {algorithm: plain, teachers: [perfect_always]}
      q_learning: {algorithm: plain, teachers: []}

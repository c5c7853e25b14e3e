# Demo session (`make demo`): DM-TAPS on Env A, taught by a right-biased oracle for the first half and a
# left-biased one for the second (Figure 2's switch), short enough to run in well under a minute.
# It is a ROS 2 params file: every node reads it with --ros-args --params-file; `mtaps session` reads `mtaps`.
/**:
  ros__parameters:
    map: env_a
    seed: 0
    trial: 0
    gamma: 0.9
    max_moves: 40
env_node:
  ros__parameters: {mode: lockstep, feedback_timeout: 2.0, rate: 2.0, episodes: 20}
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
    wait_for_teachers: [biased_right, biased_left]   # started by hand too, the learner waits for both ARRIVEs
biased_right:
  ros__parameters: {model: biased, prefer: right, likelihood: 0.9, accuracy: 1.0,
                    join_episode: 0, leave_episode: 10}
biased_left:
  ros__parameters: {model: biased, prefer: left, likelihood: 0.9, accuracy: 1.0,
                    join_episode: 10, leave_episode: -1}
mtaps:
  ros__parameters:
    episodes: 20
    teachers: [biased_right, biased_left]

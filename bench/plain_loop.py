"""The benchmark's baselines: one trial of one condition as a researcher would write it, a plain scalar loop
drawing from numpy's Generator, independent of mtaps_ros.core's runner (it takes only the map's and the
teachers' tables from core). make_trial_loop(jit) builds it plain (jit = no-op: Python lists) or compiled
(jit = numba.njit: numpy arrays, numba's Generator): the same source, so the compiled kernel is the same
algorithm. It draws other numbers than the runner, so it agrees with the runner in distribution, not episode
for episode (bench/experiment.py compares the means).

Covers fig2a's options: plain or dm_taps, q_init shared, f_init fresh, update_q identity, update_f weighted,
weight experienced, first_merge weighted, present_weight off."""
import math

import numpy as np

SUPPORTED = {"q_init": "shared", "f_init": "fresh", "update_q": "identity", "update_f": "weighted",
             "weight": "experienced", "first_merge": "weighted", "present_weight": "off"}
VALUE_TOLERANCE, SWEEP_TOLERANCE, MAX_SWEEPS = 1e-9, 1e-12, 10_000


def unsupported(params):
    """The learner options of `params` this loop does not implement, as 'key=value' strings."""
    return [f"{key}={getattr(params, key)}" for key, value in SUPPORTED.items() if getattr(params, key) != value]


def make_trial_loop(jit):
    """The trial loop, its helpers wrapped by `jit`. Every table is a flat sequence: (s, a) is s * A + a."""

    @jit
    def feedback_factor(delta, confidence, logit):
        """pi_F(delta) = C^delta / (C^delta + (1 - C)^delta)."""
        if confidence >= 1.0:
            return 1.0 if delta > 0 else 0.0 if delta < 0 else 0.5
        if confidence <= 0.0:
            return 0.0 if delta > 0 else 1.0 if delta < 0 else 0.5
        x = delta * logit
        return 1.0 / (1.0 + math.exp(-x)) if x >= 0 else math.exp(x) / (1.0 + math.exp(x))

    @jit
    def pick_action(rng, q, f, rows, row_count, cell, actions, table, tau, theta, confidence, logit, weights):
        """theta-exploration, else the Boltzmann policy times pi_F of the F tables `rows`, normalised."""
        u_explore, u_pick = rng.random(), rng.random()
        if u_explore < theta:
            return min(int(u_pick * actions), actions - 1)
        top = q[cell]
        for a in range(1, actions):
            top = max(top, q[cell + a])
        total = plain_total = 0.0
        for a in range(actions):
            weight = math.exp((q[cell + a] - top) / tau)
            plain_total += weight
            for r in range(row_count):
                weight *= feedback_factor(f[rows[r] * table + cell + a], confidence, logit)
            weights[a] = weight
            total += weight
        if total <= 0.0:  # every action ruled out: pi_R alone
            for a in range(actions):
                weights[a] = math.exp((q[cell + a] - top) / tau)
            total = plain_total
        cumulative = 0.0
        for a in range(actions - 1):
            cumulative += weights[a] / total
            if cumulative > u_pick:
                return a
        return actions - 1

    @jit
    def experienced_weight(f, row, table, actions, seen_next, seen_reward, seen_bootstrap, values, updated):
        """w_n of F table `row`: its feedback against the values the environment's reward taught, by value
        iteration over the transitions tried (untried: -inf)."""
        for e in range(table):
            values[e] = 0.0 if seen_next[e] >= 0 else -math.inf
        for _ in range(MAX_SWEEPS):
            change, reach_changed = 0.0, False
            for e in range(table):
                if seen_next[e] < 0:
                    updated[e] = -math.inf
                    continue
                future = 0.0
                if seen_bootstrap[e] != 0.0:
                    nxt = seen_next[e] * actions
                    best = values[nxt]
                    for a in range(1, actions):
                        best = max(best, values[nxt + a])
                    future = seen_bootstrap[e] * best
                updated[e] = seen_reward[e] + future
                if math.isfinite(updated[e]) != math.isfinite(values[e]):
                    reach_changed = True
                elif math.isfinite(updated[e]):
                    change = max(change, abs(updated[e] - values[e]))
            for e in range(table):
                values[e] = updated[e]
            if not reach_changed and change < SWEEP_TOLERANCE:
                break
        agreement = judged = 0.0
        for cell in range(0, table, actions):
            best, worst = -math.inf, math.inf
            for a in range(actions):
                if math.isfinite(values[cell + a]):
                    best, worst = max(best, values[cell + a]), min(worst, values[cell + a])
            if not best - worst > VALUE_TOLERANCE:
                continue
            for a in range(actions):
                if math.isfinite(values[cell + a]):
                    feedback = f[row * table + cell + a]
                    agreement += feedback if values[cell + a] >= best - VALUE_TOLERANCE else -feedback
                    judged += abs(feedback)
        return agreement / judged if judged > 0 else 0.0

    @jit
    def condition_loop(rng, trials, episodes, max_moves, states, actions, start, next_state, reward, terminal,
                       q_star, positive, joins, leaves, likelihood, decay, dm_taps, learning_rate, gamma, tau, theta,
                       confidence, logit, q, f, present, rows, seen_next, seen_reward, seen_bootstrap, values, updated,
                       weights, rewards, q_diff, steps):
        """Every trial, one after another from the one Generator: per trial and episode its reward,
        Q-difference and moves into rewards, q_diff, steps (flat, trial * episodes + episode).
        f holds F_g (row 0) and each teacher's F_n (row k + 1); q is the one shared Q."""
        table, teachers = states * actions, len(joins)
        live = 0
        for s in range(states):
            live += not terminal[s]
        for trial in range(trials):
            for e in range(table):
                q[e], seen_next[e] = 0.0, -1
            for e in range((teachers + 1) * table):
                f[e] = 0.0
            for k in range(teachers):
                present[k] = 0
            order = 0
            for episode in range(episodes):
                for k in range(teachers):
                    if present[k] > 0 and leaves[k] == episode:
                        present[k] = 0
                        if dm_taps:
                            w = experienced_weight(f, k + 1, table, actions, seen_next, seen_reward, seen_bootstrap,
                                                   values, updated)
                            for e in range(table):
                                f[e] += max(w, 0.0) * f[(k + 1) * table + e]
                for k in range(teachers):
                    if joins[k] == episode:
                        order += 1
                        present[k] = order
                        for e in range(table):
                            f[(k + 1) * table + e] = 0.0
                row_count = 0
                if dm_taps:
                    for position in range(1, order + 1):
                        for k in range(teachers):
                            if present[k] == position:
                                rows[row_count] = k + 1
                                row_count += 1
                if row_count == 0:
                    rows[0], row_count = 0, 1
                chances = [likelihood[k] * decay[k] ** episode for k in range(teachers)]
                state, total, moves = start, 0.0, 0
                for _ in range(max_moves):
                    cell = state * actions
                    entry = cell + pick_action(rng, q, f, rows, row_count, cell, actions, table, tau, theta,
                                               confidence, logit, weights)
                    for k in range(teachers):
                        if present[k] > 0 and rng.random() < chances[k]:
                            sign = 1.0 if rng.random() < positive[k * table + entry] else -1.0
                            f[(k + 1 if dm_taps else 0) * table + entry] += sign
                    after, step_reward = next_state[entry], reward[entry]
                    future = 0.0
                    if not terminal[after]:
                        best = q[after * actions]
                        for a in range(1, actions):
                            best = max(best, q[after * actions + a])
                        future = gamma * best
                    q[entry] += learning_rate * (step_reward + future - q[entry])
                    seen_next[entry], seen_reward[entry] = after, step_reward
                    seen_bootstrap[entry] = 0.0 if terminal[after] else gamma
                    total += step_reward
                    moves += 1
                    if terminal[after]:
                        break
                    state = after
                error = 0.0
                for s in range(states):
                    if not terminal[s]:
                        for a in range(actions):
                            error += (q[s * actions + a] - q_star[s * actions + a]) ** 2
                out = trial * episodes + episode
                rewards[out], q_diff[out], steps[out] = total, error / (live * actions), moves

    return condition_loop


def condition_tables(config, condition, episodes):
    """What the loop needs of the map, the teachers and the schedule, made once per condition."""
    from mtaps_ros.core.experiment import teacher_schedule
    from mtaps_ros.core.gridworld import true_q
    from mtaps_ros.core.teachers import TeacherModel
    grid, gamma = config.load_grid(), config.shared.gamma
    teachers = [config.teachers[teacher_id] for teacher_id in condition.teachers]
    schedule = teacher_schedule(config, condition, episodes)
    positive = [TeacherModel(teacher, grid, gamma).positive_probability.ravel() for teacher in teachers]
    return dict(states=grid.num_states, actions=grid.num_actions, start=grid.start, gamma=gamma,
                next_state=grid.next_state.ravel(), reward=grid.reward.ravel(), terminal=grid.terminal,
                q_star=true_q(grid, gamma).ravel(), positive=np.concatenate([np.zeros(0), *positive]),
                joins=[join for _, join, _ in schedule], leaves=[leave for _, _, leave in schedule],
                likelihood=[teacher.likelihood for teacher in teachers], decay=[teacher.decay for teacher in teachers])


def as_list(values, dtype):
    """The plain loop's sequences: Python lists."""
    return np.asarray(values, dtype=dtype).tolist()


def as_array(values, dtype):
    """The compiled loop's sequences: numpy arrays."""
    return np.asarray(values, dtype=dtype)


def run_trials(condition_loop, tables, params, trials, episodes, max_moves, seed, as_buffer):
    """Every trial of a condition through `condition_loop`, one Generator seeded with `seed` for all:
    (rewards, q_diff, steps), each (trials, episodes). `tables` from condition_tables(); as_buffer (as_list or
    as_array) makes the loop's sequences."""
    t = tables
    logit = math.log(params.confidence) - math.log1p(-params.confidence) if 0 < params.confidence < 1 else 0.0
    table, teachers = t["states"] * t["actions"], len(t["joins"])
    constants = [as_buffer(t[key], dtype) for key, dtype in (
        ("next_state", np.int64), ("reward", float), ("terminal", bool), ("q_star", float), ("positive", float),
        ("joins", np.int64), ("leaves", np.int64), ("likelihood", float), ("decay", float))]
    zeros = lambda size, dtype=float: as_buffer(np.zeros(size, dtype=dtype), dtype)  # noqa: E731
    out = [zeros(trials * episodes), zeros(trials * episodes), zeros(trials * episodes, np.int64)]
    condition_loop(np.random.default_rng(seed), trials, episodes, max_moves, t["states"], t["actions"], t["start"],
                   *constants, params.algorithm == "dm_taps", params.learning_rate, t["gamma"], params.tau,
                   params.theta, params.confidence, logit, zeros(table), zeros((teachers + 1) * table),
                   zeros(teachers, np.int64), zeros(teachers + 1, np.int64), zeros(table, np.int64), zeros(table),
                   zeros(table), zeros(table), zeros(table), zeros(t["actions"]), *out)
    return [np.asarray(values).reshape(trials, episodes) for values in out]

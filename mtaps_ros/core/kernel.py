"""The runner's compiled backend: run_condition()'s episode loop as one numba kernel over the batch.

The numpy path of core/experiment.py stays the reference. The kernel makes the same draws (core.rng's
SplitMix64 blocks, value by value), the same table updates in the same order, and reads and writes the
batched Learner's own tables, so its results are bit-identical (test/test_core_kernel.py). Teacher events
and merges stay in the Learner (numpy), between kernel calls: a call runs the episodes up to the next event.

One difference is inside the policy: numpy's exp (AVX-512 here) and the kernel's (libm) can differ in the
last ulp, so pi can too. That changes an action only when u_pick lies within an ulp or so of a cumulative
pi. A step whose u_pick lies within AMBIGUITY of one is not decided by the kernel: the condition is run
again by the numpy path (none did in the runs measured, bench/experiment.py), so every result is numpy's."""
import math
from collections.abc import Sequence
from typing import Any

import numba
import numpy as np

from mtaps_ros.core.config import Config
from mtaps_ros.core.experiment import ConditionResult, batch_run
from mtaps_ros.core.learner import Learner
from mtaps_ros.core.rng import GOLDEN_GAMMA, MIX_1, MIX_2, TO_UNIT

PAIRWISE_BLOCK = 128    # numpy's PW_BLOCKSIZE: the longest run its pairwise sum adds without splitting
AMBIGUITY = 1e-12       # |cumulative pi - u_pick| below which the two exps could choose differently
TINY_TOTAL = 1e-250     # a policy total this small may be 0 by one exp and not by the other


@numba.njit(cache=True, inline="always", error_model="numpy")
def _mix(z):
    """core.rng._mix on one uint64."""
    z = (z ^ (z >> np.uint64(30))) * MIX_1
    z = (z ^ (z >> np.uint64(27))) * MIX_2
    return z ^ (z >> np.uint64(31))


@numba.njit(cache=True, inline="always", error_model="numpy")
def _uniform(episode_key, index):
    """Value `index` of an episode's block: core.rng._uniforms of one key and counter."""
    bits = _mix(episode_key + np.uint64(index + 1) * GOLDEN_GAMMA)
    return float(bits >> np.uint64(11)) * TO_UNIT


@numba.njit(cache=True, inline="always", error_model="numpy")
def _feedback_factor(delta, confidence, logit):
    """core.policy.feedback_policy of one delta."""
    if confidence >= 1.0 or confidence <= 0.0:
        sign = (delta > 0) - (delta < 0)
        return 0.5 + 0.5 * (sign if confidence >= 1.0 else -sign)
    x = delta * logit
    e = math.exp(-abs(x))
    return 1.0 / (1.0 + e) if x >= 0 else e / (1.0 + e)


@numba.njit(cache=True, error_model="numpy")
def _block_sum(values, start, count):
    """numpy's sum of a run of at most PAIRWISE_BLOCK values: under 8 one by one, else in 8 interleaved
    partial sums, combined as a tree, the rest added one by one."""
    if count < 8:
        total = 0.0
        for i in range(start, start + count):
            total += values[i]
        return total
    partial = values[start:start + 8].copy()
    i = 8
    while i < count - count % 8:
        for j in range(8):
            partial[j] += values[start + i + j]
        i += 8
    total = ((partial[0] + partial[1]) + (partial[2] + partial[3])) + ((partial[4] + partial[5])
                                                                        + (partial[6] + partial[7]))
    for k in range(i, count):
        total += values[start + k]
    return total


@numba.njit(cache=True, error_model="numpy")
def _pairwise_sum(values, start, count):
    """numpy's pairwise summation of values[start:start + count] (what np.sum and np.mean add a contiguous
    axis with), in its order: runs longer than PAIRWISE_BLOCK split in two (the first half a multiple of 8),
    each half summed so, then added. Written with an explicit stack (numba's cache and recursion do not mix)."""
    starts, counts = np.empty(64, dtype=np.int64), np.empty(64, dtype=np.int64)
    stages, lefts = np.zeros(64, dtype=np.int64), np.empty(64)
    top, value = 0, 0.0
    starts[0], counts[0], stages[0] = start, count, 0
    while top >= 0:
        first, size = starts[top], counts[top]
        half = size // 2 - (size // 2) % 8
        if size <= PAIRWISE_BLOCK:
            value = _block_sum(values, first, size)
            top -= 1
        elif stages[top] == 0:      # sum the first half
            stages[top] = 1
            top += 1
            starts[top], counts[top], stages[top] = first, half, 0
        elif stages[top] == 1:      # first half summed into value: sum the second
            lefts[top], stages[top] = value, 2
            top += 1
            starts[top], counts[top], stages[top] = first + half, size - half, 0
        else:
            value = lefts[top] + value
            top -= 1
    return value


@numba.njit(cache=True, error_model="numpy")
def _shaped_pick(acting_q, f_stack, gates, fallback_f, row, entry0, num_actions, tau, confidence, logit,
                 u_pick, ambiguity, weights, product):
    """core.policy.shaped_policy then greedy_pick at one cell (flat entries entry0 .. entry0 + A): the
    action, or -1 when u_pick is within `ambiguity` of a cumulative pi (module docstring)."""
    top = acting_q[entry0]
    for a in range(1, num_actions):
        top = max(top, acting_q[entry0 + a])
    tables, gated = f_stack.shape[0], gates.shape[0] > 0
    underflow = False       # an action whose weight may be 0 by one exp and not by the other, with factors > 0
    for a in range(num_actions):
        weights[a] = math.exp((acting_q[entry0 + a] - top) / tau)
        value, factors_positive = weights[a], True
        for n in range(tables + gated):
            delta = f_stack[n, entry0 + a] if n < tables else fallback_f[entry0 + a]
            if gated:
                delta = delta * gates[n, row]
            factor = _feedback_factor(delta, confidence, logit)
            value = value * factor
            factors_positive &= factor > 0
        product[a] = value
        underflow |= factors_positive and weights[a] < TINY_TOTAL
    total = 0.0
    for a in range(num_actions):
        total += product[a]
    if underflow and total < TINY_TOTAL:
        return -1
    if not total > 0:
        total = 0.0
        for a in range(num_actions):
            product[a] = weights[a]
            total += weights[a]
    cumulative, below = 0.0, 0
    for a in range(num_actions):
        cumulative += product[a] / total
        if a < num_actions - 1 and abs(cumulative - u_pick) < ambiguity:
            return -1
        below += cumulative <= u_pick
    return min(below, num_actions - 1)


@numba.njit(cache=True, error_model="numpy")
def run_episodes(first, count, keys, teacher_streams, feedback_p, positive, feedback_rows, count_rows,
                 acting_q, f_stack, gates, fallback_f, q_stack, counts, next_state, reward, bootstrap, continues,
                 start, num_states, num_actions, max_moves, theta, tau, confidence, logit, learning_rate, ambiguity,
                 records, seen_next, seen_reward, seen_bootstrap, live_entries, q_star_live, rewards, steps, q_diff):
    """Episodes first .. first + count of every batch row, tables updated in place (rows are independent,
    so row by row). Columns first.. of rewards, steps and q_diff (B, episodes) are filled: q_diff as
    gridworld.q_difference() of the acting Q at the episode's end (live_entries: the s * A + a of the
    non-terminal states, q_star_live: Q* there). Returns False, with the tables part-updated, at a step it
    cannot decide."""
    batch, teachers = keys.shape[1], teacher_streams.shape[0]
    table = num_states * num_actions
    weights, product = np.empty(num_actions), np.empty(num_actions)
    teacher_keys = np.empty(teachers, dtype=np.uint64)
    squared_errors = np.empty(len(live_entries))
    for row in range(batch):
        for e in range(count):
            episode = np.uint64(first + e)
            learner_key = _mix((keys[0, row] ^ episode) + GOLDEN_GAMMA)
            for k in range(teachers):
                teacher_keys[k] = _mix((keys[teacher_streams[k], row] ^ episode) + GOLDEN_GAMMA)
            state, total, taken = start, 0.0, 0
            for step in range(max_moves):
                cell = row * num_states + state
                u_explore, u_pick = _uniform(learner_key, 2 * step), _uniform(learner_key, 2 * step + 1)
                if u_explore < theta:
                    action = min(int(u_pick * num_actions), num_actions - 1)
                else:
                    action = _shaped_pick(acting_q, f_stack, gates, fallback_f, row, cell * num_actions,
                                          num_actions, tau, confidence, logit, u_pick, ambiguity, weights,
                                          product)
                    if action < 0:
                        return False
                entry, move = cell * num_actions + action, state * num_actions + action
                for k in range(teachers):
                    if _uniform(teacher_keys[k], 2 * step) < feedback_p[k, e]:
                        good = _uniform(teacher_keys[k], 2 * step + 1) < positive[k, move]
                        f_stack[feedback_rows[k], entry] += 1.0 if good else -1.0
                        counts[count_rows[k], row] += 1
                after = next_state[move]
                next_cell, step_reward, future = row * num_states + after, reward[move], bootstrap[after]
                for n in range(q_stack.shape[0]):
                    best = q_stack[n, next_cell * num_actions]
                    for a in range(1, num_actions):
                        best = max(best, q_stack[n, next_cell * num_actions + a])
                    current = q_stack[n, entry]
                    target = step_reward + future * best
                    q_stack[n, entry] = current + learning_rate * (target - current)
                if records and learning_rate != 0:
                    seen_next[entry], seen_reward[entry], seen_bootstrap[entry] = next_cell, step_reward, future
                total += step_reward
                taken += 1
                if not continues[after]:
                    break
                state = after
            rewards[row, first + e], steps[row, first + e] = total, taken
            for i in range(len(live_entries)):
                error = acting_q[row * table + live_entries[i]] - q_star_live[i]
                squared_errors[i] = error * error
            q_diff[row, first + e] = _pairwise_sum(squared_errors, 0, len(live_entries)) / len(live_entries)
    return True


def run_condition_compiled(config: Config, condition_name: str, trial_ids: Sequence[int], episodes: int, seed: int,
                           progress: Any = None) -> ConditionResult | None:
    """run_condition() without an observer, its episodes run by run_episodes(); None when a step could not
    be decided (the caller then runs the numpy path)."""
    run = batch_run(config, config.conditions[condition_name], tuple(trial_ids), seed, episodes)
    grid, gamma, max_moves, params = run.grid, config.shared.gamma, run.max_moves, run.params
    learner, models, streams, batch = run.learner, run.models, run.streams, len(trial_ids)
    logit = float(np.log(params.confidence) - np.log1p(-params.confidence)) if 0 < params.confidence < 1 else 0.0
    world = dict(next_state=grid.next_state.ravel(), reward=grid.reward.ravel(),
                 bootstrap=gamma * ~grid.terminal, continues=~grid.terminal, start=grid.start,
                 num_states=grid.num_states, num_actions=grid.num_actions, max_moves=max_moves, theta=params.theta,
                 tau=params.tau, confidence=params.confidence, logit=logit, learning_rate=params.learning_rate,
                 ambiguity=AMBIGUITY)
    live = ~grid.terminal
    world.update(live_entries=np.flatnonzero(np.repeat(live, grid.num_actions)), q_star_live=run.q_star[live].ravel())
    rewards, q_diff = np.zeros((batch, episodes)), np.zeros((batch, episodes))
    steps = np.zeros((batch, episodes), dtype=np.int64)
    table = grid.num_states * grid.num_actions
    episode = 0
    while episode < episodes:
        learner.begin_episode(episode)
        stop = segment_end(learner, episode, episodes)
        present = learner.present_teachers()
        done = run_episodes(
            episode, stop - episode, streams.keys,
            np.array([streams.names.index(t) for t in present], dtype=np.int64),
            np.array([[models[t].feedback_probability(e) for e in range(episode, stop)] for t in present]
                     ).reshape(len(present), stop - episode),
            np.array([models[t].positive_probability.ravel() for t in present]).reshape(len(present), table),
            **learner.flat_tables().arguments(), **world, rewards=rewards, steps=steps, q_diff=q_diff)
        if not done:
            return None
        if stop - 1 > episode:
            learner.begin_episode(stop - 1)
        if progress is not None:
            progress.update(stop - episode)
        episode = stop
    return ConditionResult(condition_name, tuple(trial_ids), rewards, q_diff, steps)


def segment_end(learner: Learner, episode: int, episodes: int) -> int:
    """The end of the episodes one kernel call runs from `episode`: the next teacher event, or the next
    episode when `present_weight: gate` re-judges teachers every episode."""
    if learner.params.present_weight == "gate" and learner.params.algorithm == "dm_taps":
        return episode + 1
    due = [event[0] for event in learner.pending]
    return min([episodes, *due])

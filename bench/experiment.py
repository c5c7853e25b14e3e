"""Benchmark of the headless runner: env-steps/s of the batched runner (all trials of a condition at once)
against two per-step, per-trial loops of the same algorithm, measured in the same run on the same random
blocks (so they play the same episodes, which is checked): the same runner given one trial at a time
(its ratio is printed last; this is the runner's code, not the live nodes') and a hand-written scalar
Python loop. Also the wall time of the full Figure 2 reproduction (three panels, 40 trials).

Usage: .venv/bin/python bench/experiment.py [--config FILE] [--reference-trials N] [--skip-panels]"""
import argparse
import contextlib
import io
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mtaps_ros.core.config import config_dir, load_config
from mtaps_ros.core.experiment import LEARNER_STREAM, run_condition, teacher_schedule
from mtaps_ros.core.rng import episode_uniforms
from mtaps_ros.core.teachers import TeacherModel

EXPERIMENTS = config_dir() / "experiments"


def feedback_probability(delta, confidence):
    """pi_F of one (s, a), written out."""
    if confidence >= 1.0:
        return 1.0 if delta > 0 else 0.0 if delta < 0 else 0.5
    if confidence <= 0.0:
        return 0.0 if delta > 0 else 1.0 if delta < 0 else 0.5
    x = delta * (math.log(confidence) - math.log1p(-confidence))
    if x >= 0:
        return 1.0 / (1.0 + math.exp(-x))
    return math.exp(x) / (1.0 + math.exp(x))


def pick_action(q_row, feedback_rows, params, u_explore, u_pick):
    """Boltzmann x prod pi_F, normalised, theta-exploration: one step, one trial, plain Python."""
    num_actions = len(q_row)
    if u_explore < params.theta:
        return min(int(u_pick * num_actions), num_actions - 1)
    top = max(q_row)
    pi_r = [math.exp((q - top) / params.tau) for q in q_row]
    total = sum(pi_r)
    pi_r = [p / total for p in pi_r]
    product = list(pi_r)
    for row in feedback_rows:
        product = [p * feedback_probability(d, params.confidence) for p, d in zip(product, row)]
    total = sum(product)
    pi = [p / total for p in product] if total > 0 else pi_r
    cumulative = 0.0
    for action, p in enumerate(pi):
        cumulative += p
        if cumulative > u_pick:
            return action
    return num_actions - 1


def scalar_tables(config, condition):
    """The grid and teacher tables as nested lists, made once per condition like the runner makes them."""
    grid, gamma = config.load_grid(), config.shared.gamma
    positive = {tid: TeacherModel(config.teachers[tid], grid, gamma).positive_probability.tolist()
                for tid in condition.teachers}
    return grid, grid.next_state.tolist(), grid.reward.tolist(), grid.terminal.tolist(), positive


def reference_trial(config, condition, tables, trial, episodes, seed):
    """One trial of one condition, step by step in plain Python: (rewards per episode, moves per episode)."""
    grid, next_state, reward, terminal, positive = tables
    gamma, max_moves, params = config.shared.gamma, config.shared.max_moves, condition.learner
    zeros = lambda: [[0.0] * grid.num_actions for _ in range(grid.num_states)]  # noqa: E731
    q_global, f_global = zeros(), zeros()
    present = []  # [teacher_id, Q_n, F_n] in order of arrival
    events = []
    for teacher_id, join, leave in teacher_schedule(config, condition, episodes):
        events.append((join, "arrive", teacher_id))
        if leave > join:
            events.append((leave, "leave", teacher_id))
    events.sort(key=lambda event: event[0])
    rewards, moves = [], []
    for episode in range(episodes):
        for _, kind, teacher_id in [event for event in events if event[0] == episode]:
            if kind == "arrive":
                present.append([teacher_id, *arrival_tables(params, q_global, f_global, zeros)])
            else:
                slot = next(s for s in present if s[0] == teacher_id)
                present.remove(slot)
                merge_departure(params, q_global, f_global, slot[1], slot[2])
        learner_u = episode_uniforms(seed, trial, LEARNER_STREAM, episode, (max_moves, 2)).tolist()
        teacher_u = {s[0]: episode_uniforms(seed, trial, s[0], episode, (max_moves, 2)).tolist() for s in present}
        likelihood = {s[0]: config.teachers[s[0]].likelihood * config.teachers[s[0]].decay ** episode
                      for s in present}
        state, total, step = grid.start, 0.0, 0
        for step in range(max_moves):
            q_act = present[-1][1] if present else q_global
            f_rows = [f_global[state]] if params.algorithm == "plain" or not present else [s[2][state] for s in present]
            action = pick_action(q_act[state], f_rows, params, *learner_u[step])
            for teacher_id, _, f_n in present:
                u_give, u_sign = teacher_u[teacher_id][step]
                if u_give < likelihood[teacher_id]:
                    table = f_global if params.algorithm == "plain" else f_n
                    table[state][action] += 1.0 if u_sign < positive[teacher_id][state][action] else -1.0
            nxt, r = next_state[state][action], reward[state][action]
            done = terminal[nxt]
            tables = {id(s[1]): s[1] for s in present} or {id(q_global): q_global}
            for q in tables.values():
                target = r + (0.0 if done else gamma * max(q[nxt]))
                q[state][action] += params.learning_rate * (target - q[state][action])
            total += r
            state = nxt
            if done:
                break
        rewards.append(total)
        moves.append(step + 1)
    return rewards, moves


def arrival_tables(params, q_global, f_global, zeros):
    """(Q_n, F_n) of an arriving teacher (plain: the global tables themselves)."""
    if params.algorithm == "plain":
        return q_global, f_global
    q = q_global if params.q_init == "shared" else [list(row) for row in q_global]
    f = zeros() if params.f_init == "fresh" else [list(row) for row in f_global]
    return q, f


def merge_departure(params, q_global, f_global, q_n, f_n):
    """w_n, UPDATEQ and UPDATEF of a departing teacher, cell by cell."""
    if params.algorithm == "plain":
        return
    agreement = magnitude = 0.0
    for q_row, f_row in zip(q_n, f_n):
        mean = sum(q_row) / len(q_row)
        for q, f in zip(q_row, f_row):
            agreement += f * ((q > mean) - (q < mean))
            magnitude += abs(f)
    weight = agreement / magnitude if magnitude > 0 else 0.0
    for s, (q_row, f_row) in enumerate(zip(q_n, f_n)):
        for a, (q, f) in enumerate(zip(q_row, f_row)):
            if q_n is not q_global:
                g = q_global[s][a]
                merged = (min(g, q) if g < 0 and q < 0 else max(g, q)) if params.update_q == "minmax" else q
                q_global[s][a] = merged
            f_global[s][a] = f if params.update_f == "identity" else f_global[s][a] + max(weight, 0.0) * f


def measure(config, trials, reference_trials, episodes, seed):
    """env-steps/s of the runner, the batch-of-one loop and the scalar loop, and how many of the
    reference trial-episodes had exactly the runner's reward (both references)."""
    steps = {"runner": 0, "batch_of_one": 0, "scalar": 0}
    seconds = dict.fromkeys(steps, 0.0)
    agree = compared = 0
    for name, condition in config.conditions.items():
        start = time.perf_counter()
        result = run_condition(config, name, trial_ids=range(trials), episodes=episodes, seed=seed)
        seconds["runner"] += time.perf_counter() - start
        steps["runner"] += int(result.steps.sum())
        start = time.perf_counter()
        for trial in range(reference_trials):
            alone = run_condition(config, name, trial_ids=[trial], episodes=episodes, seed=seed)
            steps["batch_of_one"] += int(alone.steps.sum())
            agree += int(np.sum(alone.rewards[0] == result.rewards[trial]))
        seconds["batch_of_one"] += time.perf_counter() - start
        start = time.perf_counter()
        tables = scalar_tables(config, condition)
        for trial in range(reference_trials):
            rewards, moves = reference_trial(config, condition, tables, trial, episodes, seed)
            steps["scalar"] += sum(moves)
            agree += int(np.sum(np.isclose(rewards, result.rewards[trial])))
        seconds["scalar"] += time.perf_counter() - start
        compared += 2 * reference_trials * episodes
    return {key: steps[key] / seconds[key] for key in steps}, agree, compared


def time_runner(config, trials):
    """env-steps/s of the runner over every condition with `trials` trials: how it scales with the batch."""
    steps, start = 0, time.perf_counter()
    for name in config.conditions:
        steps += int(run_condition(config, name, trial_ids=range(trials)).steps.sum())
    return steps / (time.perf_counter() - start)


def time_panels(panels):
    """Wall time of `mtaps experiment` on each panel at full size (--jobs 2), in this process."""
    from mtaps_ros.cli import experiment as experiment_cli
    parser = argparse.ArgumentParser()
    experiment_cli.configure(parser)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as out, contextlib.redirect_stdout(io.StringIO()):
        for panel in panels:
            args = parser.parse_args([str(EXPERIMENTS / f"{panel}.yaml"), "--out", f"{out}/{panel}", "--jobs", "2",
                                      "--quiet"])
            if experiment_cli.run(args) != 0:
                raise SystemExit(f"panel {panel} failed")
    return time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", type=Path, default=EXPERIMENTS / "fig2a.yaml", help="experiment to measure")
    parser.add_argument("--reference-trials", type=int, default=4, help="trials the slow reference runs")
    parser.add_argument("--wide-trials", type=int, default=400, help="a larger batch, to show the scaling")
    parser.add_argument("--skip-panels", action="store_true", help="do not time the three Figure 2 panels")
    args = parser.parse_args(argv)
    config = load_config(args.config)
    wide = time_runner(config, args.wide_trials)
    rates, agree, compared = measure(config, config.trials, args.reference_trials, config.episodes,
                                     config.shared.seed)
    print(f"config: {args.config} ({config.trials} trials x {config.episodes} episodes x "
          f"{len(config.conditions)} conditions; references: the first {args.reference_trials} trials)")
    print(f"references and runner agree on {agree}/{compared} episode rewards")
    if not args.skip_panels:
        print(f"full reproduction fig2a+fig2b+fig2c (40 trials, --jobs 2): {time_panels(('fig2a', 'fig2b', 'fig2c')):.1f} s")
    print(f"runner (batched over trials):       {rates['runner']:10,.0f} env-steps/s")
    print(f"{f'runner with {args.wide_trials} trials:':36}{wide:10,.0f} env-steps/s")
    print(f"scalar Python loop, per trial:      {rates['scalar']:10,.0f} env-steps/s")
    print(f"runner, one trial at a time:       {rates['batch_of_one']:10,.0f} env-steps/s")
    print(f"ratio runner/scalar loop: {rates['runner'] / rates['scalar']:.1f}x")
    print(f"ratio runner/runner one trial at a time: {rates['runner'] / rates['batch_of_one']:.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The headless runner of Figure 2: every condition over N trials at once (one batched Learner), the
teacher schedule from the config, summary statistics, curves and the figure.

The live learner is a batch of one of the same Learner, and both draw from core.rng's stateless blocks,
so trial k of a batch equals a run of trial k alone, step for step."""
import csv
import json
from dataclasses import asdict, dataclass

import numpy as np

from mtaps_ros.core.config import scaled_schedule
from mtaps_ros.core.gridworld import q_difference, true_q
from mtaps_ros.core.learner import ARRIVE, LEARNER_STREAM, LEAVE, Learner
from mtaps_ros.core.policy import exploration, greedy_pick
from mtaps_ros.core.rng import UniformStreams
from mtaps_ros.core.teachers import TeacherModel

CONDITION_ORDER = ("dm_taps", "single", "naive")
DRAW_STEPS = 8
Q_DIFF_EPISODES = 20  # episodes' acting Q kept to measure at once (q_difference of a table is batch-independent)


@dataclass
class ConditionResult:
    """Per trial and episode: the episode's total reward, its moves, and the Q-difference at its end."""
    name: str
    trial_ids: tuple
    rewards: np.ndarray  # (trials, episodes)
    q_diff: np.ndarray  # (trials, episodes)
    steps: np.ndarray  # (trials, episodes) int


def teacher_schedule(config, condition, episodes):
    """[(teacher_id, join_episode, leave_episode)] of a condition, scaled to `episodes`."""
    return [(teacher_id, *scaled_schedule(config.teachers[teacher_id], episodes, config.episodes))
            for teacher_id in condition.teachers]


def switch_episode(config, episodes):
    """The episode at which the teachers switch: the earliest join after episode 0 of any condition."""
    joins = [join for condition in config.conditions.values()
             for _, join, _ in teacher_schedule(config, condition, episodes) if join > 0]
    return min(joins) if joins else episodes // 2


def run_condition(config, condition_name, trial_ids=None, episodes=None, seed=None, observer=None,
                  progress=None, backend="numpy"):
    """Run one condition over `trial_ids` (default: range(config.trials)) as one batch.

    `observer` gets the calls of docs/DESIGN.md (env_info, teacher_event, action, feedback, transition,
    learner_status) with each call's trial id; `progress` is an optional tqdm bar advanced per episode.
    `backend`: one of BACKENDS (see use_compiled_backend)."""
    trial_ids = tuple(range(config.trials) if trial_ids is None else trial_ids)
    episodes = config.episodes if episodes is None else episodes
    seed = config.shared.seed if seed is None else seed
    if use_compiled_backend(backend, observer):
        from mtaps_ros.core.kernel import run_condition_compiled
        result = run_condition_compiled(config, condition_name, trial_ids, episodes, seed, progress)
        if result is not None:
            return result
        if progress is not None:
            progress.reset()
    condition = config.conditions[condition_name]
    grid, gamma, max_moves = config.load_grid(), config.shared.gamma, config.shared.max_moves
    q_star = true_q(grid, gamma)
    batch = len(trial_ids)
    learner = Learner(grid.num_states, grid.num_actions, condition.learner, batch=batch)
    models = {teacher_id: TeacherModel(config.teachers[teacher_id], grid, gamma) for teacher_id in condition.teachers}
    schedule = teacher_schedule(config, condition, episodes)
    for teacher_id, join, leave in schedule:
        learner.arrive(teacher_id, join, leave)
    if observer is not None:
        for trial in trial_ids:
            observer.env_info(trial, grid, gamma, q_star)
    rewards = np.zeros((batch, episodes))
    q_diff = np.zeros((batch, episodes))
    steps = np.zeros((batch, episodes), dtype=np.int64)
    # The loop works on the learner's flat indices: cell b * S + s, entry (b * S + s) * A + a. The grid's
    # and teachers' tables are tiled over the batch to be indexed the same way, one take per lookup.
    num_actions, params = grid.num_actions, condition.learner
    cell_offsets = np.arange(batch) * grid.num_states
    next_cell_of = np.add.outer(cell_offsets, grid.next_state.ravel()).ravel()
    reward_of = np.tile(grid.reward.ravel(), batch)
    bootstrap_of, continues_of = np.tile(gamma * ~grid.terminal, batch), np.tile(~grid.terminal, batch)
    positive_of = {teacher_id: np.tile(model.positive_probability.ravel(), batch)
                   for teacher_id, model in models.items()}
    start_cells = cell_offsets + grid.start
    q_history = np.empty((min(episodes, Q_DIFF_EPISODES), batch, grid.num_states, num_actions))
    streams = UniformStreams(seed, trial_ids, (LEARNER_STREAM, *condition.teachers), (max_moves, 2))
    for episode in range(episodes):
        learner.begin_episode(episode)
        if observer is not None:
            report_teacher_events(observer, trial_ids, schedule, models, episode)
        present = learner.present_teachers()
        cells = start_cells
        active = np.ones(batch, dtype=bool)
        episode_rewards = np.zeros(batch)
        episode_steps = np.zeros(batch, dtype=np.int64)
        draws = step_draws(streams, models, present, episode, max_moves, params.theta, num_actions)
        for step, (explores, random_actions, u_pick, teacher_draws) in zip(range(max_moves), draws):
            actions = np.where(explores, random_actions, greedy_pick(learner.policy_at(cells), u_pick))
            entries = cells * num_actions + actions
            feedback = {}
            for teacher_id, plus, minus, u_sign in teacher_draws:
                values = np.where(u_sign < positive_of[teacher_id].take(entries), plus, minus)
                values *= active
                learner.apply_feedback_at(teacher_id, entries, values)
                feedback[teacher_id] = values
            next_cells = next_cell_of.take(entries)
            step_rewards = reward_of.take(entries)
            learner.apply_transition_at(entries, step_rewards, bootstrap_of.take(next_cells), next_cells,
                                        params.learning_rate * active)
            np.add(episode_rewards, step_rewards, out=episode_rewards, where=active)
            episode_steps += active
            if observer is not None:
                states, next_states = cells - cell_offsets, next_cells - cell_offsets
                report_step(observer, trial_ids, episode, step, present, active, states, actions, feedback,
                            step_rewards, next_states, grid.terminal.take(next_states), step == max_moves - 1)
            active &= continues_of.take(next_cells)
            cells = np.where(active, next_cells, cells)
            if not active.any():
                break
        rewards[:, episode] = episode_rewards
        steps[:, episode] = episode_steps
        q_history[episode % len(q_history)] = learner.acting_q()
        if episode % len(q_history) == len(q_history) - 1 or episode == episodes - 1:
            first = episode - episode % len(q_history)
            q_diff[:, first:episode + 1] = q_difference(q_history[:episode + 1 - first], q_star, grid).T
        if observer is not None:
            for row, trial in enumerate(trial_ids):
                observer.learner_status(trial, episode, learner.status(row))
        if progress is not None:
            progress.update(1)
    return ConditionResult(condition_name, trial_ids, rewards, q_diff, steps)


# --- backend dispatch (core/kernel.py is the compiled backend; this module's loop is its reference) -------
BACKENDS = ("numpy", "numba")


def use_compiled_backend(backend, observer):
    """Whether run_condition() runs on core/kernel.py: `numba` without an observer (an observer needs every
    step's calls). Its results are the numpy path's, bit for bit; a condition the kernel cannot decide
    (core/kernel.py's docstring) is run again here."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, not {backend!r}")
    return backend == "numba" and observer is None
# --- end of backend dispatch -----------------------------------------------------------------------------


def step_draws(streams, models, present, episode, max_moves, theta, num_actions):
    """Per step of `episode`: (explores, uniform action, u_pick, [(teacher_id, +1 where feedback is given else
    0, its negative, u_sign)] of the present teachers), all (B,). Drawn DRAW_STEPS steps at a time: most
    episodes end long before max_moves, and drawing every step was a tenth of the runner's time."""
    keys = streams.episode_keys(episode)
    for start in range(0, max_moves, DRAW_STEPS):
        stop = min(start + DRAW_STEPS, max_moves)
        planes = dict(zip(streams.names, by_step(streams.rows(keys, start, stop))))
        u_explore, u_pick = planes[LEARNER_STREAM]
        explores, random_actions = exploration(theta, u_explore, u_pick, num_actions)
        teachers = []
        for teacher_id in present:
            u_give, u_sign = planes[teacher_id]
            given = models[teacher_id].gives(episode, u_give).astype(np.int8)
            teachers.append((teacher_id, given, -given, u_sign))
        for row in range(stop - start):
            yield (explores[row], random_actions[row], u_pick[row],
                   [(teacher_id, plus[row], minus[row], signs[row]) for teacher_id, plus, minus, signs in teachers])


def by_step(uniforms):
    """Streams' (B, steps, 2) blocks as each stream's two (steps, B) planes, contiguous per step."""
    return np.ascontiguousarray(uniforms.transpose(0, 3, 2, 1))


def report_teacher_events(observer, trial_ids, schedule, models, episode):
    """The TeacherEvents that take effect at the start of `episode`, for every trial."""
    for teacher_id, join, leave in schedule:
        for trial in trial_ids:
            if join == episode:
                observer.teacher_event(trial, teacher_id, ARRIVE, join, max(leave, 0), models[teacher_id].describe())
            if leave == episode:
                observer.teacher_event(trial, teacher_id, LEAVE, leave, 0, "")


def report_step(observer, trial_ids, episode, step, present, active, states, actions, feedback, rewards,
                next_states, done, last_step):
    """One step's Action, Feedback (ABSTAIN included) and Transition for the trials still running."""
    for row in np.flatnonzero(active):
        trial, state, action = trial_ids[row], int(states[row]), int(actions[row])
        observer.action(trial, episode, step, state, action, list(present))
        for teacher_id, values in feedback.items():
            observer.feedback(trial, teacher_id, episode, step, state, action, int(values[row]))
        observer.transition(trial, episode, step, state, action, float(rewards[row]), int(next_states[row]),
                            bool(done[row]), bool(last_step and not done[row]), list(present))


def switch_dip(rewards, switch, window):
    """Per trial: mean reward over the `window` episodes before `switch` minus the mean over the `window`
    episodes from `switch` on. Positive means reward dropped when the teachers switched."""
    window = max(1, min(window, switch, rewards.shape[1] - switch))
    return rewards[:, switch - window:switch].mean(axis=1) - rewards[:, switch:switch + window].mean(axis=1)


def summarize(result, switch, window):
    """The summary.json entry of one condition (std over trials; sem = std / sqrt(trials))."""
    cumulative = result.rewards.sum(axis=1)
    final = result.q_diff[:, -1]
    dip = switch_dip(result.rewards, switch, window)
    sem = 1.0 / np.sqrt(len(result.trial_ids))
    return {
        "final_q_diff_mean": float(final.mean()), "final_q_diff_std": float(final.std()),
        "final_q_diff_sem": float(final.std() * sem),
        "cumulative_reward_mean": float(cumulative.mean()), "cumulative_reward_std": float(cumulative.std()),
        "cumulative_reward_sem": float(cumulative.std() * sem),
        "switch_dip_mean": float(dip.mean()), "switch_dip_std": float(dip.std()),
        "switch_dip_sem": float(dip.std() * sem),
    }


def dip_window(episodes):
    """Episodes on each side of the switch that switch_dip compares: a tenth of the run, at least one."""
    return max(1, episodes // 10)


def summary_document(config, results, episodes, seed):
    """summary.json: per condition statistics and the config they came from."""
    switch = switch_episode(config, episodes)
    window = dip_window(episodes)
    return {
        "conditions": {result.name: summarize(result, switch, window) for result in results},
        "config": {
            "source": config.source, "map": config.shared.map, "gamma": config.shared.gamma,
            "max_moves": config.shared.max_moves, "move_cost_on_terminal": config.move_cost_on_terminal,
            "seed": seed, "trials": len(results[0].trial_ids),
            "episodes": episodes, "switch_episode": switch, "switch_window": window,
            "conditions": {name: {"teachers": list(c.teachers), **asdict(c.learner)}
                           for name, c in config.conditions.items()},
            "teachers": {tid: {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(t).items()}
                         for tid, t in config.teachers.items()},
        },
    }


def write_summary(path, document):
    path.write_text(json.dumps(document, indent=2) + "\n")


def write_curves(path, results):
    """curves.csv: per condition and episode, mean and std over trials of the reward and the Q-difference."""
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["condition", "episode", "reward_mean", "reward_std", "q_diff_mean", "q_diff_std"])
        for result in results:
            stats = (result.rewards.mean(0), result.rewards.std(0), result.q_diff.mean(0), result.q_diff.std(0))
            for episode, row in enumerate(zip(*stats)):
                writer.writerow([result.name, episode, *(f"{value:.6g}" for value in row)])


def panel_title(config, names, trials):
    """Figure 2's caption line: map, theta, and the teachers' L and A (of the first condition)."""
    condition = config.conditions[names[0]]
    teacher = config.teachers[condition.teachers[0]] if condition.teachers else None
    teaching = f", L={teacher.likelihood:g}, A={teacher.accuracy:g}" if teacher else ""
    return f"{config.shared.map}: theta={condition.learner.theta:g}{teaching}, {trials} trials"


def write_figure(path, results, title):
    """Figure 2's layout for one panel: average reward on top, Q-difference below, std bands."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (top, bottom) = plt.subplots(2, 1, figsize=(4.2, 5.6), sharex=True)
    for result in sorted(results, key=lambda r: CONDITION_ORDER.index(r.name) if r.name in CONDITION_ORDER else 9):
        episodes = np.arange(result.rewards.shape[1])
        for axis, values in ((top, result.rewards), (bottom, result.q_diff)):
            mean, std = values.mean(0), values.std(0)
            (line,) = axis.plot(episodes, mean, label=result.name.replace("dm_taps", "DM-TAPS"), linewidth=1.2)
            axis.fill_between(episodes, mean - std, mean + std, color=line.get_color(), alpha=0.15, linewidth=0)
    top.set_ylabel("Average reward")
    bottom.set_ylabel("Average Q-table difference")
    bottom.set_xlabel("Episodes")
    top.legend(fontsize=8)
    top.set_title(title, fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)

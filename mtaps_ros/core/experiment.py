"""The headless runner of Figure 2: every condition over N trials at once (one batched Learner) with the
teacher schedule from the config. Statistics are core.metrics', the files core.reports'.

The live learner is a batch of one of the same Learner, env_node steps with the same core.gridworld.env_step
and the oracles answer with the same core.teachers.answer, and all draw from core.rng's stateless blocks, so
trial k of a batch equals a run of trial k alone, and a lockstep live session, step for step."""
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mtaps_ros.core.config import Condition, Config, scaled_schedule
from mtaps_ros.core.gridworld import BatchedGrid, GridMap, env_step, q_difference, true_q
from mtaps_ros.core.learner import ARRIVE, LEARNER_STREAM, LEAVE, Learner, LearnerParams
from mtaps_ros.core.policy import exploration, greedy_pick
from mtaps_ros.core.rng import UniformStreams
from mtaps_ros.core.teachers import TeacherModel, answer

DRAW_STEPS = 8
Q_DIFF_EPISODES = 20  # episodes' acting Q kept to measure at once (q_difference of a table is batch-independent)

Schedule = list[tuple[str, int, int]]   # (teacher_id, join_episode, leave_episode)
TeacherDraw = tuple[str, np.ndarray, np.ndarray, np.ndarray]   # (teacher_id, plus, minus, u_sign)


@dataclass
class ConditionResult:
    """Per trial and episode: the episode's total reward, its moves, and the Q-difference at its end."""
    name: str
    trial_ids: tuple
    rewards: np.ndarray  # (trials, episodes)
    q_diff: np.ndarray  # (trials, episodes)
    steps: np.ndarray  # (trials, episodes) int


@dataclass
class BatchRun:
    """One condition's batch, set up once: the learner, the grid and teacher tables tiled over the trials
    (indexed by the learner's flat cells and entries, one take per lookup) and the random streams."""
    trial_ids: tuple
    grid: GridMap
    env: BatchedGrid
    learner: Learner
    params: LearnerParams
    models: dict[str, TeacherModel]
    positive_of: dict[str, np.ndarray]    # teacher id -> P(positive | cell, action), flat
    bootstrap_of: np.ndarray              # gamma * (1 - done) of each cell
    streams: UniformStreams
    max_moves: int
    schedule: Schedule                    # the teachers' arrivals and departures, scheduled on the learner
    q_star: np.ndarray                    # the true Q the Q-differences are measured against


def teacher_schedule(config: Config, condition: Condition, episodes: int) -> Schedule:
    """[(teacher_id, join_episode, leave_episode)] of a condition, scaled to `episodes`."""
    return [(teacher_id, *scaled_schedule(config.teachers[teacher_id], episodes, config.episodes))
            for teacher_id in condition.teachers]


def batch_run(config: Config, condition: Condition, trial_ids: tuple, seed: int, episodes: int) -> BatchRun:
    """The batch of `condition` over `trial_ids` for `episodes`, before its first episode, its teachers'
    arrivals and departures scheduled: the one set-up of both backends (run_episode's numpy loop, and
    core/kernel.py's compiled one)."""
    grid, gamma, max_moves = config.load_grid(), config.shared.gamma, config.shared.max_moves
    env = BatchedGrid(grid, len(trial_ids))
    models = {teacher_id: TeacherModel(config.teachers[teacher_id], grid, gamma) for teacher_id in condition.teachers}
    run = BatchRun(
        trial_ids=trial_ids, grid=grid, env=env, params=condition.learner, models=models, max_moves=max_moves,
        learner=Learner(grid.num_states, grid.num_actions, condition.learner, batch=len(trial_ids)),
        positive_of={teacher_id: env.tiled(model.positive_probability) for teacher_id, model in models.items()},
        bootstrap_of=env.tiled(gamma * ~grid.terminal),
        streams=UniformStreams(seed, trial_ids, (LEARNER_STREAM, *condition.teachers), (max_moves, 2)),
        schedule=teacher_schedule(config, condition, episodes), q_star=true_q(grid, gamma))
    for teacher_id, join, leave in run.schedule:
        run.learner.arrive(teacher_id, join, leave)
    return run


def run_condition(config: Config, condition_name: str, trial_ids: Iterable[int] | None = None,
                  episodes: int | None = None, seed: int | None = None, observer: Any = None,
                  progress: Any = None, backend: str = "numpy") -> ConditionResult:
    """Run one condition over `trial_ids` (default: range(config.trials)) as one batch.

    `observer` gets the calls of docs/DESIGN.md (env_info, teacher_event, action, feedback, transition,
    learner_status) with each call's trial id; `progress` is an optional tqdm bar advanced per episode.
    `backend`: one of BACKENDS (see use_compiled_backend)."""
    trial_ids = tuple(range(config.trials) if trial_ids is None else trial_ids)
    episodes = config.episodes if episodes is None else episodes
    seed = config.shared.seed if seed is None else seed
    if use_compiled_backend(backend, observer):
        from mtaps_ros.core.kernel import run_condition_compiled
        compiled = run_condition_compiled(config, condition_name, trial_ids, episodes, seed, progress)
        if compiled is not None:
            return compiled
        if progress is not None:
            progress.reset()
    run = batch_run(config, config.conditions[condition_name], trial_ids, seed, episodes)
    if observer is not None:
        for trial in trial_ids:
            observer.env_info(trial, run.grid, config.shared.gamma, run.q_star)
    result = ConditionResult(condition_name, trial_ids, np.zeros((len(trial_ids), episodes)),
                             np.zeros((len(trial_ids), episodes)), np.zeros((len(trial_ids), episodes), dtype=np.int64))
    q_history = QDifferences(result.q_diff, run.q_star, run.grid)
    for episode in range(episodes):
        run.learner.begin_episode(episode)
        if observer is not None:
            report_teacher_events(observer, trial_ids, run.schedule, run.models, episode)
        result.rewards[:, episode], result.steps[:, episode] = run_episode(run, episode, observer)
        q_history.add(episode, run.learner.acting_q())
        if observer is not None:
            for row, trial in enumerate(trial_ids):
                observer.learner_status(trial, episode, run.learner.status(row))
        if progress is not None:
            progress.update(1)
    return result


def run_episode(run: BatchRun, episode: int, observer: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """One episode of every trial of the batch, the runner's inner loop: act, the present teachers answer,
    the env steps, the learner learns; trials that ended are masked. Returns each trial's reward and moves."""
    learner, num_actions = run.learner, run.env.num_actions
    present = learner.present_teachers()
    batch = len(run.trial_ids)
    cells: np.ndarray = run.env.start_cells
    active = np.ones(batch, dtype=bool)
    rewards = np.zeros(batch)
    steps = np.zeros(batch, dtype=np.int64)
    draws = step_draws(run.streams, run.models, present, episode, run.max_moves, run.params.theta, num_actions)
    for step, (explores, random_actions, u_pick, teacher_draws) in zip(range(run.max_moves), draws):
        actions = np.where(explores, random_actions, greedy_pick(learner.policy_at(cells), u_pick))
        moved = env_step(run.env, cells, actions, step, run.max_moves)
        feedback = {}
        for teacher_id, plus, minus, u_sign in teacher_draws:
            values = answer(plus, minus, u_sign, run.positive_of[teacher_id].take(moved.entries))
            values *= active
            learner.apply_feedback_at(teacher_id, moved.entries, values)
            feedback[teacher_id] = values
        learner.apply_transition_at(moved.entries, moved.rewards, run.bootstrap_of.take(moved.next_cells),
                                    moved.next_cells, run.params.learning_rate * active)
        np.add(rewards, moved.rewards, out=rewards, where=active)
        steps += active
        if observer is not None:
            report_step(observer, run.trial_ids, episode, step, present, active, run.env.states(cells), actions,
                        feedback, moved.rewards, run.env.states(moved.next_cells), moved.done, moved.truncated)
        active &= ~moved.done
        cells = np.where(active, moved.next_cells, cells)
        if not active.any():
            break
    return rewards, steps


class QDifferences:
    """Fills a (trials, episodes) Q-difference array from each episode's acting Q, measured Q_DIFF_EPISODES
    episodes at a time (one call instead of one an episode)."""

    def __init__(self, q_diff: np.ndarray, q_star: np.ndarray, grid: GridMap):
        self.q_diff, self.q_star, self.grid = q_diff, q_star, grid
        episodes = q_diff.shape[1]
        self.history = np.empty((min(episodes, Q_DIFF_EPISODES), q_diff.shape[0], *q_star.shape))

    def add(self, episode: int, acting_q: np.ndarray) -> None:
        size = len(self.history)
        self.history[episode % size] = acting_q
        if episode % size == size - 1 or episode == self.q_diff.shape[1] - 1:
            first = episode - episode % size
            measured = q_difference(self.history[:episode + 1 - first], self.q_star, self.grid)
            self.q_diff[:, first:episode + 1] = measured.T


# --- backend dispatch (core/kernel.py is the compiled backend; this module's loop is its reference) -------
BACKENDS = ("numpy", "numba")


def use_compiled_backend(backend: str, observer: Any) -> bool:
    """Whether run_condition() runs on core/kernel.py: `numba` without an observer (an observer needs every
    step's calls). Its results are the numpy path's, bit for bit; a condition the kernel cannot decide
    (core/kernel.py's docstring) is run again here."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, not {backend!r}")
    return backend == "numba" and observer is None
# --- end of backend dispatch -----------------------------------------------------------------------------


def step_draws(streams: UniformStreams, models: dict[str, TeacherModel], present: Sequence[str], episode: int,
               max_moves: int, theta: float, num_actions: int
               ) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray, list[TeacherDraw]]]:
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


def by_step(uniforms: np.ndarray) -> np.ndarray:
    """Streams' (B, steps, 2) blocks as each stream's two (steps, B) planes, contiguous per step."""
    return np.ascontiguousarray(uniforms.transpose(0, 3, 2, 1))


def report_teacher_events(observer: Any, trial_ids: Sequence[int], schedule: Schedule,
                          models: dict[str, TeacherModel], episode: int) -> None:
    """The TeacherEvents that take effect at the start of `episode`, for every trial."""
    for teacher_id, join, leave in schedule:
        for trial in trial_ids:
            if join == episode:
                observer.teacher_event(trial, teacher_id, ARRIVE, join, max(leave, 0), models[teacher_id].describe())
            if leave == episode:
                observer.teacher_event(trial, teacher_id, LEAVE, leave, 0, "")


def report_step(observer: Any, trial_ids: Sequence[int], episode: int, step: int, present: Sequence[str],
                active: np.ndarray, states: np.ndarray, actions: np.ndarray, feedback: dict[str, np.ndarray],
                rewards: np.ndarray, next_states: np.ndarray, done: np.ndarray, truncated: np.ndarray) -> None:
    """One step's Action, Feedback (ABSTAIN included) and Transition for the trials still running."""
    for row in np.flatnonzero(active):
        trial, state, action = trial_ids[row], int(states[row]), int(actions[row])
        observer.action(trial, episode, step, state, action, list(present))
        for teacher_id, values in feedback.items():
            observer.feedback(trial, teacher_id, episode, step, state, action, int(values[row]))
        observer.transition(trial, episode, step, state, action, float(rewards[row]), int(next_states[row]),
                            bool(done[row]), bool(truncated[row]), list(present))

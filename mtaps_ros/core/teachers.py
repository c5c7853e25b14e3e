"""Section 4's teacher model: Feedback = F(AE(s, a), T(s), eps), binary, given with probability p.

One model, precomputed per map: P(good | s, a) from the action evaluation AE and the threshold T
(a step for the hard threshold, a sigmoid for the soft one). A step's feedback is given when
u_give < p = likelihood * decay**episode; it is +1 when u_sign < A * good + (1 - A) * (1 - good), else -1.
Stateless given the uniforms, so the live oracle (a batch of one) and the runner share it."""
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
import yaml

from mtaps_ros.core import params as param_table
from mtaps_ros.core.gridworld import GridMap, true_q

MODEL_KEYS = ("model", "prefer", "rows", "likelihood", "accuracy", "threshold", "margin", "temperature",
              "decay")
OPTIMAL_TOLERANCE = 1e-9


_DEFAULT = param_table.defaults("teacher")  # each default written once, in core/params.py


@dataclass(frozen=True)
class TeacherParams:
    """A teacher's parameters; their choices, ranges and meanings are core/params.py's TEACHER rows."""
    model: str = _DEFAULT["model"]
    prefer: str = _DEFAULT["prefer"]
    rows: tuple = _DEFAULT["rows"]
    likelihood: float = _DEFAULT["likelihood"]
    accuracy: float = _DEFAULT["accuracy"]
    threshold: str = _DEFAULT["threshold"]
    margin: float = _DEFAULT["margin"]
    temperature: float = _DEFAULT["temperature"]
    decay: float = _DEFAULT["decay"]
    join_episode: int = _DEFAULT["join_episode"]
    leave_episode: int = _DEFAULT["leave_episode"]


def good_probability(action_evaluation: np.ndarray, threshold: str, margin: float,
                     temperature: float) -> np.ndarray:
    """P(the teacher judges (s, a) good): AE against T(s) = max_a AE - margin, hard or sigmoid."""
    excess = action_evaluation - (action_evaluation.max(axis=1, keepdims=True) - margin)
    if threshold == "hard":
        return (excess >= -OPTIMAL_TOLERANCE).astype(float)
    z = np.clip(excess / temperature, -500, 500)
    return 1.0 / (1.0 + np.exp(-z))


class TeacherModel:
    """A teacher of one map: respond() turns (states, actions, episode, uniforms) into {-1, 0, +1}."""

    def __init__(self, params: TeacherParams, grid: GridMap, gamma: float):
        self.params, self.grid, self.gamma = params, grid, gamma
        self.good = self._good_table()
        self.positive_probability = params.accuracy * self.good + (1 - params.accuracy) * (1 - self.good)

    def _good_table(self) -> np.ndarray:
        p, grid = self.params, self.grid
        if p.model == "random":
            return np.full((grid.num_states, grid.num_actions), 0.5)
        good = good_probability(true_q(grid, self.gamma), p.threshold, p.margin, p.temperature)
        if p.model == "adversarial":
            return 1.0 - good
        if p.model == "biased":
            side_q = true_q(grid.with_goals(grid.goals_on_side(p.prefer)), self.gamma)
            side_good = good_probability(side_q, p.threshold, p.margin, p.temperature)
            rows = np.arange(grid.num_states) // grid.cols
            biased_here = np.ones(grid.num_states, bool) if p.rows is None else np.isin(rows, p.rows)
            good = np.where(biased_here[:, None], side_good, good)
        return good

    def feedback_probability(self, episode: int) -> float:
        """p: the chance of giving feedback at all in `episode` (diminishing returns when decay < 1)."""
        return self.params.likelihood * self.params.decay ** episode

    def respond(self, states: ArrayLike, actions: ArrayLike, episode: int, uniforms: ArrayLike) -> np.ndarray:
        """Feedback values in {-1, 0, +1} (0: no feedback) for arrays of states and actions.

        `uniforms[..., 0]` decides whether to give feedback, `uniforms[..., 1]` its sign."""
        uniforms = np.asarray(uniforms)
        given = self.gives(episode, uniforms[..., 0]).astype(np.int8)
        return answer(given, -given, uniforms[..., 1],
                      self.positive_probability[np.asarray(states), np.asarray(actions)])

    def gives(self, episode: int, u_give: ArrayLike) -> np.ndarray:
        """Whether feedback is given at all, elementwise (the runner decides a whole episode's at once)."""
        return np.asarray(u_give) < self.feedback_probability(episode)

    def describe(self) -> str:
        """The model as YAML (TeacherEvent.description); core.config.teacher_from_description() loads it back."""
        fields = asdict(self.params)
        fields["rows"] = None if self.params.rows is None else list(self.params.rows)
        return yaml.safe_dump({key: fields[key] for key in MODEL_KEYS if fields[key] is not None},
                              sort_keys=False)


def answer(plus: np.ndarray, minus: np.ndarray, u_sign: np.ndarray, positive_probability: np.ndarray) -> np.ndarray:
    """The teacher's answer, its one definition: `plus` where u_sign < P(positive | s, a), else `minus`.

    `plus` is int8, 1 where feedback is given and 0 where not, `minus` its negative: respond() makes them per
    call, the headless runner for a whole episode at once."""
    return np.where(u_sign < positive_probability, plus, minus)


def teacher_params(values: Mapping[str, Any]) -> TeacherParams:
    """TeacherParams from a dict of teacher keys (unknown keys are ignored: node sections hold more)."""
    known = {key: values[key] for key in param_table.group("teacher") if key in values}
    if known.get("rows") is not None:
        known["rows"] = tuple(int(r) for r in known["rows"])
    return TeacherParams(**known)

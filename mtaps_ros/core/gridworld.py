"""Deterministic grid worlds of the paper (Fig. 1) as vectorisable tables, their true Q, and the Q-difference.

A map file is YAML with a `grid` block of equal-length rows over the characters of CELL_KINDS:
`S` start, `G` goal (flag), `H` hole, `.` free. State `s = row * cols + col`; actions 0 up, 1 right,
2 down, 3 left; moving off the grid stays in place. Rewards: +1 into a goal, -1 into a hole (both end
the episode), -0.5 otherwise; with `move_cost_on_terminal` the move into a goal or hole costs its -0.5 too
(+0.5 and -1.5), the other reading of the paper's "-.5 for every action taken"."""
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
import yaml

START, GOAL, HOLE, FREE = "S", "G", "H", "."
CELL_KINDS = {START: "start", GOAL: "goal", HOLE: "hole", FREE: "free"}
MOVES = ((-1, 0), (0, 1), (1, 0), (0, -1))
NUM_ACTIONS = len(MOVES)
GOAL_REWARD, HOLE_REWARD, STEP_REWARD = 1.0, -1.0, -0.5


class MapError(ValueError):
    """A map file or text that cannot be a grid world; the message names the source and the problem."""


@dataclass(frozen=True, eq=False)
class GridMap:
    """One grid world: its cells and the transition tables every learner and teacher indexes."""
    name: str
    cells: tuple  # rows of characters
    source: str = "<text>"
    move_cost_on_terminal: bool = False
    next_state: np.ndarray = field(init=False, repr=False)  # (S, A) int
    reward: np.ndarray = field(init=False, repr=False)  # (S, A) float
    terminal: np.ndarray = field(init=False, repr=False)  # (S,) bool: goals and holes

    def __post_init__(self) -> None:
        rows, cols = self.rows, self.cols
        next_state = np.empty((rows * cols, NUM_ACTIONS), dtype=np.int64)
        for row in range(rows):
            for col in range(cols):
                for action, (d_row, d_col) in enumerate(MOVES):
                    to_row = min(max(row + d_row, 0), rows - 1)
                    to_col = min(max(col + d_col, 0), cols - 1)
                    next_state[row * cols + col, action] = to_row * cols + to_col
        kinds = np.array([c for line in self.cells for c in line])
        terminal = (kinds == GOAL) | (kinds == HOLE)
        cell_reward = np.where(kinds == GOAL, GOAL_REWARD, np.where(kinds == HOLE, HOLE_REWARD, STEP_REWARD))
        if self.move_cost_on_terminal:
            cell_reward = np.where(terminal, cell_reward + STEP_REWARD, cell_reward)
        reward = cell_reward[next_state]
        # A terminal state has no future: it loops on itself with no reward (never reached by a learner).
        next_state[terminal] = np.flatnonzero(terminal)[:, None]
        reward[terminal] = 0.0
        for name, value in (("next_state", next_state), ("reward", reward), ("terminal", terminal)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def rows(self) -> int:
        return len(self.cells)

    @property
    def cols(self) -> int:
        return len(self.cells[0])

    @property
    def num_states(self) -> int:
        return self.rows * self.cols

    @property
    def num_actions(self) -> int:
        return NUM_ACTIONS

    @property
    def text(self) -> str:
        """The grid as EnvInfo.map_text carries it: rows joined by newlines."""
        return "\n".join(self.cells)

    def states_of(self, kind: str) -> list[int]:
        return [r * self.cols + c for r, line in enumerate(self.cells) for c, ch in enumerate(line) if ch == kind]

    @property
    def start(self) -> int:
        return self.states_of(START)[0]

    @property
    def goals(self) -> list[int]:
        return self.states_of(GOAL)

    def goals_on_side(self, side: str) -> list[int]:
        """Goals left or right of the start column: what a biased teacher prefers."""
        start_col = self.start % self.cols
        if side == "left":
            return [g for g in self.goals if g % self.cols < start_col]
        if side == "right":
            return [g for g in self.goals if g % self.cols > start_col]
        raise ValueError(f"side must be 'left' or 'right', not {side!r}")

    def with_goals(self, goals: Iterable[int]) -> "GridMap":
        """The same grid where only `goals` stay goals (the others become free cells)."""
        keep = set(goals)
        cells = tuple("".join(FREE if ch == GOAL and r * self.cols + c not in keep else ch
                              for c, ch in enumerate(line)) for r, line in enumerate(self.cells))
        return GridMap(name=self.name, cells=cells, source=self.source,
                       move_cost_on_terminal=self.move_cost_on_terminal)


class BatchedGrid:
    """A grid's tables flattened and tiled over B episodes that run side by side, so that one `take` looks up
    a whole batch: row b's state s is cell `b * S + s`, and its action a is entry `cell * A + a`. The runner
    steps all its trials through one; env_node is a batch of one (cell = state)."""

    def __init__(self, grid: GridMap, batch: int = 1):
        self.grid, self.batch, self.num_actions = grid, batch, grid.num_actions
        self.cell_offsets = np.arange(batch) * grid.num_states
        self.next_cell = np.add.outer(self.cell_offsets, grid.next_state.ravel()).ravel()
        self.reward = self.tiled(grid.reward)
        self.terminal = self.tiled(grid.terminal)
        self.start_cells = self.cell_offsets + grid.start

    def tiled(self, table: np.ndarray) -> np.ndarray:
        """A per-state or per-(state, action) table repeated for every row of the batch, flat."""
        return np.tile(np.asarray(table).ravel(), self.batch)

    def states(self, cells: np.ndarray) -> np.ndarray:
        """The grid states of flat cells."""
        return cells - self.cell_offsets


class Step(NamedTuple):
    """What one environment step gives, per row of the batch (flat cells and entries, see BatchedGrid)."""
    entries: np.ndarray      # cell * A + action: what the learner and the teachers index
    next_cells: np.ndarray
    rewards: np.ndarray
    done: np.ndarray         # reached a goal or a hole: the episode ends and does not bootstrap
    truncated: np.ndarray    # not done, but the episode's max_moves-th step: it ends and bootstraps


def env_step(env: BatchedGrid, cells: np.ndarray, actions: np.ndarray, step: int, max_moves: int) -> Step:
    """One environment step of every row: `actions` taken in `cells` at step `step` of the episode.

    The one definition of a step, done and truncation: the headless runner calls it for all its trials at
    once, env_node as a batch of one."""
    entries = cells * env.num_actions + actions
    next_cells = env.next_cell.take(entries)
    done = env.terminal.take(next_cells)
    truncated = ~done & (step + 1 >= max_moves)
    return Step(entries, next_cells, env.reward.take(entries), done, truncated)


def map_contradiction(env: BatchedGrid, step: int, max_moves: int, state: int, action: int, next_state: int,
                      reward: float, done: bool, truncated: bool) -> tuple[str, object, object] | None:
    """(field, reported, what the map gives) of the first field of a reported step (a Transition, a batch of one)
    that env_step contradicts, or None. A state or action off the map is itself the contradiction."""
    if not (0 <= state < env.grid.num_states):
        return ("state", state, f"a state below {env.grid.num_states}")
    if not (0 <= action < env.num_actions):
        return ("action", action, f"an action below {env.num_actions}")
    moved = env_step(env, np.array([state]), np.array([action]), step, max_moves)
    for name, got, want in (("next_state", next_state, int(moved.next_cells[0])),
                            ("reward", reward, float(moved.rewards[0])),
                            ("done", done, bool(moved.done[0])),
                            ("truncated", truncated, bool(moved.truncated[0]))):
        if got != want:
            return (name, got, want)
    return None


def parse_map(text: str, name: str = "map", source: str = "<text>", move_cost_on_terminal: bool = False) -> GridMap:
    """A GridMap from the ASCII grid `text`; MapError naming `source` for every way a grid can be wrong."""
    if not isinstance(text, str):
        raise MapError(f"{source}: the grid must be a block of text rows, not {type(text).__name__}")
    lines = [line.strip() for line in text.strip("\n").splitlines()]
    lines = [line for line in lines if line]
    if not lines:
        raise MapError(f"{source}: the grid is empty")
    widths = {len(line) for line in lines}
    if len(widths) > 1:
        ragged = next(i for i, line in enumerate(lines) if len(line) != len(lines[0]))
        raise MapError(f"{source}: ragged grid: row {ragged} has {len(lines[ragged])} cells, "
                       f"row 0 has {len(lines[0])}")
    for row, line in enumerate(lines):
        for col, ch in enumerate(line):
            if ch not in CELL_KINDS:
                raise MapError(f"{source}: unknown character {ch!r} at row {row}, column {col} "
                               f"(allowed: {', '.join(f'{k!r} {v}' for k, v in CELL_KINDS.items())})")
    starts = sum(line.count(START) for line in lines)
    if starts != 1:
        raise MapError(f"{source}: the grid needs exactly one start {START!r}, found {starts}")
    if not any(GOAL in line for line in lines):
        raise MapError(f"{source}: the grid has no goal {GOAL!r}")
    grid = GridMap(name=name, cells=tuple(lines), source=source, move_cost_on_terminal=move_cost_on_terminal)
    if not set(grid.goals) & reachable_states(grid, grid.start):
        raise MapError(f"{source}: no goal can be reached from the start without crossing a hole")
    return grid


def reachable_states(grid: GridMap, start: int) -> set[int]:
    """States reachable from `start` (terminal states are reached but not left)."""
    seen, queue = {start}, deque([start])
    while queue:
        state = queue.popleft()
        if grid.terminal[state]:
            continue
        for nxt in grid.next_state[state]:
            if int(nxt) not in seen:
                seen.add(int(nxt))
                queue.append(int(nxt))
    return seen


def load_map(path: str | Path, move_cost_on_terminal: bool = False) -> GridMap:
    """A GridMap from a map YAML file (`name`, `grid`); MapError naming the file on any problem."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as error:
        raise MapError(f"{path}: cannot read the map ({error.strerror})") from None
    except yaml.YAMLError as error:
        raise MapError(f"{path}: not valid YAML ({error})") from None
    if not isinstance(data, dict) or "grid" not in data:
        raise MapError(f"{path}: a map file needs a 'grid' key holding the ASCII grid")
    return parse_map(data["grid"], name=str(data.get("name", path.stem)), source=str(path),
                     move_cost_on_terminal=move_cost_on_terminal)


def true_q(grid: GridMap, gamma: float, tolerance: float = 1e-12, max_iterations: int = 100_000) -> np.ndarray:
    """Q* by value iteration with discount `gamma`; terminal states have Q = 0."""
    q = np.zeros((grid.num_states, NUM_ACTIONS))
    continues = ~grid.terminal[grid.next_state]
    for _ in range(max_iterations):
        updated = grid.reward + gamma * continues * q.max(axis=1)[grid.next_state]
        updated[grid.terminal] = 0.0
        if np.max(np.abs(updated - q)) < tolerance:
            return updated
        q = updated
    return q


def q_difference(q: np.ndarray, reference_q: np.ndarray, grid: GridMap) -> np.ndarray:
    """Mean squared error of `q` against `reference_q` over the non-terminal states and all actions.

    `q` may be one table (S, A) or a batch (B, S, A); the result is a float or a (B,) array."""
    live = ~grid.terminal
    error = np.asarray(q)[..., live, :] - np.asarray(reference_q)[live]
    # one contiguous axis per table, so a table's result does not depend on the batch it is in
    return np.mean((error ** 2).reshape(error.shape[:-2] + (-1,)), axis=-1)

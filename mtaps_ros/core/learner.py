"""The batched learner: Q-learning + Policy Shaping, plain or DM-TAPS (Alg. 1-3), over B trials at once.

Tables are (B, S, A); the live learner is B = 1 and runs the same code. Teacher events are batch-wide
(every trial follows the same schedule) and carry the first episode they apply to."""
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from mtaps_ros.core import params as param_table
from mtaps_ros.core.policy import choose_action, shaped_policy

# The teacher-event vocabulary of every layer (re-exported by mtaps_ros/protocol.py, which adds the wire codes).
ARRIVE, LEAVE, LOST = "arrive", "leave", "lost"
NEVER = -1  # the leave episode of a teacher that never leaves
LEARNER_STREAM = "learner"  # the core.rng stream of the learner's own draws (a teacher's is its id)


# Defaults come from the one parameter table (core/params.py), so each is written once.
_DEFAULT = {**param_table.defaults("learner_node"), "gamma": param_table.defaults("shared")["gamma"]}


@dataclass(frozen=True)
class LearnerParams:
    """The learner's parameters; their choices, ranges and meanings are core/params.py's LEARNER_NODE rows."""
    algorithm: str = _DEFAULT["algorithm"]
    learning_rate: float = _DEFAULT["learning_rate"]
    gamma: float = _DEFAULT["gamma"]
    tau: float = _DEFAULT["tau"]
    theta: float = _DEFAULT["theta"]
    confidence: float = _DEFAULT["confidence"]
    q_init: str = _DEFAULT["q_init"]
    f_init: str = _DEFAULT["f_init"]
    update_q: str = _DEFAULT["update_q"]
    update_f: str = _DEFAULT["update_f"]
    weight: str = _DEFAULT["weight"]
    first_merge: str = _DEFAULT["first_merge"]
    present_weight: str = _DEFAULT["present_weight"]


def minmax_merge(q_global: np.ndarray, q_teacher: np.ndarray) -> np.ndarray:
    """Alg. 2: where both are negative keep the smaller, else the larger."""
    both_negative = (q_global < 0) & (q_teacher < 0)
    return np.where(both_negative, np.minimum(q_global, q_teacher), np.maximum(q_global, q_teacher))


VALUE_TOLERANCE = 1e-9  # experienced values this close to a state's best count as equally good


def agreement_weight(f_teacher: np.ndarray, q_teacher: np.ndarray) -> np.ndarray:
    """w_n = sum(F_n * sign(A_n)) / sum(|F_n|), A_n = Q_n - mean_a Q_n; 0 without feedback. Per batch row.

    `weight: advantage`. With Q starting at 0 and a cost on every move, the actions a learner took sink
    below the untried ones, so this also rejects good teachers on maps with paths longer than about 4."""
    advantage_sign = np.sign(q_teacher - q_teacher.mean(axis=-1, keepdims=True))
    return signed_agreement(f_teacher, advantage_sign)


def signed_agreement(f_teacher: np.ndarray, verdict: np.ndarray) -> np.ndarray:
    """sum(F_n * verdict) / sum(|F_n| where verdict != 0); 0 where nothing was judged. Per batch row."""
    total = (np.abs(f_teacher) * (verdict != 0)).sum(axis=(-2, -1))
    agreement = (f_teacher * verdict).sum(axis=(-2, -1))
    return np.where(total > 0, agreement / np.where(total > 0, total, 1.0), 0.0)


def experienced_values(next_cells: np.ndarray, rewards: np.ndarray, bootstrap: np.ndarray, tolerance: float = 1e-12,
                       max_sweeps: int = 10_000) -> np.ndarray:
    """Q of the transitions experienced, by value iteration: (B, S, A), -inf where the outcome is unknown.

    next_cells (B, S, A) is the flat cell b * S + s' last reached from (s, a), -1 where (s, a) was never
    tried; bootstrap is gamma * (1 - done) of that transition. Untried actions count for nothing (not 0),
    and so do actions into states never left."""
    tried = next_cells >= 0
    lookup = np.where(tried, next_cells, 0).reshape(-1)
    q = np.where(tried, 0.0, -np.inf)
    with np.errstate(invalid="ignore"):
        for _ in range(max_sweeps):
            value = q.max(axis=-1).reshape(-1)
            future = bootstrap * value.take(lookup).reshape(q.shape)
            future = np.where(bootstrap == 0, 0.0, future)  # a done transition: no future, known or not
            updated = np.where(tried, rewards + future, -np.inf)
            change = np.abs(np.where(np.isfinite(updated), updated - q, 0.0)).max(initial=0.0)
            if np.array_equal(np.isfinite(updated), np.isfinite(q)) and change < tolerance:
                return updated
            q = updated
    return q


def experienced_weight(f_teacher: np.ndarray, experienced_q: np.ndarray) -> np.ndarray:
    """w_n judged against what the environment's reward taught (`weight: experienced`): in each state with
    at least two actions of known, unequal value, +1 for an action within VALUE_TOLERANCE of the best known
    and -1 for the others; w_n = sum(F_n * that) / sum(|F_n| judged). Per batch row."""
    known = np.isfinite(experienced_q)
    best = np.where(known, experienced_q, -np.inf).max(axis=-1, keepdims=True)
    worst = np.where(known, experienced_q, np.inf).min(axis=-1, keepdims=True)
    judged = known & (best - worst > VALUE_TOLERANCE)
    verdict = np.where(experienced_q >= best - VALUE_TOLERANCE, 1.0, -1.0)
    return signed_agreement(f_teacher, np.where(judged, verdict, 0.0))


class TeacherSlot:
    """A present teacher's tables: Q_n (possibly the global Q itself) and F_n."""

    def __init__(self, teacher_id: str, q: np.ndarray, f: np.ndarray):
        self.teacher_id, self.q, self.f = teacher_id, q, f
        self.feedback_count = np.zeros(f.shape[0], dtype=np.int64)


def _flat_view(array: np.ndarray) -> np.ndarray:
    """A 1-D view of a contiguous array; raises rather than copy (a compiled loop writes through it)."""
    view = array.view()
    view.shape = (-1,)
    return view


@dataclass(frozen=True)
class FlatTables:
    """The Learner's tables as a compiled loop indexes them (core/kernel.py run_episodes): flat views of the
    Learner's own memory, never copies, so the loop learns by writing into them. Valid until the next teacher
    event, which remakes the stacks; made by Learner.flat_tables()."""
    acting_q: np.ndarray        # (B*S*A,) the Q it acts with
    f_stack: np.ndarray         # (tables, B*S*A) the feedback tables that shape the policy
    gates: np.ndarray           # (len(feedback_gates()), B) the rows each of them shapes; no rows: all rows
    fallback_f: np.ndarray      # (B*S*A,) F_g, for the rows no present teacher shapes
    q_stack: np.ndarray         # (tables, B*S*A) the Q tables a transition updates
    counts: np.ndarray          # (teachers, B) feedback counted per present teacher
    feedback_rows: np.ndarray   # (teachers,) the f_stack row each present teacher's feedback updates
    count_rows: np.ndarray      # (teachers,) its counts row
    records: bool               # transitions are recorded (`weight: experienced`)
    seen_next: np.ndarray       # (B*S*A + 1,) the cell each tried entry last led to, -1: never; a spare last
    seen_reward: np.ndarray     # (B*S*A + 1,) its reward
    seen_bootstrap: np.ndarray  # (B*S*A + 1,) its gamma * (1 - done)

    def arguments(self) -> dict[str, Any]:
        """The fields by name, the arrays themselves (dataclasses.asdict would copy them)."""
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


class Learner:
    """B parallel learners on one grid; every per-step call takes arrays of B (a mask skips finished rows)."""

    def __init__(self, num_states: int, num_actions: int, params: LearnerParams, batch: int = 1):
        self.params, self.batch = params, batch
        self.num_states, self.num_actions = num_states, num_actions
        self.q_global = np.zeros((batch, num_states, num_actions))
        self.f_global = np.zeros((batch, num_states, num_actions))
        self.teachers: dict[str, TeacherSlot] = {}  # in order of arrival
        self.pending: list[tuple[int, int, str, str]] = []  # (episode, order of arrival, kind, teacher_id)
        self.episode = -1
        self.merged_ids: list[str] = []
        self.merged_weights: list[np.ndarray] = []  # one (B,) array per merge
        self.rejected = {"feedback": 0, "transitions": 0, "events": 0}
        self._cell_offsets = np.arange(batch) * num_states
        # What each tried (s, a) last led to, for `weight: experienced`; one spare entry takes the rows a
        # step skips. -1: never tried.
        self._records = params.algorithm == "dm_taps" and params.weight == "experienced"
        entries = batch * num_states * num_actions + 1
        self._seen_next = np.full(entries, -1, dtype=np.int64)
        self._seen_reward, self._seen_bootstrap = np.zeros(entries), np.zeros(entries)
        # teacher_id -> (B,) rows where `present_weight: gate` stopped its shaping
        self._distrusted: dict[str, np.ndarray] = {}
        self._table_size = batch * num_states * num_actions
        self._refresh_views()

    # --- teacher events -------------------------------------------------------------------------------
    def arrive(self, teacher_id: str, episode: int, leave_episode: int | None = NEVER) -> None:
        """Teacher arrives at `episode`; a leave_episode > episode schedules its departure too."""
        self._schedule(episode, ARRIVE, teacher_id)
        if leave_episode is not None and leave_episode > episode:
            self._schedule(leave_episode, LEAVE, teacher_id)

    def leave(self, teacher_id: str, episode: int) -> None:
        self._schedule(episode, LEAVE, teacher_id)

    def lost(self, teacher_id: str, episode: int) -> None:
        """A teacher whose liveliness lapsed: merged like a departure."""
        self._schedule(episode, LOST, teacher_id)

    def _schedule(self, episode: int, kind: str, teacher_id: str) -> None:
        if not isinstance(episode, (int, np.integer)) or episode < 0 or not str(teacher_id):
            self.rejected["events"] += 1
            return
        self.pending.append((int(episode), len(self.pending), kind, str(teacher_id)))
        if self.episode >= 0 and episode <= self.episode:
            self._apply_due(self.episode)

    def begin_episode(self, episode: int) -> None:
        """Start `episode`: apply every pending event due by then, in order."""
        self.episode = int(episode)
        self._apply_due(self.episode)
        if self.params.present_weight == "gate" and self.params.algorithm == "dm_taps":
            self._distrusted = self.distrusted_teachers()
            self._refresh_views()

    def _apply_due(self, episode: int) -> None:
        due = sorted(event for event in self.pending if event[0] <= episode)
        self.pending = [event for event in self.pending if event[0] > episode]
        for _, _, kind, teacher_id in due:
            if kind == ARRIVE:
                self._apply_arrive(teacher_id)
            else:
                self._apply_leave(teacher_id)

    def _apply_arrive(self, teacher_id: str) -> None:
        if teacher_id in self.teachers:
            self.rejected["events"] += 1
            return
        p = self.params
        if p.algorithm == "plain":
            q, f = self.q_global, self.f_global
        else:
            q = self.q_global if p.q_init == "shared" else self.q_global.copy()
            f = np.zeros_like(self.f_global) if p.f_init == "fresh" else self.f_global.copy()
        self.teachers[teacher_id] = TeacherSlot(teacher_id, q, f)
        self._refresh_views()

    def _apply_leave(self, teacher_id: str) -> None:
        slot = self.teachers.pop(teacher_id, None)
        if slot is None:
            self.rejected["events"] += 1
            return
        self._refresh_views()
        if self.params.algorithm == "plain":
            return
        weight = self.teacher_weight(slot)
        first = not self.merged_ids
        self.merged_ids.append(teacher_id)
        self.merged_weights.append(weight)
        copy = first and self.params.first_merge == "copy"
        if slot.q is not self.q_global:
            identity = copy or self.params.update_q == "identity"
            self.q_global[...] = slot.q if identity else minmax_merge(self.q_global, slot.q)
        if copy or self.params.update_f == "identity":
            self.f_global[...] = slot.f
        else:
            self.f_global += np.maximum(weight, 0.0)[:, None, None] * slot.f

    def teacher_weight(self, slot: TeacherSlot, experienced_q: np.ndarray | None = None) -> np.ndarray:
        """w_n of a teacher's tables, (B,), by the `weight` option (experienced_q: the values to judge by,
        when already computed)."""
        if self.params.weight == "advantage":
            return agreement_weight(slot.f, slot.q)
        return experienced_weight(slot.f, self.experienced_q() if experienced_q is None else experienced_q)

    def experienced_q(self) -> np.ndarray:
        """experienced_values() of every transition tried so far, (B, S, A)."""
        shape = self.q_global.shape
        return experienced_values(self._seen_next[:-1].reshape(shape), self._seen_reward[:-1].reshape(shape),
                                  self._seen_bootstrap[:-1].reshape(shape))

    def distrusted_teachers(self) -> dict[str, np.ndarray]:
        """`present_weight: gate`, beyond the paper: per present teacher, the rows (B,) whose running w_n
        (teacher_weight() of its tables so far) is below 0. Those rows' policies are not shaped by it until
        its w_n recovers; a teacher with nothing judged (w_n = 0) keeps shaping. Recomputed at episode
        starts only; a teacher arriving later in the episode shapes until the next one."""
        if not self.teachers:
            return {}
        experienced_q = None if self.params.weight == "advantage" else self.experienced_q()
        distrusted = {teacher_id: self.teacher_weight(slot, experienced_q) < 0
                      for teacher_id, slot in self.teachers.items()}
        return {teacher_id: rows for teacher_id, rows in distrusted.items() if rows.any()}

    def present_teachers(self) -> list[str]:
        return list(self.teachers)

    # --- acting and learning --------------------------------------------------------------------------
    def acting_q(self) -> np.ndarray:
        """The Q the learner acts with: the last arrived present teacher's, else the global one."""
        return next(reversed(self.teachers.values())).q if self.teachers else self.q_global

    def feedback_tables(self) -> list[np.ndarray]:
        """The feedback tables that shape the policy now (plain: the one shared F)."""
        if self.params.algorithm == "plain" or not self.teachers:
            return [self.f_global]
        tables = [slot.f for slot in self.teachers.values()]
        return tables + [self.f_global] if self.feedback_gates() else tables

    def feedback_gates(self) -> list[np.ndarray]:
        """Per feedback_tables() entry, the rows (B,) it shapes; [] when every table shapes every row.
        With `present_weight: gate`: a present teacher shapes the rows that trust it, and F_g (as when no
        teacher is present) the rows that trust none of the present teachers."""
        if self.params.algorithm == "plain" or not any(t in self._distrusted for t in self.teachers):
            return []
        trusted = [~self._distrusted[t] if t in self._distrusted else np.ones(self.batch, bool) for t in self.teachers]
        return trusted + [~np.logical_or.reduce(trusted)]

    def policy(self, states: ArrayLike) -> np.ndarray:
        """pi over actions for each row's state: (B, A)."""
        return self.policy_at(self._cells(states))

    def policy_at(self, cells: np.ndarray) -> np.ndarray:
        """policy() of the flat cells b * S + s (the runner computes them once a step)."""
        q = self._acting_by_cell.take(cells, axis=0)
        deltas = self._feedback_by_cell.take(cells, axis=1)     # (N, B, A): every present teacher in one take
        if self._gates_by_cell is not None:     # present_weight: gate; F_g shapes the rows that trust nobody
            deltas = np.concatenate((deltas, self._fallback_by_cell.take(cells, axis=0)[None]))
            deltas = deltas * self._gates_by_cell.take(cells, axis=1)
        return shaped_policy(q, deltas, self.params.tau, self.params.confidence)

    def _refresh_views(self) -> None:
        """The views the per-step calls index, remade whenever a teacher arrives or leaves (the tables
        themselves are only ever updated in place). Separate per-teacher tables are moved into one stacked
        (N, B, S, A) array whose rows the slots then hold as views, so that a step reads and updates all N
        with one numpy call each instead of N: the cost of a step does not grow with the teachers."""
        slots = list(self.teachers.values())
        own_f = self.params.algorithm != "plain" and bool(slots)
        own_q = own_f and self.params.q_init == "copy"
        f_stack = self._stack_into(slots, "f") if own_f else self.feedback_tables()[0][None]
        counts = self._stack_into(slots, "feedback_count") if slots else np.zeros((0, self.batch), np.int64)
        self._slot_index = {teacher_id: n for n, teacher_id in enumerate(self.teachers)}
        self._feedback_row_per_slot = own_f        # else every teacher's feedback goes to the one F (row 0)
        self._feedback_flat, self._feedback_count_flat = f_stack.reshape(-1), counts.reshape(-1)
        q_stack = self._stack_into(slots, "q") if own_q else (slots[-1].q if slots else self.q_global)[None]
        self._acting_by_cell = self._by_cell(self.acting_q())
        self._feedback_by_cell = f_stack.reshape(len(f_stack), -1, self.num_actions)
        gates = self.feedback_gates()       # one more row than the teachers: F_g's, the last
        self._gates_by_cell = np.repeat(np.array(gates, dtype=float), self.num_states, axis=1)[:, :, None] if gates else None
        self._fallback_by_cell = self._by_cell(self.f_global)
        # Q updates index the stack flat: table n's entry e is n * B*S*A + e, its cell c is n * B*S + c.
        self._updated_q_flat, self._updated_q_by_cell = q_stack.reshape(-1), q_stack.reshape(-1, self.num_actions)
        self._updated_q_entry_offsets = np.arange(len(q_stack))[:, None] * self._table_size
        self._updated_q_cell_offsets = self._updated_q_entry_offsets // self.num_actions

    @staticmethod
    def _stack_into(slots: list[TeacherSlot], table: str) -> np.ndarray:
        """One stacked copy of the slots' `table` ("f", "q" or "feedback_count"); each slot's becomes its row
        (a view), so in-place updates through either are the same update."""
        stack = np.stack([getattr(slot, table) for slot in slots])
        for slot, row in zip(slots, stack):
            setattr(slot, table, row)
        return stack

    def flat_tables(self) -> FlatTables:
        """The tables of now as a compiled loop indexes them: the stacked views _refresh_views() made."""
        gates = self.feedback_gates()
        return FlatTables(
            acting_q=_flat_view(self.acting_q()),
            f_stack=_flat_view(self._feedback_flat).reshape(len(self._feedback_by_cell), -1),
            gates=np.array(gates, dtype=float).reshape(len(gates), self.batch),
            fallback_f=_flat_view(self.f_global),
            q_stack=_flat_view(self._updated_q_flat).reshape(len(self._updated_q_entry_offsets), -1),
            counts=_flat_view(self._feedback_count_flat).reshape(len(self.teachers), self.batch),
            feedback_rows=np.array([self._slot_index[t] if self._feedback_row_per_slot else 0 for t in self.teachers],
                                   dtype=np.int64),
            count_rows=np.array([self._slot_index[t] for t in self.teachers], dtype=np.int64),
            records=self._records, seen_next=self._seen_next, seen_reward=self._seen_reward,
            seen_bootstrap=self._seen_bootstrap)

    def act(self, states: ArrayLike, uniforms: ArrayLike) -> np.ndarray:
        """Actions (B,) from the shaped policy with this step's uniforms (B, 2): (u_explore, u_pick)."""
        states = np.asarray(states, dtype=np.int64)
        uniforms = np.asarray(uniforms)
        return choose_action(self.policy(states), self.params.theta, uniforms[:, 0], uniforms[:, 1])

    def feedback(self, teacher_id: str, states: ArrayLike, actions: ArrayLike, values: ArrayLike,
                 mask: ArrayLike | None = None) -> np.ndarray:
        """Validated feedback (B,) in {-1, 0, +1} of a present teacher: bad rows or an absent teacher are
        rejected and counted, never raised. Returns the rows accepted."""
        states, actions, values, valid = self._checked(states, actions, values, mask)
        valid &= self._feedback_values(values)
        if teacher_id not in self.teachers:
            valid[:] = False
        self.rejected["feedback"] += int(np.count_nonzero(self._mask(mask) & ~valid))
        if teacher_id in self.teachers:
            self.apply_feedback(teacher_id, states, actions, np.where(valid, values, 0.0))
        return valid

    def feedback_step(self, teacher_ids: Sequence[str], states: ArrayLike, actions: ArrayLike, values: ArrayLike,
                      mask: ArrayLike | None = None) -> np.ndarray:
        """feedback() of N teachers on the same (state, action) rows, e.g. a lockstep step's messages, in
        one update whatever N is: `values` is (N, B), applied in the order given, exactly as N feedback()
        calls would be (np.add.at: in plain mode they all add to the one F). Returns the accepted (N, B).
        For one message feedback() is faster; from two on, this is."""
        teacher_ids = list(teacher_ids)
        states, actions, _, rows_valid = self._checked(states, actions, 0.0, mask)
        values = np.asarray(values, dtype=float).reshape(len(teacher_ids), self.batch)
        present = np.array([teacher_id in self.teachers for teacher_id in teacher_ids], dtype=bool)
        valid = rows_valid & present[:, None] & self._feedback_values(values)
        self.rejected["feedback"] += int(np.count_nonzero(self._mask(mask) & ~valid))
        if present.any():
            applied = np.where(valid, values, 0.0)[present]
            slots = np.array([self._slot_index[t] for t, here in zip(teacher_ids, present) if here])[:, None]
            feedback_rows = slots if self._feedback_row_per_slot else np.zeros_like(slots)
            np.add.at(self._feedback_flat, feedback_rows * self._table_size + self._entries(states, actions),
                      applied)
            np.add.at(self._feedback_count_flat, slots * self.batch + np.arange(self.batch), applied != 0)
        return valid

    @staticmethod
    def _feedback_values(values: np.ndarray) -> np.ndarray:
        """Which values are feedback: -1, 0 or +1."""
        return (np.abs(values) <= 1) & (values == np.trunc(values))

    def apply_feedback(self, teacher_id: str, states: ArrayLike, actions: ArrayLike, values: np.ndarray) -> None:
        """F_n[s, a] += value on every row (0 = nothing): the update itself, for input valid by
        construction (the runner); nodes call feedback()."""
        self.apply_feedback_at(teacher_id, self._entries(states, actions), values)

    def apply_feedback_at(self, teacher_id: str, entries: np.ndarray, values: np.ndarray) -> None:
        """apply_feedback() at the flat entries (b * S + s) * A + a."""
        slot = self.teachers[teacher_id]
        f = slot.f.reshape(-1)
        f.put(entries, f.take(entries) + values)
        slot.feedback_count += values != 0

    def learn(self, states: ArrayLike, actions: ArrayLike, rewards: ArrayLike, next_states: ArrayLike,
              done: ArrayLike, mask: ArrayLike | None = None) -> np.ndarray:
        """Validated transitions (B,): out-of-range rows or non-finite rewards are rejected and counted.
        Returns the rows accepted."""
        states, actions, rewards, valid = self._checked(states, actions, rewards, mask)
        next_states = self._batch_array(next_states, np.int64)
        valid &= (next_states >= 0) & (next_states < self.num_states) & np.isfinite(rewards)
        self.rejected["transitions"] += int(np.count_nonzero(self._mask(mask) & ~valid))
        self.apply_transition(states, actions, np.where(valid, rewards, 0.0), np.where(valid, next_states, 0),
                              self._batch_array(done, bool), valid)
        return valid

    def apply_transition(self, states: ArrayLike, actions: ArrayLike, rewards: np.ndarray, next_states: ArrayLike,
                         done: np.ndarray, weight: np.ndarray) -> None:
        """Q[s,a] += lr * weight * (r + gamma (1 - done) max Q[s'] - Q[s,a]) on every row (weight 0: no
        change), in every present teacher's Q_n, or Q_g when none is present or Q is shared."""
        self.apply_transition_at(self._entries(states, actions), rewards, self.params.gamma * ~done,
                                 self._cells(next_states), self.params.learning_rate * weight)

    def apply_transition_at(self, entries: np.ndarray, rewards: np.ndarray, bootstrap: np.ndarray,
                            next_cells: np.ndarray, step: np.ndarray) -> None:
        """apply_transition() at flat entries and next cells, with bootstrap = gamma * (1 - done) and
        step = lr * weight already made (the runner takes them from per-state tables)."""
        stacked = self._updated_q_entry_offsets + entries                  # (N, B): every updated Q at once
        current = self._updated_q_flat.take(stacked)
        next_q = self._updated_q_by_cell.take(self._updated_q_cell_offsets + next_cells, axis=0)
        target = rewards + bootstrap * np.maximum.reduce(next_q, axis=-1)
        self._updated_q_flat.put(stacked, current + step * (target - current))
        if self._records:
            recorded = np.where(step != 0, entries, len(self._seen_next) - 1)
            self._seen_next.put(recorded, next_cells)
            self._seen_reward.put(recorded, rewards)
            self._seen_bootstrap.put(recorded, bootstrap)

    # Tables are contiguous (B, S, A); one row's (s, a) is entry (b * S + s) * A + a of the flat view.
    # take/put on those indices do what q[rows, s, a] does at a fraction of the cost of fancy indexing.
    def _cells(self, states: Any) -> np.ndarray:
        return self._cell_offsets + states

    def _entries(self, states: Any, actions: Any) -> np.ndarray:
        return (self._cell_offsets + states) * self.num_actions + actions

    def _by_cell(self, table: np.ndarray) -> np.ndarray:
        return table.reshape(-1, self.num_actions)

    def _mask(self, mask: ArrayLike | None) -> np.ndarray:
        return np.ones(self.batch, bool) if mask is None else np.asarray(mask, dtype=bool)

    def _batch_array(self, values: ArrayLike, dtype: Any) -> np.ndarray:
        values = np.asarray(values, dtype=dtype)
        return values if values.shape == (self.batch,) else np.broadcast_to(values, (self.batch,)).copy()

    def _checked(self, states: ArrayLike, actions: ArrayLike, values: ArrayLike, mask: ArrayLike | None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Arrays of B and the rows that are in range (out-of-range rows are left out, not an error).

        Rows left out get index 0 and contribute nothing, so every update is one fancy-indexed write."""
        states = self._batch_array(states, np.int64)
        actions = self._batch_array(actions, np.int64)
        values = self._batch_array(values, float)
        valid = self._mask(mask) & (states >= 0) & (states < self.num_states)
        valid &= (actions >= 0) & (actions < self.num_actions)
        return np.where(valid, states, 0), np.where(valid, actions, 0), values, valid

    # --- status and persistence -----------------------------------------------------------------------
    def status(self, trial: int = 0, table: Callable[[np.ndarray], Any] | None = None) -> dict[str, Any]:
        """One row's tables and counters with the fields of LearnerStatus.msg: each table a list of floats, or
        `table(its flat float64 array)` when given (learner_node packs the array's bytes for the message: a list
        makes a Python float of every number, 13 MB for 20 teachers on a 50x50 map)."""
        def flat(values: np.ndarray) -> Any:
            return values.ravel().tolist() if table is None else table(values.ravel())
        return {
            "episode": max(self.episode, 0),
            "num_states": self.num_states,
            "num_actions": self.num_actions,
            "global_q": flat(self.q_global[trial]),
            "global_f": flat(self.f_global[trial]),
            "teachers": [{"teacher_id": slot.teacher_id, "q": flat(slot.q[trial]),
                          "f": flat(slot.f[trial]),
                          "feedback_count": int(slot.feedback_count[trial])} for slot in self.teachers.values()],
            "merged_teacher_ids": list(self.merged_ids),
            "merged_weights": [float(w[trial]) for w in self.merged_weights],
            "rejected_feedback": self.rejected["feedback"],
            "rejected_transitions": self.rejected["transitions"],
            "rejected_events": self.rejected["events"],
        }

    def save(self, path: str | Path) -> None:
        """The global tables as npz, so a restarted robot keeps what it learned."""
        np.savez(path, global_q=self.q_global, global_f=self.f_global)

    def load(self, path: str | Path) -> None:
        """Global tables from save(); ValueError naming the file when it does not fit this learner."""
        try:
            with np.load(path) as data:
                q, f = data["global_q"], data["global_f"]
        except (OSError, KeyError, ValueError) as error:
            raise ValueError(f"{path}: not a learner tables file ({error})") from None
        expected = self.q_global.shape
        if q.shape != expected or f.shape != expected:
            raise ValueError(f"{path}: tables of shape {q.shape}, this learner needs {expected}")
        self.q_global[...] = q
        self.f_global[...] = f

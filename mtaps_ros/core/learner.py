"""The batched learner: Q-learning + Policy Shaping, plain or DM-TAPS (Alg. 1-3), over B trials at once.

Tables are (B, S, A); the live learner is B = 1 and runs the same code. Teacher events are batch-wide
(every trial follows the same schedule) and carry the first episode they apply to."""
from dataclasses import dataclass

import numpy as np

from mtaps_ros.core.policy import choose_action, shaped_policy

# The teacher-event vocabulary of every layer (re-exported by mtaps_ros/protocol.py, which adds the wire codes).
ARRIVE, LEAVE, LOST = "arrive", "leave", "lost"
NEVER = -1  # the leave episode of a teacher that never leaves
LEARNER_STREAM = "learner"  # the core.rng stream of the learner's own draws (a teacher's is its id)


@dataclass(frozen=True)
class LearnerParams:
    algorithm: str = "dm_taps"  # dm_taps | plain
    learning_rate: float = 0.7
    gamma: float = 0.9
    tau: float = 0.1
    theta: float = 0.01
    confidence: float = 1.0
    q_init: str = "shared"  # shared | copy
    f_init: str = "fresh"  # fresh | global
    update_q: str = "identity"  # identity | minmax
    update_f: str = "weighted"  # identity | weighted


def minmax_merge(q_global, q_teacher):
    """Alg. 2: where both are negative keep the smaller, else the larger."""
    both_negative = (q_global < 0) & (q_teacher < 0)
    return np.where(both_negative, np.minimum(q_global, q_teacher), np.maximum(q_global, q_teacher))


def agreement_weight(f_teacher, q_teacher):
    """w_n = sum(F_n * sign(A_n)) / sum(|F_n|), A_n = Q_n - mean_a Q_n; 0 without feedback. Per batch row."""
    advantage_sign = np.sign(q_teacher - q_teacher.mean(axis=-1, keepdims=True))
    total = np.abs(f_teacher).sum(axis=(-2, -1))
    agreement = (f_teacher * advantage_sign).sum(axis=(-2, -1))
    return np.where(total > 0, agreement / np.where(total > 0, total, 1.0), 0.0)


class TeacherSlot:
    """A present teacher's tables: Q_n (possibly the global Q itself) and F_n."""

    def __init__(self, teacher_id, q, f):
        self.teacher_id, self.q, self.f = teacher_id, q, f
        self.feedback_count = np.zeros(f.shape[0], dtype=np.int64)


class Learner:
    """B parallel learners on one grid; every per-step call takes arrays of B (a mask skips finished rows)."""

    def __init__(self, num_states, num_actions, params, batch=1):
        self.params, self.batch = params, batch
        self.num_states, self.num_actions = num_states, num_actions
        self.q_global = np.zeros((batch, num_states, num_actions))
        self.f_global = np.zeros((batch, num_states, num_actions))
        self.teachers = {}  # teacher_id -> TeacherSlot, in order of arrival
        self.pending = []  # (episode, order of arrival, kind, teacher_id)
        self.episode = -1
        self.merged_ids = []
        self.merged_weights = []  # one (B,) array per merge
        self.rejected = {"feedback": 0, "transitions": 0, "events": 0}
        self._cell_offsets = np.arange(batch) * num_states
        self._refresh_views()

    # --- teacher events -------------------------------------------------------------------------------
    def arrive(self, teacher_id, episode, leave_episode=NEVER):
        """Teacher arrives at `episode`; a leave_episode > episode schedules its departure too."""
        self._schedule(episode, ARRIVE, teacher_id)
        if leave_episode is not None and leave_episode > episode:
            self._schedule(leave_episode, LEAVE, teacher_id)

    def leave(self, teacher_id, episode):
        self._schedule(episode, LEAVE, teacher_id)

    def lost(self, teacher_id, episode):
        """A teacher whose liveliness lapsed: merged like a departure."""
        self._schedule(episode, LOST, teacher_id)

    def _schedule(self, episode, kind, teacher_id):
        if not isinstance(episode, (int, np.integer)) or episode < 0 or not str(teacher_id):
            self.rejected["events"] += 1
            return
        self.pending.append((int(episode), len(self.pending), kind, str(teacher_id)))
        if self.episode >= 0 and episode <= self.episode:
            self._apply_due(self.episode)

    def begin_episode(self, episode):
        """Start `episode`: apply every pending event due by then, in order."""
        self.episode = int(episode)
        self._apply_due(self.episode)

    def _apply_due(self, episode):
        due = sorted(event for event in self.pending if event[0] <= episode)
        self.pending = [event for event in self.pending if event[0] > episode]
        for _, _, kind, teacher_id in due:
            if kind == ARRIVE:
                self._apply_arrive(teacher_id)
            else:
                self._apply_leave(teacher_id)

    def _apply_arrive(self, teacher_id):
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

    def _apply_leave(self, teacher_id):
        slot = self.teachers.pop(teacher_id, None)
        if slot is None:
            self.rejected["events"] += 1
            return
        self._refresh_views()
        if self.params.algorithm == "plain":
            return
        weight = agreement_weight(slot.f, slot.q)
        self.merged_ids.append(teacher_id)
        self.merged_weights.append(weight)
        if slot.q is not self.q_global:
            self.q_global[...] = slot.q if self.params.update_q == "identity" else minmax_merge(self.q_global, slot.q)
        if self.params.update_f == "identity":
            self.f_global[...] = slot.f
        else:
            self.f_global += np.maximum(weight, 0.0)[:, None, None] * slot.f

    def present_teachers(self):
        return list(self.teachers)

    # --- acting and learning --------------------------------------------------------------------------
    def acting_q(self):
        """The Q the learner acts with: the last arrived present teacher's, else the global one."""
        return next(reversed(self.teachers.values())).q if self.teachers else self.q_global

    def feedback_tables(self):
        """The feedback tables that shape the policy now (plain: the one shared F)."""
        if self.params.algorithm == "plain" or not self.teachers:
            return [self.f_global]
        return [slot.f for slot in self.teachers.values()]

    def policy(self, states):
        """pi over actions for each row's state: (B, A)."""
        return self.policy_at(self._cells(states))

    def policy_at(self, cells):
        """policy() of the flat cells b * S + s (the runner computes them once a step)."""
        q = self._acting_by_cell.take(cells, axis=0)
        deltas = [f.take(cells, axis=0) for f in self._feedback_by_cell]
        return shaped_policy(q, deltas, self.params.tau, self.params.confidence)

    def _refresh_views(self):
        """The (B * S, A) and flat views the per-step calls index, remade whenever a teacher arrives or leaves
        (the tables themselves are only ever updated in place)."""
        self._acting_by_cell = self._by_cell(self.acting_q())
        self._feedback_by_cell = [self._by_cell(f) for f in self.feedback_tables()]
        updated = {id(slot.q): slot.q for slot in self.teachers.values()} or {id(self.q_global): self.q_global}
        self._updated_q = [(q.reshape(-1), self._by_cell(q)) for q in updated.values()]

    def act(self, states, uniforms):
        """Actions (B,) from the shaped policy with this step's uniforms (B, 2): (u_explore, u_pick)."""
        states = np.asarray(states, dtype=np.int64)
        uniforms = np.asarray(uniforms)
        return choose_action(self.policy(states), self.params.theta, uniforms[:, 0], uniforms[:, 1])

    def feedback(self, teacher_id, states, actions, values, mask=None):
        """Validated feedback (B,) in {-1, 0, +1} of a present teacher: bad rows or an absent teacher are
        rejected and counted, never raised. Returns the rows accepted."""
        states, actions, values, valid = self._checked(states, actions, values, mask)
        valid &= (np.abs(values) <= 1) & (values == np.trunc(values))
        if teacher_id not in self.teachers:
            valid[:] = False
        self.rejected["feedback"] += int(np.count_nonzero(self._mask(mask) & ~valid))
        if teacher_id in self.teachers:
            self.apply_feedback(teacher_id, states, actions, np.where(valid, values, 0.0))
        return valid

    def apply_feedback(self, teacher_id, states, actions, values):
        """F_n[s, a] += value on every row (0 = nothing): the update itself, for input valid by
        construction (the runner); nodes call feedback()."""
        self.apply_feedback_at(teacher_id, self._entries(states, actions), values)

    def apply_feedback_at(self, teacher_id, entries, values):
        """apply_feedback() at the flat entries (b * S + s) * A + a."""
        slot = self.teachers[teacher_id]
        f = slot.f.reshape(-1)
        f.put(entries, f.take(entries) + values)
        slot.feedback_count += values != 0

    def learn(self, states, actions, rewards, next_states, done, mask=None):
        """Validated transitions (B,): out-of-range rows or non-finite rewards are rejected and counted.
        Returns the rows accepted."""
        states, actions, rewards, valid = self._checked(states, actions, rewards, mask)
        next_states = self._batch_array(next_states, np.int64)
        valid &= (next_states >= 0) & (next_states < self.num_states) & np.isfinite(rewards)
        self.rejected["transitions"] += int(np.count_nonzero(self._mask(mask) & ~valid))
        self.apply_transition(states, actions, np.where(valid, rewards, 0.0), np.where(valid, next_states, 0),
                              self._batch_array(done, bool), valid)
        return valid

    def apply_transition(self, states, actions, rewards, next_states, done, weight):
        """Q[s,a] += lr * weight * (r + gamma (1 - done) max Q[s'] - Q[s,a]) on every row (weight 0: no
        change), in every present teacher's Q_n, or Q_g when none is present or Q is shared."""
        self.apply_transition_at(self._entries(states, actions), rewards, self.params.gamma * ~done,
                                 self._cells(next_states), self.params.learning_rate * weight)

    def apply_transition_at(self, entries, rewards, bootstrap, next_cells, step):
        """apply_transition() at flat entries and next cells, with bootstrap = gamma * (1 - done) and
        step = lr * weight already made (the runner takes them from per-state tables)."""
        for flat, by_cell in self._updated_q:
            current = flat.take(entries)
            target = rewards + bootstrap * np.maximum.reduce(by_cell.take(next_cells, axis=0), axis=-1)
            flat.put(entries, current + step * (target - current))

    # Tables are contiguous (B, S, A); one row's (s, a) is entry (b * S + s) * A + a of the flat view.
    # take/put on those indices do what q[rows, s, a] does at a fraction of the cost of fancy indexing.
    def _cells(self, states):
        return self._cell_offsets + states

    def _entries(self, states, actions):
        return (self._cell_offsets + states) * self.num_actions + actions

    def _by_cell(self, table):
        return table.reshape(-1, self.num_actions)

    def _mask(self, mask):
        return np.ones(self.batch, bool) if mask is None else np.asarray(mask, dtype=bool)

    def _batch_array(self, values, dtype):
        values = np.asarray(values, dtype=dtype)
        return values if values.shape == (self.batch,) else np.broadcast_to(values, (self.batch,)).copy()

    def _checked(self, states, actions, values, mask):
        """Arrays of B and the rows that are in range (out-of-range rows are left out, not an error).

        Rows left out get index 0 and contribute nothing, so every update is one fancy-indexed write."""
        states = self._batch_array(states, np.int64)
        actions = self._batch_array(actions, np.int64)
        values = self._batch_array(values, float)
        valid = self._mask(mask) & (states >= 0) & (states < self.num_states)
        valid &= (actions >= 0) & (actions < self.num_actions)
        return np.where(valid, states, 0), np.where(valid, actions, 0), values, valid

    # --- status and persistence -----------------------------------------------------------------------
    def status(self, trial=0):
        """One row's tables and counters with the fields of LearnerStatus.msg (lists, not arrays)."""
        return {
            "episode": max(self.episode, 0),
            "num_states": self.num_states,
            "num_actions": self.num_actions,
            "global_q": self.q_global[trial].ravel().tolist(),
            "global_f": self.f_global[trial].ravel().tolist(),
            "teachers": [{"teacher_id": slot.teacher_id, "q": slot.q[trial].ravel().tolist(),
                          "f": slot.f[trial].ravel().tolist(),
                          "feedback_count": int(slot.feedback_count[trial])} for slot in self.teachers.values()],
            "merged_teacher_ids": list(self.merged_ids),
            "merged_weights": [float(w[trial]) for w in self.merged_weights],
            "rejected_feedback": self.rejected["feedback"],
            "rejected_transitions": self.rejected["transitions"],
            "rejected_events": self.rejected["events"],
        }

    def save(self, path):
        """The global tables as npz, so a restarted robot keeps what it learned."""
        np.savez(path, global_q=self.q_global, global_f=self.f_global)

    def load(self, path):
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

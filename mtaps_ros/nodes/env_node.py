"""env_node: the grid world as a ROS node. It publishes the map (EnvInfo), applies the learner's actions and
publishes each Transition, resetting episodes at a goal, a hole or max_moves, and publishes where it is
(EnvState) on every change. After `episodes` episodes it publishes FINISHED, and exits once the learner is
gone (or after FINISHED_LINGER_S).

Modes: lockstep steps once the present teachers' Feedback on the action came (or feedback_timeout passed),
so that a seeded session is deterministic; paced applies one action a tick at `rate` Hz, a pace a person
can follow, with whatever feedback came by then. A paced env pauses and resumes (`mtaps pace`, on
/mtaps/env/control), can wait for its people to be ready (`start: ready`) and can keep each move until the
people teaching judged it (`step_when: judged`): nodes/env_pace.py.

Every message is checked against the env's own step: an Action or Feedback for another step, state or
action is refused and counted (a rate-limited warning names the field). The first valid Action of a step
is the one applied; the same Action again (the learner's re-request) is answered with the same Transition."""
import re
import sys
import time

import numpy as np
from rclpy.duration import Duration
from rclpy.node import Node

from mtaps_ros import protocol
from mtaps_ros.core import params as table
from mtaps_ros.core.auth import NONCE_BYTES, new_nonce
from mtaps_ros.core.config import resolve_map
from mtaps_ros.core.gridworld import BatchedGrid, MapError, env_step, load_map, true_q
from mtaps_ros.nodes import qos, runtime
from mtaps_ros.nodes.admission import Admission
from mtaps_ros.nodes.env_pace import Pace
from mtaps_ros.nodes.intake import FeedbackIntake
from mtaps_ros.nodes.refusals import Refusals
from mtaps_interfaces.msg import Action, EnvInfo, EnvState, TeacherEvent, Transition

PARAMS = table.SHARED + table.ENV_NODE + table.AUTH + table.NONCE
TIMEOUT_CHECK_PERIOD_S = 0.01
# After FINISHED the env stays to answer a re-requested last Transition, until the learner has gone.
FINISHED_LINGER_S = 10.0
# Answers kept for the current step at most: rogue ids cannot grow the env's memory.
MAX_ANSWERS_PER_STEP = 10_000
ACK_TIMEOUT_S = 2.0
# Teacher ids whose Feedback is read at most (arrived or named by an Action): others cost no decoding.
MAX_LISTENING = 10_000


class EnvNode(Node):
    def __init__(self, source):
        super().__init__("env_node")
        self.p = runtime.declare(self, PARAMS, source, self.on_parameters_set)
        relative_to = source if source.endswith((".yaml", ".yml")) else None
        try:
            self.grid = load_map(resolve_map(self.p["map"], relative_to))
        except MapError as error:
            raise runtime.BadInput(f"{source}: map: {error}") from None
        self.batch_of_one = BatchedGrid(self.grid)      # core.gridworld.env_step's tables: the runner's step
        self.lockstep = self.p["mode"] == "lockstep"
        self.episode, self.step, self.state = 0, 0, self.grid.start
        self.episode_reward = 0.0
        self.pending = None           # the Action being applied
        self.deadline = None          # lockstep: when to stop waiting for feedback
        self.answers = set()          # (teacher id, state, action) judged at the current step
        self.last = None              # the last Transition published, to answer a re-requested Action
        self.finished_at = None       # monotonic time of FINISHED
        self.finished = False         # ends the node's spin loop
        self.refusals = Refusals(self.get_logger())
        # who may teach (docs/security.md): every Feedback and ARRIVE passes the gate first
        self.nonce = self.p["session_nonce"] or new_nonce()
        if not re.fullmatch(f"[0-9a-f]{{{2 * NONCE_BYTES}}}", self.nonce):
            raise runtime.BadInput(f"session_nonce: {2 * NONCE_BYTES} hex digits (0-9, a-f) expected")
        self.admission = Admission(self, self.p)
        self.admission.start(self.nonce)
        self.transitions = qos.publisher(self, Transition, "transition")
        self.info = qos.publisher(self, EnvInfo, "env_info")
        self.env_state = qos.publisher(self, EnvState, "env_state")
        self.heartbeat = qos.heartbeat(self, qos.ENV_ALIVE)   # how the learner notices a kill -9
        self.action_subscription = qos.subscription(self, Action, "action", self.on_action)
        self.listening = set()        # teachers whose Feedback the env reads: every arrived one (bounded)
        # lockstep: Feedback wakes the env only while it has an Action to apply; the rest waits for on_action
        self.intake = FeedbackIntake(self, self.listening.__contains__, self.on_feedback, self.on_unwanted_feedback,
                                     wakes_when=lambda: not self.lockstep or self.pending is not None)
        qos.subscription(self, TeacherEvent, "teacher_events", self.on_teacher_event)
        # lockstep: the timeout check wakes the env only while an Action waits for feedback, or after FINISHED
        self.tick = self.create_timer(TIMEOUT_CHECK_PERIOD_S if self.lockstep else 1.0 / self.p["rate"],
                                      self.on_timeout_check if self.lockstep else self.on_tick,
                                      callback_group=qos.WakesWhen(self.waits_for_feedback) if self.lockstep else None)
        self.pace = Pace(self)
        self.publish_info()
        self.publish_state(self.pace.phase())

    def on_parameters_set(self, changed):
        """rate and feedback_timeout set at run time (runtime.LiveParameters): the next tick, the next wait."""
        self.p.update(changed)
        if "rate" in changed and self.p["mode"] == "paced":
            self.tick.timer_period_ns = round(1e9 / self.p["rate"])

    def publish_info(self):
        grid, gamma = self.grid, self.p["gamma"]
        msg = EnvInfo(map_name=grid.name, map_text=grid.text, rows=grid.rows, cols=grid.cols,
                      num_actions=grid.num_actions, start_state=grid.start, max_moves=self.p["max_moves"],
                      gamma=gamma, true_q=true_q(grid, gamma).ravel().tolist(),
                      session_nonce=list(bytes.fromhex(self.nonce)))
        msg.header.stamp = self.get_clock().now().to_msg()
        self.info.publish(msg)

    def publish_state(self, phase):
        msg = EnvState(phase=phase, episode=self.episode, step=self.step, state=self.state,
                       episodes=self.p["episodes"], episode_reward=self.episode_reward,
                       step_period=0.0 if self.lockstep else self.pace.step_period())
        if phase == protocol.FINISHED:       # the session's last step
            msg.episode, msg.step, msg.state = self.last.episode, self.last.step, self.last.next_state
        msg.header.stamp = self.get_clock().now().to_msg()
        self.env_state.publish(msg)

    # --- what comes in ----------------------------------------------------------------------------------
    def on_action(self, msg):
        if self.last is not None and (msg.episode, msg.step, msg.action) == \
                (self.last.episode, self.last.step, self.last.action):
            self.transitions.publish(self.last)         # a re-request: the learner missed this Transition
            return
        if self.finished_at is not None:
            self.refusals.refuse("actions", lambda: f"action {msg.action} for ({msg.episode}, {msg.step}): "
                                 f"the session is over (all {self.p['episodes']} episodes done)")
            return
        problem = self.action_problem(msg)
        if problem:
            self.refusals.refuse("actions", problem)
            return
        if self.pending is not None:
            if msg.action != self.pending.action:
                self.refusals.refuse("actions", f"a second action {msg.action} for ({msg.episode}, {msg.step}): "
                                     f"action {self.pending.action} came first and is applied")
            return
        self.pending = msg
        self.listen_to(msg.present_teachers)
        self.deadline = time.monotonic() + self.p["feedback_timeout"]
        if self.lockstep:
            self.tick.reset()           # its first check TIMEOUT_CHECK_PERIOD_S from now, not at once
            self.intake.drain()         # the answers that came before the Action (they did not wake the env)
            self.step_if_answered()

    def action_problem(self, msg):
        """Why an Action is not one for the env's current step, naming the first field that differs, or ''."""
        for name, got, expected in (("episode", msg.episode, self.episode), ("step", msg.step, self.step),
                                    ("state", msg.state, self.state)):
            if got != expected:
                return (f"{name} {got} (the env is at episode {self.episode}, step {self.step}, "
                        f"state {self.state})")
        if msg.action >= self.grid.num_actions:
            return f"action {msg.action} (the map has {self.grid.num_actions} actions)"
        return ""

    def on_teacher_event(self, msg):
        """An arrival: its Feedback may reach the env before the first Action that names it."""
        if msg.kind == TeacherEvent.ARRIVE and self.admission.admit("teacher_event", msg, self.refusals.counts):
            self.listen_to([msg.teacher_id])
        self.pace.on_teacher_event(msg)

    def listen_to(self, teacher_ids):
        for teacher_id in teacher_ids:
            if len(self.listening) < MAX_LISTENING:
                self.listening.add(teacher_id)

    def on_unwanted_feedback(self, teacher_id):
        self.refusals.refuse("feedback", lambda: f"teacher_id {protocol.clean_text(teacher_id)}: no ARRIVE, and "
                             "named by no Action")

    def on_feedback(self, msg):
        if not self.admission.admit("feedback", msg, self.refusals.counts) or self.pace.took_judgement(msg):
            return
        if (msg.episode, msg.step) != (self.episode, self.step) or self.finished_at is not None:
            self.refusals.refuse("feedback", lambda: f"from {protocol.clean_text(msg.teacher_id)} for step "
                                 f"({msg.episode}, {msg.step}): the env is at ({self.episode}, {self.step})")
            return
        if len(self.answers) >= MAX_ANSWERS_PER_STEP:
            self.refusals.refuse("feedback", f"more than {MAX_ANSWERS_PER_STEP} answers on one step")
            return
        self.answers.add((msg.teacher_id, msg.state, msg.action))
        if self.lockstep:
            self.step_if_answered()

    def answered(self):
        """The present teachers, in the learner's order, whose feedback on the pending action came."""
        state, action = self.pending.state, self.pending.action
        return [teacher for teacher in self.pending.present_teachers if (teacher, state, action) in self.answers]

    def step_if_answered(self):
        if self.pending is not None and len(self.answered()) == len(self.pending.present_teachers):
            self.apply_pending()

    # --- stepping ---------------------------------------------------------------------------------------
    def waits_for_feedback(self):
        return self.pending is not None or self.finished_at is not None

    def on_timeout_check(self):
        if self.pending is not None and time.monotonic() >= self.deadline:
            missing = sorted(set(self.pending.present_teachers) - set(self.answered()))
            self.refusals.warn("timeout", lambda: f"no feedback from {[protocol.clean_text(t) for t in missing]} "
                               f"within {self.p['feedback_timeout']} s: stepping without it")
            self.apply_pending()
        self.linger_check()

    def on_tick(self):
        if self.pending is not None and self.pace.may_step():
            self.apply_pending()
        self.linger_check()

    def apply_pending(self):
        action, grid = self.pending.action, self.grid
        moved = env_step(self.batch_of_one, np.array([self.state]), np.array([action]), self.step, self.p["max_moves"])
        done, truncated = bool(moved.done[0]), bool(moved.truncated[0])
        msg = Transition(episode=self.episode, step=self.step, state=self.state, action=action,
                         reward=float(moved.rewards[0]), next_state=int(moved.next_cells[0]), done=done,
                         truncated=truncated, feedback_from=self.answered())
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pending, self.answers, self.last = None, set(), msg
        self.pace.on_move()
        if done or truncated:
            self.episode, self.step, self.state, self.episode_reward = self.episode + 1, 0, grid.start, 0.0
        else:
            self.step, self.state = self.step + 1, msg.next_state
            self.episode_reward += msg.reward
        self.transitions.publish(msg)
        if self.episode >= self.p["episodes"]:
            self.finished_at = time.monotonic()
            self.publish_state(protocol.FINISHED)
            self.get_logger().info(f"all {self.p['episodes']} episodes done: FINISHED")
        else:
            self.publish_state(self.pace.phase())

    def linger_check(self):
        """After FINISHED: exit once no learner publishes actions any more, or after FINISHED_LINGER_S."""
        if self.finished_at is not None and (self.action_subscription.get_publisher_count() == 0
                                             or time.monotonic() - self.finished_at >= FINISHED_LINGER_S):
            self.finished = True

    def close(self):
        """Nothing to save: the env holds no learned state. Its last EnvState reaches the subscribers first."""
        self.env_state.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
        self.get_logger().info("teachers admitted: " + self.admission.describe())
        if self.refusals.counts:
            self.get_logger().info("refused: " + ", ".join(f"{n} {k}" for k, n in sorted(self.refusals.counts.items())))


def main(argv=None):
    return runtime.run("env_node", __doc__, PARAMS, lambda options, source: EnvNode(source), argv)


if __name__ == "__main__":
    sys.exit(main())

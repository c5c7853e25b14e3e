"""learner_node: DM-TAPS (or plain Policy Shaping) from mtaps_ros.core, live.

It acts on /mtaps/action, learns from each /mtaps/transition once it holds the Feedback of the teachers the
env listed in feedback_from (so a lockstep session equals the headless runner), creates a teacher's tables on
ARRIVE and merges them on LEAVE, or on LOST: a teacher whose liveliness lapsed without a LEAVE (one heard
again is admitted again, as a new arrival with a fresh F_n). It loads `tables_file` at start, saves it
atomically on every merge, every save_period and at the end, and merges the present teachers before that
last save, whatever ends it. On the env's FINISHED it prints a summary and exits 0.

Nothing it receives is trusted: a Transition must be the one the map gives for the step the learner took,
a Feedback must name a step the learner took, with its state and action, from a present teacher, once.
Everything refused is counted (LearnerStatus.rejected_*) and logged at most once a second per kind. A step
whose reply does not come within reply_timeout is asked for again; the env's EnvState tells the learner
where the session is when it starts late, restarts, or the env applied an action it did not choose."""
import heapq
import itertools
import statistics
import sys
import time
from collections import Counter, OrderedDict
from dataclasses import dataclass, field, replace

from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from std_msgs.msg import Empty

import numpy as np

from mtaps_ros import protocol
from mtaps_ros.core import params as table
from mtaps_ros.core.auth import nonce_text
from mtaps_ros.core.config import learner_params
from mtaps_ros.core.gridworld import BatchedGrid, MapError, map_contradiction, parse_map
from mtaps_ros.core.learner import LEARNER_STREAM, Learner
from mtaps_ros.markers import session_markers
from mtaps_ros.nodes import convert, qos, runtime
from mtaps_ros.nodes.admission import UNCHECKED_EVENTS_MAX, Admission
from mtaps_ros.nodes.intake import FeedbackIntake
from mtaps_ros.nodes.markers_ros import MarkerPublisher
from mtaps_ros.nodes.refusals import Refusals
from mtaps_ros.nodes.streams import StepStream
from mtaps_ros.nodes.tables_file import TablesFile
from mtaps_interfaces.msg import Action, EnvInfo, EnvState, LearnerStatus, TeacherEvent, Transition

PARAMS = table.SHARED + table.LEARNER_NODE + table.LEARNER_LIVE + table.AUTH + table.NONCE
LEARNER_KEYS = tuple(param.name for param in table.LEARNER_NODE if param.name != "tables_file")
POLL_S = 0.05
# A LEAVE sent just before a teacher exits may be handled after its liveliness lapse: wait this long first.
LOST_GRACE_S = 0.25
# A heartbeat is matched about 0.5 s after the ARRIVE here; one that never shows up means a dead teacher.
LIVELINESS_MATCH_TIMEOUT_S = 3.0
# A teacher lost before it was ever heard is still watched this long (then forgotten, so that a burst of
# rogue ARRIVEs cannot pile up subscriptions).
UNHEARD_WATCH_S = 30.0
# Asks for a missing Feedback before the step is learned without it.
FEEDBACK_TRIES = 3
# Steps remembered for feedback that comes after its step (a person judging what they saw).
HISTORY_STEPS = 200
# Feedback (and Transitions) held for steps the learner has not taken yet (up to the end of the next
# episode), at most: a replay can deliver them before the learner takes the step.
EARLY_FEEDBACK_MAX = 1000
# A header stamp further than this from the learner's clock is not a time (e.g. `ros2 topic pub` leaves 0).
STAMP_PLAUSIBLE_S = 3600.0
ACK_TIMEOUT_S = 2.0
WAITING, RUNNING, FINISHED = "waiting", "running", "finished"


@dataclass
class Turn:
    """The step the learner took and awaits the reply of."""
    episode: int
    step: int
    state: int
    action: int
    sent_at: float
    transition: object = None                    # the Transition, once it came
    held: dict = field(default_factory=dict)     # teacher id -> Feedback on this step
    applied: set = field(default_factory=set)    # ids whose held Feedback is in F already (they left)
    tries: int = 0                               # re-requests since the Transition came
    asked_again: bool = False                    # the Action was published more than once

    @property
    def id(self):
        return (self.episode, self.step)


@dataclass
class Teacher:
    """What the learner knows of one teacher's membership."""
    watch: object = None          # the subscription to its alive topic
    alive: bool = False           # its liveliness is asserted now
    heard: bool = False           # its liveliness was ever asserted
    scheduled_leave: int = protocol.NEVER
    left: bool = False            # LEAVE or LOST handled
    lost: bool = False            # LOST by this learner (admitted again when heard again)
    tokens: float = 0.0           # feedback on past steps it may still send now (a token bucket)
    tokens_at: float = 0.0        # when the bucket was last filled


class LearnerNode(Node):
    def __init__(self, source):
        super().__init__("learner_node")
        self.p = runtime.declare(self, PARAMS, source, self.on_parameters_set)
        self.source = source
        self.learner_params = learner_params({k: self.p[k] for k in LEARNER_KEYS}, self.p["gamma"])
        self.tables = TablesFile(self.p["tables_file"], source)
        self.waiting_for = list(self.p["wait_for_teachers"] or [])
        self.phase = WAITING                # WAITING -> RUNNING -> FINISHED: the one way to say "started"
        self.finished = False               # ends the spin loop (runtime.run)
        self.exit_code = 0                  # 1 when the session could not go on (the env was lost)
        self.learner = self.grid = self.info = self.stream = None    # from the first EnvInfo
        self.env = None                     # the latest EnvState
        self.env_lost_since = None          # monotonic time the env's liveliness lapsed
        self.early_events = []              # events that came before the session started
        self.members = {}                   # teacher id -> Teacher: what is known of its membership
        self.turn = None                    # the step awaiting its reply
        self.early = {}                     # (episode, step) -> {teacher id: Feedback} for a step not taken yet
        self.early_transitions = {}         # (episode, step) -> [Transition] for a step not taken yet (a replay)
        self.draining = False               # take_early() is running
        self.history = OrderedDict()        # (episode, step) -> (state, action, {teacher id: value}, asked again)
        self.saved_teacher_tables = {}      # teacher id -> (q, f, feedback count) from the tables file
        self.refusals = Refusals(self.get_logger())
        # who may teach (docs/security.md): the gate starts with EnvInfo's nonce; events before it wait
        self.admission, self.unchecked_events = Admission(self, self.p), []
        self.deadlines, self.deadline_order = [], itertools.count()     # after(): (when, order, callback) heap
        self.counts = Counter()             # re-requests, skipped feedback, resyncs, failed saves, ...
        self.applied = {}                   # teacher id -> Counter of applied values, for the summary
        self.rewards = {}                   # episode -> reward, for the summary
        self.latencies, self.unstamped = [], 0
        self.merges_saved, self.learned_since_save = 0, 0
        self.actions = qos.publisher(self, Action, "action")
        self.status = qos.publisher(self, LearnerStatus, "status")
        self.events = qos.publisher(self, TeacherEvent, "teacher_events")
        # The executor serves ready subscriptions in the order they were made: a step's Transition before the
        # EnvState the env publishes after it, so the step is learned first.
        self.transition_subscription = qos.subscription(self, Transition, "transition", self.on_transition)
        qos.subscription(self, EnvInfo, "env_info", self.on_env_info)
        qos.subscription(self, EnvState, "env_state", self.on_env_state)
        self.env_watch = self.create_subscription(
            Empty, qos.ENV_ALIVE, lambda msg: None, qos.ALIVE,
            event_callbacks=SubscriptionEventCallbacks(liveliness=self.on_env_liveliness, use_default_callbacks=False))
        qos.subscription(self, TeacherEvent, "teacher_events", self.on_teacher_event)
        # Feedback does not wake a lockstep learner that awaits its step's Transition: on_transition and the poll
        # take it (intake.drain), so a step costs one wake-up fewer and a flood of Feedback almost none.
        self.intake = FeedbackIntake(
            self, lambda teacher_id: self.learner is not None and teacher_id in self.learner.teachers,
            self.on_admitted_feedback, self.on_unwanted_feedback, wakes_when=lambda: not self.awaits_transition())
        self.create_timer(POLL_S, self.on_poll)
        if self.p["save_period"] > 0:
            self.create_timer(self.p["save_period"], self.periodic_save)
        self.markers = MarkerPublisher(self, self.p["marker_period"], self.describe_markers)

    def on_parameters_set(self, changed):
        """theta, tau and confidence set at run time (runtime.LiveParameters): the next action uses them."""
        self.learner_params = replace(self.learner_params, **changed)
        if self.learner is not None:
            self.learner.params = self.learner_params

    def now(self):
        return self.get_clock().now().to_msg()

    # --- start-up -----------------------------------------------------------------------------------------
    def on_env_info(self, msg):
        if self.learner is not None:
            return
        if self.p["session_nonce"] and nonce_text(msg.session_nonce) != self.p["session_nonce"]:
            self.refusals.refuse("events", "EnvInfo with another session nonce: not this session's env")
            return
        try:
            grid = parse_map(msg.map_text, name=msg.map_name, source="/mtaps/env/info")
        except MapError as error:
            self.refusals.refuse("events", f"EnvInfo: {error}")
            return
        self.info, self.grid = msg, grid
        self.batch_of_one = BatchedGrid(grid)
        self.admission.start(nonce_text(msg.session_nonce))
        self.stream = StepStream(self.p["seed"], self.p["trial"], LEARNER_STREAM, msg.max_moves)
        self.learner = Learner(grid.num_states, grid.num_actions, self.learner_params)
        saved = self.tables.load(self.learner.q_global.shape)       # BadInput: one line, exit 2, file untouched
        if saved:
            self.learner.q_global[...] = saved["global_q"]
            self.learner.f_global[...] = saved["global_f"]
            for i, teacher_id in enumerate(saved.get("teacher_ids", [])):
                self.saved_teacher_tables[str(teacher_id)] = (saved["teacher_q"][i], saved["teacher_f"][i],
                                                              saved["teacher_feedback_count"][i])
            self.get_logger().info(f"loaded the tables from {self.tables.path}")
        for event in self.unchecked_events:
            self.on_teacher_event(event)
        self.unchecked_events = []
        self.start_if_ready()

    def on_env_state(self, msg):
        if msg.phase not in protocol.PHASE_NAMES:
            self.refusals.refuse("events", f"EnvState phase {msg.phase}")
            return
        self.env = msg
        if self.phase == WAITING:
            self.start_if_ready()
        elif self.phase == RUNNING and msg.phase == protocol.FINISHED and self.turn is None:
            self.finish()

    def on_env_liveliness(self, status):
        if status.alive_count == 0 and status.alive_count_change < 0:
            self.env_lost_since = time.monotonic()
            self.get_logger().warning("env_node lost (its liveliness lapsed): saving; waiting "
                                      f"{self.p['env_timeout']} s for it to come back")
            self.save()
        elif status.alive_count_change > 0 and self.env_lost_since is not None:
            self.env_lost_since = None
            self.get_logger().info("env_node is back")

    def ready(self):
        arrived = {m.teacher_id for m in self.early_events if m.kind == TeacherEvent.ARRIVE}
        return (self.learner is not None and self.env is not None and arrived.issuperset(self.waiting_for)
                and self.transition_subscription.get_publisher_count() > 0
                and (self.actions.get_subscription_count() > 0 or self.env_watch.get_publisher_count() == 0)
                and self.status.get_subscription_count() >= self.p["wait_for_subscribers"])

    def start_if_ready(self):
        """Start at the env's current step once the map and that step are known, every awaited teacher has
        arrived, the env's Transitions reach us and our Actions reach it (a replay has no env: no Action
        subscriber is needed then), and the awaited status subscribers are matched. The early
        events are applied ARRIVEs first, the awaited teachers in wait_for_teachers order, which is the order
        in which the headless runner schedules them. A learner started (or restarted) mid-session resumes at
        the env's episode: teachers that left before it are already merged into the saved tables."""
        if self.phase != WAITING or not self.ready():
            return
        if self.env.phase == protocol.FINISHED:
            self.get_logger().info("the session is already over (env FINISHED): nothing to do")
            self.phase, self.finished = FINISHED, True
            return
        self.phase = RUNNING
        episode = self.env.episode
        if (episode, self.env.step) != (0, 0):
            self.get_logger().info(f"resuming the running session at episode {episode}, step {self.env.step}")
        order = {teacher_id: rank for rank, teacher_id in enumerate(self.waiting_for)}
        early = sorted(self.early_events, key=lambda m: (m.kind != TeacherEvent.ARRIVE,
                                                         order.get(m.teacher_id, len(order))))
        self.early_events = None
        departed = {m.teacher_id for m in early if m.kind != TeacherEvent.ARRIVE and m.episode <= episode}
        departed |= {m.teacher_id for m in early if m.kind == TeacherEvent.ARRIVE
                     and 0 <= protocol.leave_from_wire(m.leave_episode, m.episode) <= episode}
        for msg in early:
            if msg.teacher_id in departed and episode > 0:
                self.teacher(msg.teacher_id).left = True     # merged before the restart: in the saved tables
            else:
                self.apply_event(msg)
        self.learner.begin_episode(episode)
        self.restore_teacher_tables()
        self.after_events()
        self.act(episode, self.env.step, self.env.state)

    def restore_teacher_tables(self):
        """Present teachers get back the tables a periodic save kept of them (a restarted learner)."""
        for teacher_id, (q, f, count) in self.saved_teacher_tables.items():
            slot = self.learner.teachers.get(teacher_id)
            if slot is not None and slot.f.shape == f.shape:
                slot.f[...] = f
                slot.feedback_count[...] = count
                if slot.q is not self.learner.q_global:
                    slot.q[...] = q
        self.saved_teacher_tables = {}

    # --- teachers -----------------------------------------------------------------------------------------
    def teacher(self, teacher_id):
        return self.members.setdefault(teacher_id, Teacher())

    def on_teacher_event(self, msg):
        if msg.kind == TeacherEvent.LOST:
            return                          # published by this node
        if not self.admission.started:      # no nonce yet to check it with
            if len(self.unchecked_events) < UNCHECKED_EVENTS_MAX:
                self.unchecked_events.append(msg)
            return
        if not (msg.kind == TeacherEvent.ARRIVE and msg.teacher_id in self.learner.teachers) and \
                not self.admission.admit("teacher_event", msg, self.refusals.counts):
            return                          # the learner's own re-admission ARRIVE is a no-op, never gated
        if msg.kind not in protocol.EVENT_NAMES or not protocol.is_teacher_id(msg.teacher_id):
            self.refusals.refuse("events", lambda: f"kind {msg.kind}, teacher_id "
                                 f"{protocol.clean_text(msg.teacher_id)!r}")
            return
        if msg.kind == TeacherEvent.ARRIVE and msg.teacher_id not in self.members \
                and self.arrivals() >= self.p["max_teachers"]:
            self.refusals.refuse("events", lambda: f"ARRIVE of {msg.teacher_id}: max_teachers "
                                 f"({self.p['max_teachers']}) are already here")
            return
        if msg.kind == TeacherEvent.ARRIVE and self.learner is not None and msg.teacher_id in self.learner.teachers:
            return                          # here already (the learner's own ARRIVE of a teacher admitted again)
        if msg.kind == TeacherEvent.ARRIVE:
            self.watch_liveliness(msg.teacher_id)
        if self.phase == WAITING:
            self.early_events.append(msg)
            self.start_if_ready()
            return
        if self.phase == RUNNING:
            if msg.kind == TeacherEvent.LEAVE:
                self.intake.drain()         # the feedback the teacher sent before its LEAVE comes first
                self.apply_held(msg.teacher_id)
            before = self.event_footprint()
            self.apply_event(msg)
            if self.event_footprint() != before:    # it took effect now, not at a later episode's start
                self.after_events()

    def apply_held(self, teacher_id):
        """A departing teacher's Feedback on the awaited step goes into its F now, before the merge, not when
        the step's Transition comes: a person's last press before q is part of what it taught. F and Q are
        separate tables, so the tables are those of applying it with the step."""
        held = self.turn.held.get(teacher_id) if self.turn is not None else None
        if held is not None and teacher_id not in self.turn.applied:
            self.apply_feedback(held)
            self.turn.applied.add(teacher_id)

    def arrivals(self):
        """Teachers arrived and not gone (or, before the start, ARRIVEs buffered)."""
        return sum(1 for t in self.members.values() if not t.left)

    def event_footprint(self):
        """What a teacher event changes when it takes effect. An event for a later episode is published in
        that episode's status, so the statuses of a session do not depend on when its events were delivered
        (and a replay reproduces them exactly)."""
        return (tuple(self.learner.teachers), len(self.learner.merged_ids), tuple(self.learner.rejected.values()))

    def apply_event(self, msg):
        teacher = self.teacher(msg.teacher_id)
        if msg.kind == TeacherEvent.ARRIVE:
            teacher.scheduled_leave = protocol.leave_from_wire(msg.leave_episode, msg.episode)
            teacher.left = teacher.lost = False
            self.learner.arrive(msg.teacher_id, msg.episode, teacher.scheduled_leave)
        elif not teacher.left:
            teacher.left = True
            # The LEAVE its ARRIVE announced is already scheduled, however early or late this message comes
            # (a replay can deliver it while earlier transitions still wait in the queue); a teacher quitting
            # before its announced episode leaves now.
            if teacher.scheduled_leave < 0 or msg.episode < teacher.scheduled_leave:
                self.learner.leave(msg.teacher_id, msg.episode)
            self.unwatch(msg.teacher_id)

    def after_events(self):
        """Save when a merge happened and publish the status: called after anything that may apply events."""
        merges = len(self.learner.merged_ids)
        if merges != self.merges_saved:
            self.merges_saved = merges
            self.save()
        self.publish_status()

    def watch_liveliness(self, teacher_id):
        """Follow the teacher's heartbeat. A teacher whose heartbeat never shows up (it died before the
        middleware matched it) is declared lost after LIVELINESS_MATCH_TIMEOUT_S."""
        teacher = self.teacher(teacher_id)
        if teacher.watch is not None:
            return
        # no default event handlers (nodes/qos.py QUIET_*): with N teachers they were 2N more waitables a wake-up
        callbacks = SubscriptionEventCallbacks(liveliness=lambda status: self.on_liveliness(teacher_id, status),
                                               use_default_callbacks=False)
        teacher.watch = self.create_subscription(Empty, qos.alive_topic(teacher_id), lambda msg: None, qos.ALIVE,
                                                 event_callbacks=callbacks)
        self.after(LIVELINESS_MATCH_TIMEOUT_S, lambda: teacher.heard or self.declare_lost(teacher_id))

    def unwatch(self, teacher_id):
        teacher = self.members.get(teacher_id)
        if teacher is not None and teacher.watch is not None:
            self.destroy_subscription(teacher.watch)
            teacher.watch = None

    def on_liveliness(self, teacher_id, status):
        teacher = self.teacher(teacher_id)
        teacher.alive = status.alive_count > 0
        if status.alive_count_change > 0:
            teacher.heard = True
            if teacher.lost:
                self.readmit(teacher_id)
        elif not teacher.alive and status.alive_count_change < 0:
            self.after(LOST_GRACE_S, lambda: teacher.alive or self.declare_lost(teacher_id))

    def after(self, seconds, callback):
        """Run `callback` once, `seconds` from now (within POLL_S), from the one poll timer: a timer per
        teacher would make every executor wake-up slower as teachers come."""
        heapq.heappush(self.deadlines, (time.monotonic() + seconds, next(self.deadline_order), callback))

    def run_due(self):
        now = time.monotonic()
        while self.deadlines and self.deadlines[0][0] <= now:
            heapq.heappop(self.deadlines)[2]()

    def declare_lost(self, teacher_id):
        teacher = self.members.get(teacher_id)
        if self.phase != RUNNING or teacher is None or teacher.left or teacher_id not in self.learner.teachers:
            return
        self.intake.drain()                     # what it sent before it died is learned before the merge
        self.apply_held(teacher_id)
        teacher.left = teacher.lost = True
        if not teacher.heard:                   # never heard: a while longer to be heard, then let go
            self.after(UNHEARD_WATCH_S, lambda: teacher.heard or not teacher.lost or self.unwatch(teacher_id))
        episode = self.learner.episode
        self.refusals.warn("lost", f"teacher {teacher_id} lost (liveliness lapsed without LEAVE): merging its tables")
        self.learner.lost(teacher_id, episode)
        self.events.publish(convert.teacher_event(teacher_id, TeacherEvent.LOST, episode, self.now(),
                                                  description="liveliness lapsed without LEAVE"))
        self.after_events()

    def readmit(self, teacher_id):
        """A LOST teacher heard again: a new arrival at the current episode, with a fresh F_n (its old F_n was
        merged when it was lost); the departure its ARRIVE announced still holds."""
        teacher = self.members[teacher_id]
        episode = self.learner.episode
        if self.phase != RUNNING or (0 <= teacher.scheduled_leave <= episode):
            return
        teacher.left = teacher.lost = False
        self.get_logger().info(f"teacher {teacher_id} heard again after LOST: admitted again as a new arrival")
        self.learner.arrive(teacher_id, episode, teacher.scheduled_leave)
        self.events.publish(convert.teacher_event(
            teacher_id, TeacherEvent.ARRIVE, episode, self.now(),
            leave_episode=protocol.leave_to_wire(teacher.scheduled_leave, episode),
            description="admitted again by the learner: heard again after LOST"))
        self.after_events()

    # --- the step loop ------------------------------------------------------------------------------------
    def act(self, episode, step, state):
        action = int(self.learner.act([state], self.stream.row(episode, step)[None])[0])
        self.turn = Turn(episode, step, state, action, time.monotonic())
        self.publish_action()
        if not self.draining:
            self.take_early()

    def take_early(self):
        """Feedback and Transitions that came before their step, checked now that the step is taken: in a loop,
        not by recursion (the steps they complete call act() again)."""
        self.draining = True
        try:
            while self.turn is not None and (self.turn.id in self.early or self.turn.id in self.early_transitions):
                step_id = self.turn.id
                for msg in self.early.pop(step_id, {}).values():
                    self.on_feedback(msg)
                for msg in self.early_transitions.pop(step_id, []):
                    if self.turn is not None and self.turn.id == step_id:
                        self.on_transition(msg)
        finally:
            self.draining = False
        if self.turn is not None:
            self.early = {key: held for key, held in self.early.items() if key > self.turn.id}
            self.early_transitions = {key: held for key, held in self.early_transitions.items() if key > self.turn.id}

    def publish_action(self):
        turn = self.turn
        msg = Action(episode=turn.episode, step=turn.step, state=turn.state, action=turn.action,
                     present_teachers=self.learner.present_teachers())
        msg.header.stamp = self.now()
        turn.sent_at = time.monotonic()
        self.actions.publish(msg)

    def awaits_transition(self):
        """A lockstep learner waiting for its step's Transition: the step's Feedback is only needed with it."""
        return (self.phase == RUNNING and self.turn is not None and self.turn.transition is None
                and self.env is not None and not self.env.step_period)

    def on_transition(self, msg):
        self.intake.drain()             # the step's Feedback came first, without waking the learner
        step_id = (msg.episode, msg.step)
        if self.turn is not None and self.turn.id < step_id <= (self.turn.episode + 1, self.info.max_moves) \
                and sum(map(len, self.early_transitions.values())) < EARLY_FEEDBACK_MAX:
            self.early_transitions.setdefault(step_id, []).append(msg)     # checked once the step is taken
            return
        if self.turn is None or (msg.episode, msg.step) in self.history:
            if (msg.episode, msg.step) not in self.history:      # not a repeat of one learned (a re-request's)
                self.refusals.refuse("transitions", lambda: f"({msg.episode}, {msg.step}): the learner awaits none")
            return
        problem = self.transition_problem(msg)
        if problem:
            self.refusals.refuse("transitions", problem)
            return
        self.turn.transition = msg
        self.learn_if_complete()

    def transition_problem(self, msg):
        """Why a Transition is not the reply to the learner's step, naming the first field, or ''."""
        turn = self.turn
        for name, got, want in (("episode", msg.episode, turn.episode), ("step", msg.step, turn.step),
                                ("state", msg.state, turn.state), ("action", msg.action, turn.action)):
            if got != want:
                return f"{name} {got}: the learner took action {turn.action} in state {turn.state} at {turn.id}"
        contradiction = map_contradiction(self.batch_of_one, turn.step, self.info.max_moves, turn.state, turn.action,
                                          msg.next_state, msg.reward, msg.done, msg.truncated)   # the env's own step
        if contradiction:
            name, got, want = contradiction
            return f"{name} {got} for {turn.id}: the map gives {want}"
        if not all(protocol.is_teacher_id(t) for t in msg.feedback_from):
            return "feedback_from holds a string that is not a teacher id"
        return ""

    def on_admitted_feedback(self, msg):
        """Feedback from the intake, admitted by the gate (allow-list, tag, sequence) before anything else."""
        if self.admission.admit("feedback", msg, self.refusals.counts):
            self.on_feedback(msg)

    def on_unwanted_feedback(self, teacher_id):
        self.refusals.refuse("feedback", lambda: f"teacher_id {protocol.clean_text(teacher_id)}: not a present teacher")

    def on_feedback(self, msg):
        problem = self.feedback_problem(msg)
        if problem == "held":
            return
        if problem:
            self.refusals.refuse("feedback", problem)
            return
        step_id = (msg.episode, msg.step)
        if self.turn is not None and step_id == self.turn.id:
            self.turn.held.setdefault(msg.teacher_id, msg)
            self.learn_if_complete()
            return
        state, action, judged, asked_again = self.history[step_id]      # a step already learned
        if asked_again and judged.get(msg.teacher_id) == msg.value:
            return              # the answer to a re-request, after the first answer was learned: not a second one
        if msg.teacher_id in judged and not self.env.step_period:
            self.refusals.refuse("feedback", lambda: f"a second feedback from {msg.teacher_id} on step {step_id} "
                                 "(lockstep: one per teacher and step)")
            return
        if not self.take_token(msg.teacher_id):
            self.refusals.refuse("feedback", lambda: f"from {msg.teacher_id} on step {step_id}: more than "
                                 f"{self.p['max_feedback_rate']} feedback messages a second on past steps")
            return
        judged.setdefault(msg.teacher_id, msg.value)
        self.apply_feedback(msg)

    def take_token(self, teacher_id):
        """The per-teacher rate limit on feedback for steps already learned (a person pressing keys):
        max_feedback_rate a second, in bursts of as many."""
        teacher, now, rate = self.members[teacher_id], time.monotonic(), self.p["max_feedback_rate"]
        teacher.tokens = min(rate, teacher.tokens + (now - teacher.tokens_at) * rate)
        teacher.tokens_at = now
        if teacher.tokens < 1:
            return False
        teacher.tokens -= 1
        return True

    def feedback_problem(self, msg):
        """Why a Feedback cannot be applied, or ''. The step it names must be the awaited one or one learned
        lately, with the state and action taken there; on the awaited step a teacher answers once (the same
        answer again is a re-request's, and is dropped)."""
        teacher = protocol.clean_text(msg.teacher_id)
        if self.phase != RUNNING:
            return f"from {teacher}: the session has not started or is over"
        if msg.teacher_id not in self.learner.teachers:
            return f"teacher_id {teacher}: not a present teacher"
        if msg.value not in protocol.FEEDBACK_NAMES:
            return f"value {msg.value} from {teacher}"
        step_id = (msg.episode, msg.step)
        awaited = self.turn is not None and step_id == self.turn.id
        if awaited:
            state, action = self.turn.state, self.turn.action
        elif step_id in self.history:
            state, action = self.history[step_id][:2]
        elif self.turn is not None and self.turn.id < step_id <= (self.turn.episode + 1, self.info.max_moves) \
                and sum(map(len, self.early.values())) < EARLY_FEEDBACK_MAX:
            self.early.setdefault(step_id, {}).setdefault(msg.teacher_id, msg)
            return "held"       # a replay can deliver a step's feedback before the learner takes the step
        else:
            return f"step {step_id} from {teacher}: not a step the learner took lately"
        if (msg.state, msg.action) != (state, action):
            return f"state {msg.state}, action {msg.action} from {teacher}: step {step_id} was {state}, {action}"
        held = self.turn.held.get(msg.teacher_id) if awaited else None
        if held is not None and held.value != msg.value:
            return f"a second feedback from {teacher} on the awaited step {step_id} (one per teacher)"
        return ""

    def apply_feedback(self, msg):
        if not self.learner.feedback(msg.teacher_id, [msg.state], [msg.action], [msg.value])[0]:
            return
        applied = self.applied.setdefault(msg.teacher_id, Counter())
        if msg.retraction:
            self.count_undo(msg, applied)
        else:
            applied[protocol.FEEDBACK_NAMES[msg.value]] += 1
        stamp = convert.stamp_seconds(msg.header.stamp)
        latency = time.time() - stamp
        if stamp <= 0 or abs(latency) > STAMP_PLAUSIBLE_S:
            self.unstamped += 1
        else:
            self.latencies.append(latency)

    def learn_if_complete(self):
        turn = self.turn
        msg = turn.transition if turn else None
        if msg is None or not set(msg.feedback_from) <= set(turn.held):
            return
        self.learn(turn, msg)

    def learn(self, turn, msg):
        for teacher_id, feedback in turn.held.items():
            if teacher_id not in turn.applied:
                self.apply_feedback(feedback)
        self.learner.learn([msg.state], [msg.action], [msg.reward], [msg.next_state], [msg.done])
        self.remember(turn.id, (turn.state, turn.action, {t: m.value for t, m in turn.held.items()}, turn.asked_again))
        self.rewards[msg.episode] = self.rewards.get(msg.episode, 0.0) + msg.reward
        self.learned_since_save += 1
        self.turn = None
        if msg.done or msg.truncated:
            self.end_episode(msg.episode)
        else:
            self.act(msg.episode, msg.step + 1, msg.next_state)

    def remember(self, step_id, entry):
        self.history[step_id] = entry
        while len(self.history) > HISTORY_STEPS:
            self.history.popitem(last=False)

    def end_episode(self, episode, next_step=0, next_state=None):
        """Publish the episode's status, begin the next one, and act in it unless the session is over."""
        self.publish_status()
        present = self.learner.present_teachers()
        self.learner.begin_episode(episode + 1)
        if present != self.learner.present_teachers():
            self.after_events()
        if self.env is not None and episode + 1 >= self.env.episodes:
            self.finish()
        else:
            self.act(episode + 1, next_step, self.info.start_state if next_state is None else next_state)

    def count_undo(self, msg, applied):
        """An undo (Feedback.retraction, the opposite value on the same move) cancels its press in F exactly;
        in the counts it is an undo, not one more feedback: the press no longer counts as given (its sign's
        count and the teacher's feedback_count go down by one), and the undo is counted apart."""
        undone = protocol.FEEDBACK_NAMES[-msg.value]
        if applied[undone] > 0:
            applied[undone] -= 1
        applied["undone"] += 1
        count = self.learner.teachers[msg.teacher_id].feedback_count
        count -= np.minimum(count, 2)       # the retraction itself, and the press it takes back

    # --- what viewers draw: /mtaps/markers ---------------------------------------------------------------
    def describe_markers(self):
        """The session's picture (mtaps_ros/markers.py): the grid, the robot where the learner is, the acting
        Q's greedy action and every present teacher's F_n as a heat map; None before the session runs. At the
        end (after the merge) the last picture shows the merged F."""
        if self.phase == WAITING or self.learner is None:
            return None
        episode, step, state = ((self.turn.episode, self.turn.step, self.turn.state) if self.turn
                                else (self.env.episode, self.env.step, self.env.state))
        return session_markers(self.grid, state, self.learner.acting_q()[0],
                               {t: slot.f[0] for t, slot in self.learner.teachers.items()},
                               self.learner.f_global[0], episode, step)

    # --- timeouts: nobody waits forever --------------------------------------------------------------------
    def on_poll(self):
        self.intake.drain()             # what queued while it did not wake the learner (a dead env sends no more)
        self.run_due()
        if self.phase == WAITING:
            self.start_if_ready()
            return
        if self.phase != RUNNING:
            return
        if self.env_lost_since is not None and time.monotonic() - self.env_lost_since >= self.p["env_timeout"]:
            self.get_logger().error(f"env_node lost for {self.p['env_timeout']} s: merging the present teachers, "
                                    "saving and exiting")
            self.finish(exit_code=1)
            return
        turn = self.turn
        if turn is None or self.env_lost_since is not None:
            return
        if self.env.phase == protocol.PAUSED:
            turn.sent_at = time.monotonic()     # a paused env applies nothing: no reply is missing
            return
        period = self.p["reply_timeout"] + (self.env.step_period if self.env else 0.0)
        if time.monotonic() - turn.sent_at < period:
            return
        if turn.transition is None and self.env_moved_past(turn):
            self.resync()
        elif turn.transition is not None and turn.tries >= FEEDBACK_TRIES:
            missing = sorted(set(turn.transition.feedback_from) - set(turn.held))
            self.counts["skipped feedback"] += len(missing)
            self.refusals.warn("skip", f"no feedback from {missing} on {turn.id} after {turn.tries} requests: "
                               "learning the step without it")
            self.learn(turn, turn.transition)
        else:
            turn.tries += turn.transition is not None
            turn.asked_again = True
            self.counts["re-requests"] += 1
            self.refusals.warn("re-request", lambda: f"no {'feedback' if turn.transition else 'transition'} for "
                               f"{turn.id} within {period:.2f} s: asking again")
            self.publish_action()

    def env_moved_past(self, turn):
        """The env is at a later step than the one the learner awaits: it applied an Action the learner did
        not choose (the learner refused that Transition), or the learner missed steps."""
        return self.env is not None and (self.env.phase == protocol.FINISHED
                                         or (self.env.episode, self.env.step) > turn.id)

    def resync(self):
        """Follow the env to where it is (its EnvState): the steps in between are not learned."""
        turn, env = self.turn, self.env
        self.counts["resyncs"] += 1
        self.get_logger().warning(f"the env is at ({env.episode}, {env.step}) "
                                  f"({protocol.PHASE_NAMES[env.phase]}), the learner awaited {turn.id}: following it")
        self.turn = None
        if env.phase == protocol.FINISHED:
            self.finish()
        elif env.episode > turn.episode:
            self.end_episode(env.episode - 1, env.step, env.state)
        else:
            self.act(env.episode, env.step, env.state)

    # --- the end, status and persistence ------------------------------------------------------------------
    def finish(self, exit_code=0):
        """The session is over: merge the present teachers, save, print the summary, and exit."""
        if self.phase == FINISHED:
            return
        self.merge_present()
        self.phase, self.turn, self.finished, self.exit_code = FINISHED, None, True, exit_code
        self.markers.publish()
        print(self.summary(), flush=True)

    def merge_present(self):
        """Every way out merges the teachers still present before the final save."""
        if self.phase != RUNNING:
            return
        for teacher_id in self.learner.present_teachers():
            self.teacher(teacher_id).left = True
            self.learner.leave(teacher_id, self.learner.episode)
        self.after_events()
        self.save()

    def publish_status(self):
        self.status.publish(convert.status_message(self.learner.status(table=convert.doubles), self.now(),
                                                   self.refusals.counts))

    def periodic_save(self):
        if self.phase == RUNNING and self.learned_since_save:
            self.save()

    def save(self):
        if self.learner is None:
            return
        slots = list(self.learner.teachers.values())
        arrays = {"global_q": self.learner.q_global, "global_f": self.learner.f_global,
                  "episode": np.int64(max(self.learner.episode, 0)),
                  "teacher_ids": np.array([slot.teacher_id for slot in slots], dtype=str),
                  "teacher_q": np.array([slot.q for slot in slots]).reshape(-1, *self.learner.q_global.shape),
                  "teacher_f": np.array([slot.f for slot in slots]).reshape(-1, *self.learner.q_global.shape),
                  "teacher_feedback_count": np.array([slot.feedback_count for slot in slots]).reshape(-1, 1)}
        problem = self.tables.save(arrays)
        if problem:
            self.counts["failed saves"] += 1
            self.refusals.warn("save", problem)
        else:
            self.learned_since_save = 0

    def summary(self):
        episodes = sorted(self.rewards)
        lines = [f"learner_node: session over after {len(episodes)} episodes learned here"
                 + (f" (from episode {episodes[0]})" if episodes and episodes[0] else ""),
                 "reward per episode: " + " ".join(f"{self.rewards[e]:.1f}" for e in episodes),
                 "feedback applied (positive/negative/abstain): " + (", ".join(
                     f"{t} {c['positive']}/{c['negative']}/{c['abstain']}"
                     + (f" ({c['undone']} undone, not counted)" if c["undone"] else "")
                     for t, c in sorted(self.applied.items())) or "none")]
        status = self.learner.status() if self.learner else None
        if status and status["merged_teacher_ids"]:
            lines.append("merged (w_n): " + ", ".join(
                f"{t} {w:+.3f}" for t, w in zip(status["merged_teacher_ids"], status["merged_weights"])))
        lines.append("teachers admitted: " + self.admission.describe())
        troubles = dict(self.refusals.counts) | dict(self.counts)
        lines.append("refused and recovered: " + (", ".join(f"{k} {n}" for k, n in sorted(troubles.items()))
                                                  or "nothing"))
        return "\n".join(lines)

    def close(self):
        """Merge the present teachers and save (Ctrl-C, SIGTERM, or the end), and report feedback latency."""
        if self.phase == RUNNING:           # stopped before the end: the summary of what was done
            self.merge_present()
            print(self.summary(), flush=True)
        self.save()
        self.status.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
        self.events.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
        self.markers.close(ACK_TIMEOUT_S)
        if self.latencies:
            ms = sorted(1000 * x for x in self.latencies)
            paced = (" (paced: this includes the wait for the env's tick, not only transport)"
                     if self.env and self.env.step_period else "")
            self.get_logger().info(f"applied {len(ms)} feedback messages; stamp to applied: median "
                                   f"{statistics.median(ms):.2f} ms, p95 {ms[int(0.95 * (len(ms) - 1))]:.2f} ms, "
                                   f"max {ms[-1]:.2f} ms{paced}")
        if self.unstamped:
            self.get_logger().info(f"{self.unstamped} feedback messages had no usable header stamp (not timed)")


def main(argv=None):
    return runtime.run("learner_node", __doc__, PARAMS, lambda options, source: LearnerNode(source), argv)


if __name__ == "__main__":
    sys.exit(main())

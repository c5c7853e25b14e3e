"""learner_node: DM-TAPS (or plain Policy Shaping) from mtaps_ros.core, live.

It acts on /mtaps/action, learns from each /mtaps/transition once it holds the Feedback of the teachers the
env listed in feedback_from (so a lockstep session equals the headless runner), creates a teacher's tables on
ARRIVE and merges them on LEAVE, or on LOST: a teacher whose liveliness lapsed without a LEAVE. It saves the
global tables to `tables_file` on every merge and at shutdown, and loads them at start."""
import os
import statistics
import sys
import time
from dataclasses import replace

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from std_msgs.msg import Empty

from mtaps_ros.core import params as table
from mtaps_ros.core.config import learner_params
from mtaps_ros.core.experiment import LEARNER_STREAM
from mtaps_ros.core.learner import Learner
from mtaps_ros.nodes import convert, qos, runtime
from mtaps_ros.nodes.streams import StepStream
from mtaps_interfaces.msg import Action, EnvInfo, Feedback, LearnerStatus, TeacherEvent, Transition

PARAMS = table.SHARED + table.LEARNER_NODE + table.LEARNER_LIVE
SUBSCRIBER_POLL_S = 0.05
LEARNER_KEYS = tuple(param.name for param in table.LEARNER_NODE)
# A LEAVE sent just before a teacher exits may be handled after its liveliness lapse: wait this long first.
LOST_GRACE_S = 0.25
# A heartbeat is matched about 0.5 s after the ARRIVE here; one that never shows up means a dead teacher.
LIVELINESS_MATCH_TIMEOUT_S = 3.0


class LearnerNode(Node):
    def __init__(self, source):
        super().__init__("learner_node")
        self.p = runtime.declare(self, PARAMS, source, self.on_parameters_set)
        self.source = source
        self.learner_params = learner_params({k: self.p[k] for k in LEARNER_KEYS}, self.p["gamma"])
        self.waiting_for = list(self.p["wait_for_teachers"] or [])
        if self.p["tables_file"] and not self.p["tables_file"].endswith(".npz"):
            raise runtime.BadInput(f"{source}: tables_file: {self.p['tables_file']!r} must end in .npz")
        self.learner = None                 # built from the first EnvInfo
        self.info = None
        self.early_events = []              # events that came before the learner could start
        self.scheduled_leave = {}           # teacher id -> the leave episode its ARRIVE announced
        self.left = set()                   # teachers whose LEAVE (or LOST) the learner got
        self.alive_watch = {}               # teacher id -> subscription to its liveliness
        self.held_feedback = {}             # (episode, step) -> {teacher id: Feedback}
        self.state, self.step = None, 0     # where the next action is taken
        self.taken = None                   # the Action the learner took and awaits the Transition of
        self.transition = None              # that Transition, once it came
        self.stream = None                  # the learner's random stream, once max_moves is known
        self.rejected = {"transitions": 0, "events": 0}
        self.merges_saved = 0
        self.latencies = []                 # feedback header stamp -> applied, seconds
        self.finished = False
        self.actions = qos.publisher(self, Action, "action")
        self.status = qos.publisher(self, LearnerStatus, "status")
        self.events = qos.publisher(self, TeacherEvent, "teacher_events")
        qos.subscription(self, EnvInfo, "env_info", self.on_env_info)
        qos.subscription(self, TeacherEvent, "teacher_events", self.on_teacher_event)
        self.transition_subscription = qos.subscription(self, Transition, "transition", self.on_transition)
        qos.subscription(self, Feedback, "feedback", self.on_feedback)
        self.subscriber_poll = self.create_timer(SUBSCRIBER_POLL_S, self.start_if_ready)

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
        self.info = msg
        self.stream = StepStream(self.p["seed"], self.p["trial"], LEARNER_STREAM, msg.max_moves)
        self.learner = Learner(msg.rows * msg.cols, msg.num_actions, self.learner_params)
        tables_file = self.p["tables_file"]
        if tables_file and os.path.exists(tables_file):
            try:
                self.learner.load(tables_file)
            except ValueError as error:
                raise runtime.BadInput(f"{self.source}: tables_file: {error}") from None
            self.get_logger().info(f"loaded the global tables from {tables_file}")
        self.start_if_ready()

    def start_if_ready(self):
        """Start episode 0 once the map is known, every awaited teacher has arrived, the env is connected and
        the awaited status subscribers are matched. The early events are applied ARRIVEs first, the awaited
        teachers in wait_for_teachers order, which is the order in which the headless runner schedules them."""
        if self.early_events is None:
            return
        arrived = {msg.teacher_id for msg in self.early_events if msg.kind == TeacherEvent.ARRIVE}
        if (self.learner is None or not arrived.issuperset(self.waiting_for) or not self.env_connected()
                or self.status.get_subscription_count() < self.p["wait_for_subscribers"]):
            return
        self.subscriber_poll.cancel()
        order = {teacher_id: rank for rank, teacher_id in enumerate(self.waiting_for)}
        early = sorted(self.early_events, key=lambda m: (m.kind != TeacherEvent.ARRIVE,
                                                         order.get(m.teacher_id, len(order))))
        self.early_events = None
        for msg in early:
            self.apply_event(msg)
        self.learner.begin_episode(0)
        self.after_events()
        self.state = self.info.start_state
        self.act()

    def env_connected(self):
        """The env hears our actions and we hear its transitions: a step sent before both are matched is lost
        and the lockstep would wait for it forever."""
        return self.actions.get_subscription_count() > 0 and self.transition_subscription.get_publisher_count() > 0

    # --- teachers -----------------------------------------------------------------------------------------
    def on_teacher_event(self, msg):
        if msg.kind == TeacherEvent.LOST:
            return                          # published by this node
        if msg.kind not in convert.EVENT_NAMES or not qos.is_teacher_id(msg.teacher_id):
            self.rejected["events"] += 1
            return
        if msg.kind == TeacherEvent.ARRIVE:
            self.watch_liveliness(msg.teacher_id)
        if self.early_events is not None:
            self.early_events.append(msg)
            self.start_if_ready()
            return
        before = self.event_footprint()
        self.apply_event(msg)
        if self.event_footprint() != before:    # it took effect now, not at a later episode's start
            self.after_events()

    def event_footprint(self):
        """What a teacher event changes when it takes effect. An event for a later episode is published in
        that episode's status, so the statuses of a session do not depend on when its events were delivered
        (and a replay reproduces them exactly)."""
        return (tuple(self.learner.teachers), len(self.learner.merged_ids), tuple(self.learner.rejected.values()))

    def started(self):
        return self.learner is not None and self.learner.episode >= 0

    def apply_event(self, msg):
        teacher_id = msg.teacher_id
        if msg.kind == TeacherEvent.ARRIVE:
            leave = msg.leave_episode if msg.leave_episode > msg.episode else -1
            if leave >= 0:
                self.scheduled_leave[teacher_id] = leave
            self.left.discard(teacher_id)
            self.learner.arrive(teacher_id, msg.episode, leave)
        elif teacher_id not in self.left:
            self.left.add(teacher_id)
            # The LEAVE its ARRIVE announced is already scheduled, however early or late this message comes
            # (a replay can deliver it while earlier transitions still wait in the queue); a teacher quitting
            # before its announced episode leaves now.
            if msg.episode < self.scheduled_leave.get(teacher_id, msg.episode + 1):
                self.learner.leave(teacher_id, msg.episode)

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
        if teacher_id in self.alive_watch:
            return
        callbacks = SubscriptionEventCallbacks(liveliness=lambda status: self.on_liveliness(teacher_id, status))
        self.alive_watch[teacher_id] = self.create_subscription(
            Empty, qos.alive_topic(teacher_id), lambda msg: None, qos.ALIVE, event_callbacks=callbacks)
        self.after(LIVELINESS_MATCH_TIMEOUT_S, lambda: self.alive_watch[teacher_id].get_publisher_count() > 0
                   or self.declare_lost_if_present(teacher_id))

    def on_liveliness(self, teacher_id, status):
        if status.alive_count == 0 and status.alive_count_change < 0:
            self.after(LOST_GRACE_S, lambda: self.declare_lost_if_present(teacher_id))

    def after(self, seconds, callback):
        """Run `callback` once, `seconds` from now, in the executor."""
        def once():
            timer.cancel()
            self.destroy_timer(timer)
            callback()
        timer = self.create_timer(seconds, once)

    def declare_lost_if_present(self, teacher_id):
        if not self.started() or teacher_id in self.left or teacher_id not in self.learner.teachers:
            return
        self.left.add(teacher_id)
        episode = self.learner.episode
        self.get_logger().warn(f"teacher {teacher_id} lost (liveliness lapsed without LEAVE): merging its tables")
        self.learner.lost(teacher_id, episode)
        self.events.publish(convert.teacher_event(teacher_id, TeacherEvent.LOST, episode, self.now(),
                                                  description="liveliness lapsed without LEAVE"))
        self.after_events()

    # --- the step loop ------------------------------------------------------------------------------------
    def act(self):
        episode = self.learner.episode
        action = int(self.learner.act([self.state], self.stream.row(episode, self.step)[None])[0])
        self.taken = (episode, self.step, self.state, action)
        msg = Action(episode=episode, step=self.step, state=self.state, action=action,
                     present_teachers=self.learner.present_teachers())
        msg.header.stamp = self.now()
        self.actions.publish(msg)

    def on_transition(self, msg):
        if self.taken is None or (msg.episode, msg.step, msg.state, msg.action) != self.taken:
            self.rejected["transitions"] += 1
            return
        self.transition = msg
        self.learn_if_complete()

    def on_feedback(self, msg):
        key = (msg.episode, msg.step)
        if self.taken is not None and key == self.taken[:2]:
            self.held_feedback.setdefault(key, {})[msg.teacher_id] = msg
            self.learn_if_complete()
        elif self.started():
            self.apply_feedback(msg)            # on an earlier step, e.g. a person judging what they saw

    def apply_feedback(self, msg):
        self.learner.feedback(msg.teacher_id, [msg.state], [msg.action], [msg.value])
        self.latencies.append(time.time() - convert.stamp_seconds(msg.header.stamp))

    def learn_if_complete(self):
        msg = self.transition
        if msg is None:
            return
        held = self.held_feedback.get((msg.episode, msg.step), {})
        if not set(msg.feedback_from) <= set(held):
            return
        for feedback in self.held_feedback.pop((msg.episode, msg.step), {}).values():
            self.apply_feedback(feedback)
        self.learner.learn([msg.state], [msg.action], [msg.reward], [msg.next_state], [msg.done])
        self.transition = self.taken = None
        if msg.done or msg.truncated:
            self.publish_status()
            self.held_feedback = {key: value for key, value in self.held_feedback.items() if key[0] > msg.episode}
            present = self.learner.present_teachers()
            self.learner.begin_episode(msg.episode + 1)
            if present != self.learner.present_teachers():
                self.after_events()
            self.state, self.step = self.info.start_state, 0
        else:
            self.state, self.step = msg.next_state, msg.step + 1
        self.act()

    # --- status and persistence ---------------------------------------------------------------------------
    def publish_status(self):
        self.status.publish(convert.status_message(self.learner.status(), self.now(), self.rejected))

    def save(self):
        if self.p["tables_file"] and self.learner is not None:
            self.learner.save(self.p["tables_file"])

    def close(self):
        """Save the global tables and report how fast feedback was applied."""
        self.save()
        if self.latencies:
            ms = sorted(1000 * x for x in self.latencies)
            self.get_logger().info(f"applied {len(ms)} feedback messages; stamp to applied: median "
                                   f"{statistics.median(ms):.2f} ms, p95 {ms[int(0.95 * (len(ms) - 1))]:.2f} ms, "
                                   f"max {ms[-1]:.2f} ms")


def main(argv=None):
    return runtime.run("learner_node", __doc__, PARAMS, lambda options, source: LearnerNode(source), argv)


if __name__ == "__main__":
    sys.exit(main())

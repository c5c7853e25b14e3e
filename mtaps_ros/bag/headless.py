"""The observer of the headless runner (docs/DESIGN.md): `mtaps experiment --record DIR` writes one bag per
(condition, trial), DIR/CONDITION/trial_NNN/, with the topics, types and QoS of a live session, without
DDS. Time is synthetic: every message gets the next millisecond of its bag's clock, from 1 s on, so the
order of a bag is the order of the run."""
from pathlib import Path

from mtaps_ros import protocol, topics
from mtaps_ros.bag import qos
from mtaps_ros.bag.session import (TOPIC_ACTION, TOPIC_ENV_INFO, TOPIC_EVENTS, TOPIC_FEEDBACK, TOPIC_STATUS,
                                   TOPIC_TRANSITION)
from mtaps_ros.bag.writer import BagWriter

TOPIC_ENV_STATE = topics.ENV_STATE.name
CLOCK_START_NS = 1_000_000_000
CLOCK_TICK_NS = 1_000_000


def trial_bag_path(record_dir, condition, trial):
    return Path(record_dir) / condition / f"trial_{trial:03d}"


class SyntheticBag:
    """One trial's bag and its clock."""

    def __init__(self, path):
        self.writer = BagWriter(path)
        for topic, (type_name, profile) in qos.TOPICS.items():
            self.writer.add_topic(topic, type_name, [profile])
        self.now_ns = CLOCK_START_NS
        self.start_state, self.last, self.next_position, self.episode_reward = 0, None, None, 0.0

    def write(self, topic, message):
        self.now_ns += CLOCK_TICK_NS
        stamp = {"sec": self.now_ns // 10**9, "nanosec": self.now_ns % 10**9}
        self.writer.write_message(topic, {"header": {"stamp": stamp, "frame_id": ""}, **message}, self.now_ns)


class HeadlessRecorder:
    """Observer of core.experiment.run_condition for one condition: a SyntheticBag per trial, opened on its
    env_info call. Use as a context manager, or call close()."""

    def __init__(self, record_dir, condition, max_moves, episodes=0):
        self.record_dir, self.condition, self.max_moves = Path(record_dir), condition, max_moves
        self.episodes = episodes      # EnvState.episodes (0: not known to the writer)
        self.bags = {}

    def env_state(self, bag, phase, episode, step, state):
        """The live env's EnvState: RUNNING at each step it waits for, FINISHED after the last one."""
        bag.write(TOPIC_ENV_STATE, {"phase": phase, "episode": episode, "step": step, "state": state,
                                    "episodes": self.episodes or episode + 1, "episode_reward": bag.episode_reward,
                                    "step_period": 0.0})

    def env_info(self, trial, grid, gamma, true_q):
        bag = self.bags[trial] = SyntheticBag(trial_bag_path(self.record_dir, self.condition, trial))
        bag.write(TOPIC_ENV_INFO, {
            "map_name": grid.name, "map_text": grid.text, "rows": grid.rows, "cols": grid.cols,
            "num_actions": grid.num_actions, "start_state": grid.start, "max_moves": self.max_moves,
            "gamma": float(gamma), "true_q": [float(v) for v in true_q.ravel()]})
        bag.start_state = grid.start
        self.env_state(bag, protocol.RUNNING, 0, 0, grid.start)

    def teacher_event(self, trial, teacher_id, kind, episode, leave_episode, description):
        self.bags[trial].write(TOPIC_EVENTS, {
            "teacher_id": teacher_id, "kind": protocol.EVENT_CODES[kind], "episode": episode,
            "leave_episode": leave_episode, "description": description})

    def action(self, trial, episode, step, state, action, present_teachers):
        bag = self.bags[trial]
        if bag.next_position is not None:           # the episode that ended was not the last
            self.env_state(bag, protocol.RUNNING, *bag.next_position)
            bag.next_position = None
        bag.write(TOPIC_ACTION, {
            "episode": episode, "step": step, "state": state, "action": action,
            "present_teachers": list(present_teachers)})

    def feedback(self, trial, teacher_id, episode, step, state, action, value):
        self.bags[trial].write(TOPIC_FEEDBACK, {
            "teacher_id": teacher_id, "episode": episode, "step": step, "state": state, "action": action,
            "value": value})

    def transition(self, trial, episode, step, state, action, reward, next_state, done, truncated, feedback_from):
        self.bags[trial].write(TOPIC_TRANSITION, {
            "episode": episode, "step": step, "state": state, "action": action, "reward": reward,
            "next_state": next_state, "done": done, "truncated": truncated, "feedback_from": list(feedback_from)})
        bag = self.bags[trial]
        bag.last = (episode, step, next_state)
        if done or truncated:
            bag.episode_reward, bag.next_position = 0.0, (episode + 1, 0, bag.start_state)
        else:
            bag.episode_reward += reward
            self.env_state(bag, protocol.RUNNING, episode, step + 1, next_state)

    def learner_status(self, trial, episode, status):
        self.bags[trial].write(TOPIC_STATUS, status)

    def close(self):
        for bag in self.bags.values():
            if bag.next_position is not None:
                self.env_state(bag, protocol.FINISHED, *bag.last)
            bag.writer.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()

"""learner_node, env_node and oracle_teacher driven through their callbacks in this process, checked against
the headless runner step for step: the learner's Actions, the oracle's answers (core.teachers.answer) and the
env's Transitions (core.gridworld.env_step, done and truncation) are those of the runner's trial.

The nodes are the real classes, built with rclpy initialised on this test's own domain; every message one
node publishes is handed to the next one's callback directly (nothing is spun), so the session runs without
waiting on DDS. The slow DDS tests (test_session.py, test_faults.py) then only show the transport."""
import time

import numpy as np
import pytest
import rclpy
import yaml

from conftest import wait_for
from mtaps_ros.core.config import load_config
from mtaps_ros.core.experiment import run_condition
from mtaps_ros.core.gridworld import true_q
from mtaps_ros.nodes import convert
from mtaps_ros.nodes.env_node import EnvNode
from mtaps_ros.nodes.learner_node import LearnerNode
from mtaps_ros.nodes.oracle_teacher import OracleTeacher
from mtaps_interfaces.msg import Action, EnvInfo, EnvState, Feedback, TeacherEvent

EPISODES, TRIALS = 12, 4


def session_config(path, algorithm, teacher, trial):
    """A lockstep session of trial `trial`'s streams with one oracle `teacher` (a dict of its keys, the node
    name its "id"), also runnable by the runner as the condition "live". max_moves 6: some episodes are
    truncated, others end in a goal or a hole."""
    teacher_id = teacher.pop("id")
    path.write_text(yaml.safe_dump({
        "/**": {"ros__parameters": {"map": "env_a", "seed": 7, "trial": trial, "gamma": 0.9, "max_moves": 6}},
        "env_node": {"ros__parameters": {"mode": "lockstep", "episodes": EPISODES}},
        "learner_node": {"ros__parameters": {"algorithm": algorithm, "tau": 0.1, "theta": 0.05}},
        teacher_id: {"ros__parameters": teacher},
        "mtaps": {"ros__parameters": {"episodes": EPISODES, "trials": TRIALS, "teachers": [teacher_id],
                                      "conditions": {"live": {"algorithm": algorithm, "teachers": [teacher_id]}}}},
    }, sort_keys=False))
    return teacher_id


class Recorded:
    """The runner's observer calls of one trial, as tuples the nodes' messages are compared with."""

    def __init__(self, trial):
        self.trial, self.steps = trial, []

    def __getattr__(self, name):
        return lambda trial, *args: None

    def action(self, trial, episode, step, state, action, present):
        if trial == self.trial:
            self.steps.append(["action", episode, step, state, action, present])

    def feedback(self, trial, teacher_id, episode, step, state, action, value):
        if trial == self.trial:
            self.steps.append(["feedback", teacher_id, episode, step, state, action, value])

    def transition(self, trial, episode, step, state, action, reward, next_state, done, truncated, present):
        if trial == self.trial:
            self.steps.append(["transition", episode, step, state, action, reward, next_state, done, truncated])


@pytest.fixture
def ros_in_process(ros_env, monkeypatch):
    """rclpy initialised in this process (the default context, which the nodes use) on the test's domain,
    shut down after the test."""
    for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOG_DIR"):
        monkeypatch.setenv(key, ros_env[key])
    yield lambda args: rclpy.init(args=args)
    rclpy.try_shutdown()


def env_info(env):
    """The EnvInfo env_node publishes at start."""
    grid = env.grid
    return EnvInfo(map_name=grid.name, map_text=grid.text, rows=grid.rows, cols=grid.cols, start_state=grid.start,
                   num_actions=grid.num_actions, max_moves=env.p["max_moves"], gamma=env.p["gamma"],
                   true_q=true_q(grid, env.p["gamma"]).ravel().tolist())


def env_state(env):
    """The EnvState env_node publishes after a step: RUNNING at the step it waits for, or FINISHED."""
    if env.finished_at is None:
        return EnvState(phase=EnvState.RUNNING, episode=env.episode, step=env.step, state=env.state,
                        episodes=env.p["episodes"])
    return EnvState(phase=EnvState.FINISHED, episode=env.last.episode, step=env.last.step,
                    state=env.last.next_state, episodes=env.p["episodes"])


def drive_session(env, oracle, learner):
    """A lockstep session through the three nodes' callbacks, each message handed on as DDS would deliver it;
    returns the same tuples as Recorded."""
    seen = []
    oracle.on_env_info(env_info(env))
    arrive = convert.teacher_event(oracle.teacher_id, TeacherEvent.ARRIVE, oracle.join_episode, oracle.presence.stamp(),
                                   leave_episode=max(oracle.leave_episode, 0), description=oracle.describe())
    env.on_teacher_event(arrive)
    learner.on_teacher_event(arrive)
    learner.on_env_info(env_info(env))
    learner.on_env_state(env_state(env))

    def started():      # the learner's poll timer, which starts it once its endpoints matched the env's
        learner.on_poll()
        return learner.turn is not None
    wait_for(started, 5.0, message="the learner's first Action")
    while not learner.finished:
        turn, present = learner.turn, learner.learner.present_teachers()
        action = Action(episode=turn.episode, step=turn.step, state=turn.state, action=turn.action,
                        present_teachers=present)
        seen.append(["action", turn.episode, turn.step, turn.state, turn.action, present])
        env.on_action(action)
        if oracle.teacher_id in present:
            oracle.episode, oracle.step = turn.episode, turn.step   # what TeacherNode.on_action sets for respond()
            value = int(oracle.respond(turn.state, turn.action))
            seen.append(["feedback", oracle.teacher_id, turn.episode, turn.step, turn.state, turn.action, value])
            feedback = Feedback(teacher_id=oracle.teacher_id, episode=turn.episode, step=turn.step, state=turn.state,
                                action=turn.action, value=value)
            env.on_feedback(feedback)
            learner.on_feedback(feedback)
        moved = env.last
        assert (moved.episode, moved.step) == (turn.episode, turn.step), "the env did not step on the Action"
        seen.append(["transition", moved.episode, moved.step, moved.state, moved.action, moved.reward,
                     moved.next_state, moved.done, moved.truncated])
        learner.on_transition(moved)
        learner.on_env_state(env_state(env))
    assert env.finished_at is not None, "the learner finished before the env"
    return seen


@pytest.mark.parametrize("algorithm, teacher, trial", [
    ("dm_taps", {"id": "biased_right", "model": "biased", "prefer": "right", "likelihood": 0.8, "accuracy": 0.9,
                 "join_episode": 2, "leave_episode": 8}, 1),
    ("plain", {"id": "perfect", "model": "perfect", "likelihood": 0.6, "accuracy": 0.8}, 3),
])
def test_learner_env_and_oracle_callbacks_step_as_the_runner(tmp_path, ros_in_process, algorithm, teacher, trial):
    path = tmp_path / "session.yaml"
    teacher_id = session_config(path, algorithm, dict(teacher), trial)
    config = load_config(path)
    # the test hands the messages over itself: no transport whose senders need authenticating
    ros_in_process(["--ros-args", "--params-file", str(path), "-r", f"oracle_teacher:__node:={teacher_id}",
                    "-p", "env_node:authentication:=false", "-p", "learner_node:authentication:=false"])
    env, oracle, learner = EnvNode(str(path)), OracleTeacher(str(path)), LearnerNode(str(path))
    try:
        assert oracle.teacher_id == teacher_id
        live = drive_session(env, oracle, learner)
    finally:
        for node in (learner, oracle, env):
            node.destroy_node()
    assert not learner.refusals.counts and not env.refusals.counts, "every message was accepted"
    recorded = Recorded(trial)
    result = run_condition(config, "live", trial_ids=range(TRIALS), observer=recorded)
    assert len(live) == len(recorded.steps)
    for index, (node_step, runner_step) in enumerate(zip(live, recorded.steps)):
        assert node_step == runner_step, f"message {index}: the nodes give {node_step}, the runner {runner_step}"
    transitions = [step for step in live if step[0] == "transition"]
    assert sum(step[7] for step in transitions) + sum(step[8] for step in transitions) == EPISODES
    assert any(step[7] for step in transitions) and any(step[8] for step in transitions), "both ends: done, truncated"
    assert {step[-1] for step in live if step[0] == "feedback"} == {-1, 0, 1}, "the oracle's answers: all kinds"
    rewards = np.zeros(EPISODES)
    for step in transitions:
        rewards[step[1]] += step[5]
    np.testing.assert_array_equal(rewards, result.rewards[trial])
    np.testing.assert_array_equal([learner.rewards[episode] for episode in range(EPISODES)], result.rewards[trial])


@pytest.mark.parametrize("departure", [TeacherEvent.LEAVE, "lost"])
def test_a_departure_between_a_feedback_and_its_transition_keeps_that_feedback(tmp_path, ros_in_process, departure):
    """A person presses a key on the move just shown, then q (or dies), and the learner gets both before it
    learned that move: the press, held for the awaited step, is in the teacher's F when its tables are merged."""
    path = tmp_path / "session.yaml"
    session_config(path, "dm_taps", {"id": "alice", "model": "perfect"}, 0)
    settings = yaml.safe_load(path.read_text())
    settings["learner_node"]["ros__parameters"].update(update_f="identity", f_init="fresh")
    path.write_text(yaml.safe_dump(settings, sort_keys=False))
    ros_in_process(["--ros-args", "--params-file", str(path), "-p", "env_node:authentication:=false",
                    "-p", "learner_node:authentication:=false"])
    env, learner = EnvNode(str(path)), LearnerNode(str(path))
    try:
        arrive = convert.teacher_event("alice", TeacherEvent.ARRIVE, 0, learner.now(), description="human")
        env.on_teacher_event(arrive)
        learner.on_teacher_event(arrive)
        learner.on_env_info(env_info(env))
        learner.on_env_state(env_state(env))
        wait_for(lambda: learner.on_poll() or learner.turn is not None, 5.0, message="the learner's first Action")
        turn = learner.turn
        env.on_action(Action(episode=turn.episode, step=turn.step, state=turn.state, action=turn.action,
                             present_teachers=["alice"]))
        press = Feedback(teacher_id="alice", episode=turn.episode, step=turn.step, state=turn.state,
                         action=turn.action, value=Feedback.POSITIVE)
        env.on_feedback(press)
        learner.on_feedback(press)
        if departure == "lost":
            learner.declare_lost("alice")
        else:
            learner.on_teacher_event(convert.teacher_event("alice", departure, turn.episode, learner.now()))
        assert learner.learner.merged_ids == ["alice"]
        learner.on_transition(env.last)
        assert learner.turn is not None and learner.turn.id == (0, 1), "the step was learned and the next taken"
        expected = np.zeros_like(learner.learner.f_global)
        expected[0, turn.state, turn.action] = 1
        np.testing.assert_array_equal(learner.learner.f_global, expected)
        assert learner.applied["alice"]["positive"] == 1
    finally:
        for node in (learner, env):
            node.destroy_node()


def test_an_earlier_arrive_of_our_id_from_another_process_refuses_us_without_a_leave(ros_in_process):
    """Two processes with one teacher id, the second not yet aware of the first when it arrived: the first's
    ARRIVE (stamped earlier) refuses the second, which then sends no LEAVE; our own ARRIVE, and the learner's
    re-admission ARRIVE (stamped later), do not."""
    from rclpy.node import Node
    from builtin_interfaces.msg import Time
    from mtaps_ros.nodes.presence import Presence
    from mtaps_ros.nodes.runtime import BadInput
    ros_in_process(["--ros-args"])
    node = Node("second_alice")
    try:
        presence = Presence(node, "alice")
        presence.arrive(3, 0, "human")
        (ours,) = presence.stamps
        later = convert.teacher_event("alice", TeacherEvent.ARRIVE, 3, Time(sec=ours[0] + 5, nanosec=ours[1]))
        own = convert.teacher_event("alice", TeacherEvent.ARRIVE, 3, Time(sec=ours[0], nanosec=ours[1]))
        presence.on_teacher_event(own)
        presence.on_teacher_event(later)
        assert not presence.left
        earlier = convert.teacher_event("alice", TeacherEvent.ARRIVE, 0, Time(sec=ours[0] - 5, nanosec=ours[1]))
        with pytest.raises(BadInput, match="teacher id 'alice' is already teaching in this session"):
            presence.on_teacher_event(earlier)
        assert presence.left        # so its leave() on the way out publishes nothing
    finally:
        node.destroy_node()


def test_a_persons_keys_count_once_the_learner_lists_them_present(tmp_path, ros_in_process, monkeypatch):
    """The human teacher's ARRIVE and its Feedback travel on two topics with no order between them: a key sent
    before the learner applied the ARRIVE came from a teacher it did not know, and was refused (a first press in
    a fresh-clone run). So the teacher joins, and its keys count, once a LearnerStatus lists it present."""
    from mtaps_ros.nodes import human_teacher, runtime
    path = tmp_path / "session.yaml"
    session_config(path, "dm_taps", {"id": "alice", "model": "perfect"}, 0)
    args = ["--ros-args", "--params-file", str(path), "-p", "env_node:authentication:=false",
            "-p", "learner_node:authentication:=false"]
    monkeypatch.setattr(runtime, "_PARAMS_FILES", [])       # what the teacher's command line sets, undone after
    runtime.parse_command_line("human_teacher", human_teacher.__doc__, human_teacher.PARAMS, ["human_teacher"] + args)
    ros_in_process(args)
    env, learner, teacher = EnvNode(str(path)), LearnerNode(str(path)), human_teacher.HumanTeacher(str(path), "alice")
    statuses, sent = [], []
    learner.status.publish, teacher.feedback.publish = statuses.append, sent.append
    try:
        for node in (learner, teacher):
            node.on_env_info(env_info(env))
            node.on_env_state(env_state(env))
        wait_for(lambda: learner.on_poll() or learner.turn is not None, 5.0, message="the learner's first Action")
        wait_for(lambda: teacher.arrive_when_ready() or teacher.presence is not None, 5.0,
                 message="the teacher's ARRIVE, once the learner hears it")
        turn = learner.turn
        env.on_action(Action(episode=turn.episode, step=turn.step, state=turn.state, action=turn.action))
        teacher.on_transition(env.last)
        drawn = time.monotonic()
        teacher.mark_drawn(drawn)
        teacher.on_learner_status(statuses[-1])         # the learner's status at its start: nobody present
        teacher.on_key("+", drawn + 0.5)
        assert sent == [] and "not connected to the learner yet" in teacher.last_key
        assert "(not you yet: connecting)" in "\n".join(teacher.screen(drawn + 0.5))

        learner.on_teacher_event(convert.teacher_event("alice", TeacherEvent.ARRIVE, 0, learner.now(),
                                                       description="human"))
        teacher.on_learner_status(statuses[-1])
        assert teacher.joined and "teaching now: you" in "\n".join(teacher.screen(drawn + 0.6))
        teacher.on_key("+", drawn + 0.6)
        (press,) = sent
        learner.on_feedback(press)
        assert learner.refusals.counts["feedback"] == 0
        assert learner.turn.held["alice"].value == Feedback.POSITIVE
    finally:
        for node in (teacher, learner, env):
            node.destroy_node()


@pytest.mark.parametrize("hears", [True, False])
def test_a_teacher_that_hears_nothing_after_a_stall_says_so_and_leaves(ros_in_process, hears):
    """A teacher process stopped past the lease hears its LOST once it runs again; one that hears nothing at all
    is deaf (Fast DDS's shared-memory transport can leave a resumed process on the learner's host without its
    input): it would be admitted again by its heartbeat and make each step wait for it, so it leaves. Time is
    this test's clock, ticked as the presence's timer ticks."""
    from rclpy.node import Node
    from mtaps_ros.nodes import presence as membership, qos
    ros_in_process(["--ros-args"])
    node = Node("alice")
    try:
        presence, left = membership.Presence(node, "alice"), []
        presence.on_deaf = lambda: left.append(now[0])
        now = [100.0]
        presence.clock, presence.ticked_at = (lambda: now[0]), now[0]

        def run_for(seconds):
            for _ in range(round(seconds / qos.LIVELINESS_ASSERT_PERIOD_S)):
                now[0] += qos.LIVELINESS_ASSERT_PERIOD_S
                presence.watch_stall()
        now[0] += 10.0                          # stopped before it arrived: nothing to hear yet
        run_for(membership.HEAR_S + 1)
        assert left == [] and not presence.deaf
        presence.arrive(3, 0, "human")
        run_for(1.0)
        now[0] += membership.STALL_S            # stopped, then running again
        presence.watch_stall()
        if hears:
            presence.heard()                    # its LOST, or an EnvState
        run_for(membership.HEAR_S + 1)
        assert presence.deaf is not hears and len(left) == (0 if hears else 1)
    finally:
        node.destroy_node()

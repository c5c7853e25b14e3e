"""env_node and oracle_teacher driven through their callbacks in this process, checked against the headless
runner step for step: the env's Transitions (core.gridworld.env_step, done and truncation) and the oracle's
answers (core.teachers.answer) are those of the runner's trial.

The nodes are the real classes, built with rclpy initialised on this test's own domain (their publishers
exist, nobody subscribes); every message is handed to their callbacks directly, so the session runs without
waiting on DDS. The learner's side is the core Learner as a batch of one, called the way learner_node calls
it. The slow DDS tests (test_session.py, test_faults.py) then only show the transport."""
import numpy as np
import pytest
import rclpy
import yaml

from mtaps_ros.core.config import load_config
from mtaps_ros.core.experiment import run_condition
from mtaps_ros.core.learner import LEARNER_STREAM, Learner
from mtaps_ros.nodes.env_node import EnvNode
from mtaps_ros.nodes.oracle_teacher import OracleTeacher
from mtaps_ros.nodes.streams import StepStream
from mtaps_interfaces.msg import Action, EnvInfo, Feedback, TeacherEvent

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


def drive_session(env, oracle, config):
    """A lockstep session through the nodes' callbacks, the learner a core Learner of one as learner_node runs
    it; returns the same tuples as Recorded."""
    seen = []
    info = EnvInfo(map_name=env.grid.name, map_text=env.grid.text, rows=env.grid.rows, cols=env.grid.cols,
                   start_state=env.grid.start, num_actions=env.grid.num_actions, max_moves=env.p["max_moves"],
                   gamma=env.p["gamma"])
    oracle.on_env_info(info)
    env.on_teacher_event(TeacherEvent(kind=TeacherEvent.ARRIVE, teacher_id=oracle.teacher_id))
    learner = Learner(env.grid.num_states, env.grid.num_actions, config.conditions["live"].learner)
    learner.arrive(oracle.teacher_id, oracle.join_episode, oracle.leave_episode)
    stream = StepStream(config.shared.seed, config.shared.trial, LEARNER_STREAM, env.p["max_moves"])
    learner.begin_episode(0)
    while env.finished_at is None:
        episode, step, state = env.episode, env.step, env.state
        action = int(learner.act([state], stream.row(episode, step)[None])[0])
        present = learner.present_teachers()
        seen.append(["action", episode, step, state, action, present])
        env.on_action(Action(episode=episode, step=step, state=state, action=action, present_teachers=present))
        if oracle.teacher_id in present:
            oracle.episode, oracle.step = episode, step       # what TeacherNode.on_action sets before respond()
            value = int(oracle.respond(state, action))
            seen.append(["feedback", oracle.teacher_id, episode, step, state, action, value])
            env.on_feedback(Feedback(teacher_id=oracle.teacher_id, episode=episode, step=step, state=state,
                                     action=action, value=value))
            learner.feedback(oracle.teacher_id, [state], [action], [value])
        moved = env.last
        assert (moved.episode, moved.step) == (episode, step), "the env did not step on the answered Action"
        seen.append(["transition", moved.episode, moved.step, moved.state, moved.action, moved.reward,
                     moved.next_state, moved.done, moved.truncated])
        learner.learn([state], [action], [moved.reward], [moved.next_state], [moved.done])
        if moved.done or moved.truncated:
            learner.begin_episode(episode + 1)
    return seen


@pytest.mark.parametrize("algorithm, teacher, trial", [
    ("dm_taps", {"id": "biased_right", "model": "biased", "prefer": "right", "likelihood": 0.8, "accuracy": 0.9,
                 "join_episode": 2, "leave_episode": 8}, 1),
    ("plain", {"id": "perfect", "model": "perfect", "likelihood": 0.6, "accuracy": 0.8}, 3),
])
def test_env_and_oracle_callbacks_step_as_the_runner(tmp_path, ros_in_process, algorithm, teacher, trial):
    path = tmp_path / "session.yaml"
    teacher_id = session_config(path, algorithm, dict(teacher), trial)
    config = load_config(path)
    ros_in_process(["--ros-args", "--params-file", str(path), "-r", f"oracle_teacher:__node:={teacher_id}"])
    env, oracle = EnvNode(str(path)), OracleTeacher(str(path))
    try:
        assert oracle.teacher_id == teacher_id
        live = drive_session(env, oracle, config)
    finally:
        oracle.destroy_node()
        env.destroy_node()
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

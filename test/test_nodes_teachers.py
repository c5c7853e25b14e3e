"""Two oracles present at once both shape the learner; a kill -9 of one is detected through liveliness as
LOST within the liveliness lease + 1 s, and its tables are merged into the global ones."""
import signal
import time

import numpy as np

from conftest import wait_for
from mtaps_ros.nodes.qos import LIVELINESS_LEASE_S
from helpers.ros_observer import observing

CONFIG = """
/**:
  ros__parameters: {map: env_a, seed: 1, trial: 0, gamma: 0.9, max_moves: 40}
env_node:
  ros__parameters: {mode: lockstep, feedback_timeout: 1.0, episodes: 100000}
learner_node:
  ros__parameters: {algorithm: dm_taps, tau: 0.1, theta: 0.1, q_init: shared, f_init: fresh,
                    update_f: identity}
teacher_a:
  ros__parameters: {model: biased, prefer: right, likelihood: 0.9, join_episode: 0, leave_episode: -1}
teacher_b:
  ros__parameters: {model: biased, prefer: left, likelihood: 0.9, join_episode: 0, leave_episode: -1}
"""


def start_session(processes, config):
    args = ["--ros-args", "--params-file", config]
    processes.node("env_node", *args, "-p", "authentication:=false")
    teachers = {tid: processes.node("oracle_teacher", *args, "-r", f"__node:={tid}") for tid in ("teacher_a", "teacher_b")}
    learner = processes.node("learner_node", *args, "-p", "authentication:=false",
                             "-p", "wait_for_teachers:=[teacher_a, teacher_b]",
                             "-p", "wait_for_subscribers:=1")
    return teachers, learner


def feedback_after(log, teacher_id, episode, shape):
    """The sum of the feedback `teacher_id` gave after `episode`, as an F table."""
    table = np.zeros(shape)
    for row in log.feedback:
        if row["teacher_id"] == teacher_id and row["episode"] > episode:
            table[row["state"], row["action"]] += row["value"]
    return table


def test_two_teachers_shape_then_kill_9_is_lost_and_merged(tmp_path, ros_env, processes):
    config = tmp_path / "two_teachers.yaml"
    config.write_text(CONFIG)
    with observing(ros_env) as log:
        teachers, _ = start_session(processes, config)

        def both_shaping():
            status = log.status
            return status and status["episode"] >= 2 and \
                [t["teacher_id"] for t in status["teachers"]] == ["teacher_a", "teacher_b"] \
                and all(np.abs(t["f"]).sum() > 0 for t in status["teachers"]) and status
        wait_for(both_shaping, 60, message="a status where both teachers' F shape the policy")
        # The env collected both teachers' feedback on the same steps: the learner acted with both present.
        wait_for(lambda: any(row["feedback_from"] == ["teacher_a", "teacher_b"] for row in log.transitions), 10,
                 message="a step the env took after both teachers' feedback")

        # The learner's watch matches a heartbeat about 0.5 s after the ARRIVE; a teacher killed before that is
        # declared lost by the 3 s match timeout instead (slower), so give the match time before killing.
        time.sleep(1.5)
        processes.stop(teachers["teacher_b"], sig=signal.SIGKILL)
        last_seen = log.status
        killed_at = time.time()
        lost = wait_for(lambda: next((e for e in log.events if e["kind"] == "LOST"), None), LIVELINESS_LEASE_S + 5,
                        message="TeacherEvent LOST")
        assert lost["teacher_id"] == "teacher_b"
        detection = lost["stamp"] - killed_at
        print(f"LOST detected {detection:.2f} s after kill -9")
        assert detection < LIVELINESS_LEASE_S + 1.0     # the lease, the learner's 0.25 s grace, its poll

        merged = wait_for(lambda: next((s for s in log.statuses if s["merged_teacher_ids"] == ["teacher_b"]), None),
                          5, message="a status after the merge")
        assert [t["teacher_id"] for t in merged["teachers"]] == ["teacher_a"]
        shape = (merged["num_states"], merged["num_actions"])
        # update_f identity: the global F is now teacher_b's F: its table at the end of the last episode the
        # test saw before the kill, plus every feedback it gave after that episode.
        # The one message teacher_b had in flight when it was killed may have reached the test but not the learner.
        f_b = np.reshape(last_seen["teachers"][1]["f"], shape) + feedback_after(log, "teacher_b", last_seen["episode"], shape)
        difference = np.abs(np.reshape(merged["global_f"], shape) - f_b)
        assert np.abs(f_b).sum() > 0 and difference.sum() <= 1, difference
        steps_before = len(log.transitions)
        wait_for(lambda: len(log.transitions) > steps_before + 5 and log.transitions[-1]["feedback_from"] == ["teacher_a"],
                 30, message="the session going on with teacher_a alone")

"""nodes/teacher.py: a teacher written as one respond() method takes part in a session like an oracle, and
every teacher ends on the env's FINISHED: it logs "session over", sends LEAVE and exits 0."""
import subprocess

from conftest import ROOT, VENV, wait_for
from helpers.ros_observer import observing

FINISHED_PUBLISHER = """
import rclpy, time
from mtaps_interfaces.msg import EnvState
from mtaps_ros.nodes import dds_profile, qos
dds_profile.apply()
rclpy.init()
node = rclpy.create_node("finisher")
topic, profile = qos.TOPICS["env_state"]
node.create_publisher(EnvState, topic, profile).publish(EnvState(phase=EnvState.FINISHED, episode=20, episodes=20))
while rclpy.ok():
    rclpy.spin_once(node, timeout_sec=0.1)
"""


def test_a_one_method_teacher_teaches(ros_env, processes):
    processes.node("env_node", "--ros-args", "-p", "episodes:=100000", "-p", "authentication:=false")
    processes.start(VENV / "bin" / "python", ROOT / "test" / "scripts" / "cheering_teacher.py", "--ros-args", "-r",
                    "__node:=cheering", name="cheering")
    with observing(ros_env) as seen:
        processes.node("learner_node", "--ros-args", "-p", "authentication:=false", "-p", "wait_for_teachers:=[cheering]",
                       "-p", "wait_for_subscribers:=1")
        wait_for(lambda: len(seen.feedback) >= 30, 60, message="30 feedback messages")
        feedback, transitions = seen.feedback, seen.transitions
    assert {row["teacher_id"] for row in feedback} == {"cheering"}
    assert all(row["value"] == (1 if row["action"] == 1 else 0) for row in feedback)
    assert all(row["feedback_from"] == ["cheering"] for row in transitions)


def test_a_teacher_leaves_and_exits_0_when_the_session_is_finished(ros_env, processes):
    processes.node("env_node", "--ros-args", "-p", "episodes:=100000", "-p", "authentication:=false")
    with observing(ros_env) as seen:
        teacher = processes.node("oracle_teacher", "--ros-args", "-r", "__node:=judge")
        wait_for(lambda: any(e["kind"] == "ARRIVE" for e in seen.events), 30, message="the ARRIVE")
        assert teacher.poll() is None
        processes.start(VENV / "bin" / "python", "-c", FINISHED_PUBLISHER, name="finisher")
        assert teacher.wait(30) == 0
        wait_for(lambda: any(e["kind"] == "LEAVE" for e in seen.events), 10, message="the LEAVE")
    assert "session over" in teacher.log_path.read_text()

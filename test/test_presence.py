"""A teacher that sees its own LOST while it still runs (a link cut and restored) ARRIVEs again when the learner
has not admitted it again within a lease; one the learner admitted again (an ARRIVE for it) does not. Real
processes: env_node, an oracle teacher, a sender of TeacherEvents, and the observer."""
import sys
import time
from pathlib import Path

import pytest

from conftest import wait_for
from mtaps_ros.nodes.qos import LIVELINESS_LEASE_S
from helpers.ros_observer import observing

DEMO = Path(__file__).resolve().parent.parent / "config" / "sessions" / "demo.yaml"
TEACHER = "biased_right"
# Publishes the TeacherEvents named on its command line (LOST or ARRIVE of TEACHER at episode 3) once the teacher,
# the env and the observer are matched, as the learner would, and waits until they are acknowledged.
SENDER = """
import sys, time
import rclpy
from rclpy.duration import Duration
from mtaps_interfaces.msg import TeacherEvent
from mtaps_ros.nodes import convert, dds_profile, qos
dds_profile.apply()
rclpy.init()
node = rclpy.create_node("learner_stand_in")
events = qos.publisher(node, TeacherEvent, "teacher_events")
deadline = time.monotonic() + 30
while events.get_subscription_count() < 3 and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
for kind in sys.argv[1:]:
    events.publish(convert.teacher_event("%s", getattr(TeacherEvent, kind), 3, node.get_clock().now().to_msg()))
events.wait_for_all_acked(Duration(seconds=5))
time.sleep(0.5)
""" % TEACHER


def teacher_arrivals(log):
    return [e for e in log.events if e["kind"] == "ARRIVE" and e["teacher_id"] == TEACHER
            and e["description"] != ""]


@pytest.mark.parametrize("events, arrives_again", [(["LOST"], True), (["LOST", "ARRIVE"], False)],
                         ids=["not_admitted", "admitted_by_the_learner"])
def test_a_teacher_lost_while_running_arrives_again_unless_admitted(ros_env, processes, events, arrives_again):
    with observing(ros_env) as log:
        processes.node("env_node", "--ros-args", "--params-file", DEMO, "-p", "authentication:=false")
        processes.node("oracle_teacher", "--ros-args", "--params-file", DEMO, "-r", f"__node:={TEACHER}")
        first = wait_for(lambda: teacher_arrivals(log), 30, message="the teacher's ARRIVE")
        before = time.time()
        sender = processes.start(sys.executable, "-c", SENDER, *events, name="sender")
        assert sender.wait(60) == 0, sender.log_path.read_text()
        if arrives_again:
            again = wait_for(lambda: teacher_arrivals(log)[1:], LIVELINESS_LEASE_S + 10, message="ARRIVE again")
            assert again[0]["episode"] == 3 and again[0]["description"] == first[0]["description"]
            assert again[0]["stamp"] - before >= LIVELINESS_LEASE_S       # it gave the learner a lease first
        else:
            time.sleep(LIVELINESS_LEASE_S + 2.0)
            assert teacher_arrivals(log) == first

"""Every /mtaps topic of a session: name, message type and QoS (docs/DESIGN.md, Topics), in one table
without rclpy. The nodes build their rclpy profiles from it, and the recorder and the headless bag writer
their rosbag2 QoS dicts, so a live session, its recording and a headless run always agree (a mismatch in
durability or reliability silently drops messages)."""
from dataclasses import dataclass


@dataclass(frozen=True)
class Topic:
    name: str
    type_name: str                  # pkg/msg/Type
    depth: int                      # keep_last depth; every topic is reliable
    transient_local: bool = False   # late joiners (and bags) still get what was published before


ACTION = Topic("/mtaps/action", "mtaps_interfaces/msg/Action", 100)
TRANSITION = Topic("/mtaps/transition", "mtaps_interfaces/msg/Transition", 100)
FEEDBACK = Topic("/mtaps/feedback", "mtaps_interfaces/msg/Feedback", 100)
# Deep enough for a burst of 1000 ARRIVEs from one publisher to lose none (test/test_faults.py measures it):
# a reliable keep_last writer drops its oldest unacknowledged sample once its history is full.
TEACHER_EVENTS = Topic("/mtaps/teacher_events", "mtaps_interfaces/msg/TeacherEvent", 1000, transient_local=True)
STATUS = Topic("/mtaps/learner/status", "mtaps_interfaces/msg/LearnerStatus", 10)
ENV_INFO = Topic("/mtaps/env/info", "mtaps_interfaces/msg/EnvInfo", 1, transient_local=True)
ENV_STATE = Topic("/mtaps/env/state", "mtaps_interfaces/msg/EnvState", 1, transient_local=True)

# by the short names the nodes use
BY_KEY = {"action": ACTION, "transition": TRANSITION, "feedback": FEEDBACK, "teacher_events": TEACHER_EVENTS,
          "status": STATUS, "env_info": ENV_INFO, "env_state": ENV_STATE}

# Every run-time parameter change of a node (nodes/runtime.py LiveParameters), recorded with the session. Not in
# BY_KEY: the recorder finds it in the graph like an alive topic, and headless runs have no such changes.
PARAMETER_CHANGES = Topic("/mtaps/parameter_changes", "rcl_interfaces/msg/ParameterEvent", 100, transient_local=True)

# Topics beside the session protocol, not in BY_KEY (headless runs have none, and DDS Security grants follow
# BY_KEY): what viewers draw (mtaps_ros/markers.py), and the pace controls. The recorder records them too.
MARKERS = Topic("/mtaps/markers", "visualization_msgs/msg/MarkerArray", 1, transient_local=True)
PACE = Topic("/mtaps/env/control", "mtaps_interfaces/msg/PaceControl", 100)
BESIDE = {"markers": MARKERS, "pace": PACE}

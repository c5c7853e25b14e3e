"""A session on a real ROS 2 Jazzy install: `ros2 launch mtaps_ros session.launch.py`, the demo config by
default, another with `MTAPS_SESSION_CONFIG=FILE ros2 launch mtaps_ros session.launch.py`.

It mirrors `mtaps session` (mtaps_ros/session.py): env_node, learner_node and one oracle_teacher per entry
of the config's `mtaps.teachers`, every node reading the same params file. launch is not installable from
PyPI, so this file is not run here; `mtaps session` is the tested way to run a session."""
import os

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch_ros.actions import Node

DEFAULT_CONFIG = os.path.join(get_package_share_directory("mtaps_ros"), "config", "sessions", "demo.yaml")


def generate_launch_description():
    config = os.environ.get("MTAPS_SESSION_CONFIG", DEFAULT_CONFIG)
    with open(config) as handle:
        session = yaml.safe_load(handle)["mtaps"]["ros__parameters"]
    teachers = list(session.get("teachers", []))
    learner_parameters = [config, {"wait_for_teachers": teachers}] if teachers else [config]
    return LaunchDescription(
        [Node(package="mtaps_ros", executable="env_node", name="env_node",
              parameters=[config, {"episodes": session["episodes"]}]),
         Node(package="mtaps_ros", executable="learner_node", name="learner_node", parameters=learner_parameters)]
        + [Node(package="mtaps_ros", executable="oracle_teacher", name=teacher, parameters=[config])
           for teacher in teachers])

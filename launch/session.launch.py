"""A session on a real ROS 2 Jazzy install: `ros2 launch mtaps_ros session.launch.py`, the demo config by
default, another with `MTAPS_SESSION_CONFIG=FILE ros2 launch mtaps_ros session.launch.py`.

It mirrors `mtaps session` (mtaps_ros/session.py): env_node, learner_node and one oracle_teacher per entry
of the config's `mtaps.teachers`, every node reading the same params file. When env_node exits (its
episodes done), the teachers still running are stopped first (SIGINT: each sends LEAVE), and once every
teacher has ended the launch shuts down, which stops the learner after it merged their tables (it saves on
its way out). launch is not installable from PyPI, so this file is not run by the tests; `mtaps session` is
the tested way to run a session."""
import os
import signal

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import EmitEvent, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown, matches_action
from launch.events.process import SignalProcess
from launch_ros.actions import Node

DEFAULT_CONFIG = os.path.join(get_package_share_directory("mtaps_ros"), "config", "sessions", "demo.yaml")


def generate_launch_description():
    config = os.environ.get("MTAPS_SESSION_CONFIG", DEFAULT_CONFIG)
    with open(config) as handle:
        session = yaml.safe_load(handle)["mtaps"]["ros__parameters"]
    teacher_ids = list(session.get("teachers", []))
    learner_parameters = [config, {"wait_for_teachers": teacher_ids}] if teacher_ids else [config]
    env = Node(package="mtaps_ros", executable="env_node", name="env_node",
               parameters=[config, {"episodes": session["episodes"]}])
    learner = Node(package="mtaps_ros", executable="learner_node", name="learner_node",
                   parameters=learner_parameters)
    teachers = [Node(package="mtaps_ros", executable="oracle_teacher", name=teacher_id, parameters=[config])
                for teacher_id in teacher_ids]
    ended, env_ended = set(), []
    shutdown = EmitEvent(event=Shutdown(reason="the session is over"))

    def after_a_teacher(event, context):
        ended.add(event.action)
        return [shutdown] if env_ended and len(ended) == len(teachers) else None

    def stop_teachers(event, context):
        env_ended.append(True)
        running = [t for t in teachers if t not in ended]
        if not running:
            return [shutdown]
        return [EmitEvent(event=SignalProcess(signal_number=signal.SIGINT, process_matcher=matches_action(t)))
                for t in running]

    handlers = [RegisterEventHandler(OnProcessExit(target_action=env, on_exit=stop_teachers))]
    handlers += [RegisterEventHandler(OnProcessExit(target_action=t, on_exit=after_a_teacher)) for t in teachers]
    return LaunchDescription([env, *teachers, learner, *handlers])

"""A session on a real ROS 2 Jazzy install: `ros2 launch mtaps_ros session.launch.py`, the demo config by
default, another with `MTAPS_SESSION_CONFIG=FILE ros2 launch mtaps_ros session.launch.py`.

It mirrors `mtaps session` (mtaps_ros/cli/session.py): env_node, learner_node and one oracle_teacher per entry
of the config's `mtaps.teachers`, every node reading the same params file. At the session's end every node
exits 0 by itself (the teachers and the learner on the env's FINISHED, the learner merging and saving the
teachers still present; env_node once the learner is gone) and the launch ends with them. When env_node
exits, a teacher still running is stopped (SIGINT: it sends LEAVE) before the learner: at once when the env
failed, after TEACHER_GRACE_S when it ended the session (a teacher leaving by itself is not signalled in its
exit), and once every teacher has ended the launch shuts down, which stops the learner after it merged their
tables (it saves on its way out). On Ctrl-C launch signals every node at once; the learner then merges the
teachers still present before it saves. launch is not installable from PyPI, so this file is run by hand
only (with launch built from its sources); `mtaps session` is the tested way to run a session.

Teachers are authenticated as under `mtaps session` (mtaps_ros/session_auth.py, docs/security.md): the
oracles' keys are made in MTAPS_KEYSTORE (default ~/.ros/mtaps_keys) when missing, and every node is given
the keystore or its key, the allow-list and one session nonce; `/**: authentication: false` in the config
turns it off."""
import os
import signal

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import EmitEvent, OpaqueFunction, RegisterEventHandler, TimerAction
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown, matches_action
from launch.events.process import SignalProcess
from launch_ros.actions import Node

from mtaps_ros.core.config import load_config
from mtaps_ros.session_auth import session_auth

DEFAULT_CONFIG = os.path.join(get_package_share_directory("mtaps_ros"), "config", "sessions", "demo.yaml")
DEFAULT_KEYSTORE = os.path.join("~", ".ros", "mtaps_keys")
# A teacher leaves by itself on the env's FINISHED and exits within about 4 s (it first waits up to 2 s for its
# Feedback, then its LEAVE, to be acknowledged); only one still running this long after the env ended is stopped.
TEACHER_GRACE_S = 6.0


def generate_launch_description():
    config = os.environ.get("MTAPS_SESSION_CONFIG", DEFAULT_CONFIG)
    with open(config) as handle:
        session = yaml.safe_load(handle)["mtaps"]["ros__parameters"]
    teacher_ids = list(session.get("teachers", []))
    auth = session_auth(load_config(config), os.path.expanduser(os.environ.get("MTAPS_KEYSTORE", DEFAULT_KEYSTORE)))
    admission = {"session_nonce": auth.nonce, **({"allowed_teachers": auth.allowed} if auth.allowed else {}),
                 **({"keystore": auth.keystore} if auth.on else {})}
    learner_parameters = [config, admission, *([{"wait_for_teachers": teacher_ids}] if teacher_ids else [])]
    env = Node(package="mtaps_ros", executable="env_node", name="env_node",
               parameters=[config, admission, {"episodes": session["episodes"]}])
    learner = Node(package="mtaps_ros", executable="learner_node", name="learner_node",
                   parameters=learner_parameters)
    teachers = [Node(package="mtaps_ros", executable="oracle_teacher", name=teacher_id,
                     parameters=[config, {"session_nonce": auth.nonce,
                                          **({"key_file": str(auth.keys_path(teacher_id))} if auth.on else {})}])
                for teacher_id in teacher_ids]
    ended, env_ended = set(), []
    shutdown = EmitEvent(event=Shutdown(reason="the session is over"))

    def after_a_teacher(event, context):
        ended.add(event.action)
        return [shutdown] if env_ended and len(ended) == len(teachers) else None

    def stop_running_teachers(context=None):
        running = [t for t in teachers if t not in ended]
        if not running:
            return [shutdown]
        return [EmitEvent(event=SignalProcess(signal_number=signal.SIGINT, process_matcher=matches_action(t)))
                for t in running]

    def stop_teachers(event, context):
        env_ended.append(True)
        if context.is_shutdown:         # Ctrl-C: launch signals every node already
            return None
        if event.returncode != 0 or len(ended) == len(teachers):
            return stop_running_teachers()
        return [TimerAction(period=TEACHER_GRACE_S, actions=[OpaqueFunction(function=stop_running_teachers)])]

    handlers = [RegisterEventHandler(OnProcessExit(target_action=env, on_exit=stop_teachers))]
    handlers += [RegisterEventHandler(OnProcessExit(target_action=t, on_exit=after_a_teacher)) for t in teachers]
    return LaunchDescription([env, *teachers, learner, *handlers])

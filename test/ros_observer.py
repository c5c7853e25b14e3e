"""A test's own view of the /mtaps topics: the session's observer node, run in this process on the test's
DDS domain, spinning in a thread, filling a SessionLog the test reads."""
import contextlib
import os
import threading

import mtaps_ros.nodes  # noqa: F401  (the DDS set-up of every mtaps process, before rclpy)
import rclpy
from rclpy.executors import SingleThreadedExecutor

from mtaps_ros.session import SessionLog, make_observer

ROS_KEYS = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOG_DIR")


@contextlib.contextmanager
def observing(ros_env):
    saved = {key: os.environ.get(key) for key in ROS_KEYS}
    os.environ.update({key: ros_env[key] for key in ROS_KEYS})
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    log = SessionLog(episodes=10 ** 6)
    node = make_observer(log, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    thread = threading.Thread(target=spin_until_shutdown, args=(executor,), daemon=True)
    thread.start()
    try:
        yield log
    finally:
        rclpy.shutdown(context=context)
        thread.join(5)
        node.destroy_node()
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def spin_until_shutdown(executor):
    with contextlib.suppress(Exception):
        executor.spin()

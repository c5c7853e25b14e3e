"""The one use of the ROS PyPI wheels' private bootstrap: ros-wheels-bootstrapper's .pth re-executes Python
once with LD_LIBRARY_PATH extended and marks the environment with GUARD. A child started from a test or a
benchmark must bootstrap for itself (it may be another venv's Python), so its environment drops the mark."""
import os
import sys

GUARD = "_ROS_WHEELS_BOOTSTRAP_COMPLETE"


def child_environment(**variables: str) -> dict:
    """os.environ with `variables` set, AMENT_PREFIX_PATH at this venv (the wheels do not set it; ament index
    look-ups need it), and without the bootstrap mark."""
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix, **variables)
    env.pop(GUARD, None)
    return env

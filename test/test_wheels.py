"""The wheels' private bootstrap guard, used only through mtaps_ros/wheels.py: fails loudly when the pinned
bootstrapper no longer sets or reads it."""
from importlib.util import find_spec
from pathlib import Path

from mtaps_ros import wheels


def test_the_bootstrapper_still_guards_its_re_exec_with_the_variable_the_adapter_drops():
    source = Path(find_spec("ros_wheels_bootstrapper").origin).read_text()
    assert f"os.environ.get('{wheels.GUARD}')" in source and f"new_env['{wheels.GUARD}'] = '1'" in source, (
        "ros-wheels-bootstrapper changed its guard: update mtaps_ros/wheels.py")


def test_a_child_environment_drops_the_guard_and_names_this_venv(monkeypatch):
    monkeypatch.setenv(wheels.GUARD, "1")
    env = wheels.child_environment(ROS_DOMAIN_ID="7")
    assert wheels.GUARD not in env and env["ROS_DOMAIN_ID"] == "7" and env["AMENT_PREFIX_PATH"]

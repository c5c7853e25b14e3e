"""The package is installed the way `ros2 run` finds it: the ament index names the prefix, and every
executable is PREFIX/lib/mtaps_ros/<exe> and answers --help."""
import os
import subprocess

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory

from conftest import VENV

EXECUTABLES = ["env_node", "learner_node", "oracle_teacher", "human_teacher", "recorder", "mtaps"]


@pytest.fixture(autouse=True)
def ament_prefix(monkeypatch):
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(VENV))


def test_ament_index_names_the_venv_as_prefix_of_both_packages():
    assert os.path.samefile(get_package_prefix("mtaps_ros"), VENV)
    assert os.path.samefile(get_package_prefix("mtaps_interfaces"), VENV)
    share = get_package_share_directory("mtaps_ros")
    assert os.path.isfile(os.path.join(share, "package.xml"))
    assert os.path.isfile(os.path.join(share, "config", "sessions", "demo.yaml"))


@pytest.mark.parametrize("exe", EXECUTABLES)
def test_executable_in_lib_answers_help(exe, ros_env):
    path = os.path.join(get_package_prefix("mtaps_ros"), "lib", "mtaps_ros", exe)
    assert os.access(path, os.X_OK), f"{path} is not an executable"
    done = subprocess.run([path, "--help"], env=ros_env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "usage" in done.stdout.lower()
    assert "Traceback" not in done.stdout + done.stderr

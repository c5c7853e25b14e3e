"""Bad input to a node or a session: one clear line naming the file or parameter, exit code 2, no traceback.
Good input: every parameter of core/params.py is declared with a descriptor."""
import subprocess

import pytest

from conftest import EXE_DIR, VENV


def run(cmd, ros_env):
    return subprocess.run([str(c) for c in cmd], env=ros_env, capture_output=True, text=True, timeout=60,
                          stdin=subprocess.DEVNULL)


@pytest.mark.parametrize("args, named", [
    (["-p", "gamma:=2.0"], "gamma"),
    (["-p", "mode:=fast"], "mode"),
    (["-p", "episodes:=-3"], "episodes"),
    (["-p", "max_moves:=many"], "max_moves"),
    (["-p", "map:=no_such_map"], "no_such_map"),
])
def test_env_node_refuses_bad_parameters(args, named, ros_env):
    done = run([EXE_DIR / "env_node", "--ros-args", *args], ros_env)
    assert done.returncode == 2, done.stdout + done.stderr
    assert named in done.stderr and "Traceback" not in done.stderr + done.stdout


def test_bad_value_in_params_file_names_the_file(tmp_path, ros_env):
    config = tmp_path / "bad.yaml"
    config.write_text("learner_node:\n  ros__parameters: {tau: -1.0}\n")
    done = run([EXE_DIR / "learner_node", "--ros-args", "--params-file", config], ros_env)
    assert done.returncode == 2
    assert str(config) in done.stderr and "tau" in done.stderr and "Traceback" not in done.stderr


def test_session_refuses_a_bad_config(tmp_path, ros_env):
    config = tmp_path / "bad_session.yaml"
    config.write_text("env_node:\n  ros__parameters: {mode: sideways}\n")
    done = run([VENV / "bin" / "mtaps", "session", config], ros_env)
    assert done.returncode == 2
    assert str(config) in done.stderr and "mode" in done.stderr and "Traceback" not in done.stderr


def test_help_lists_every_parameter_with_its_range(ros_env):
    from mtaps_ros.core import params
    done = run([EXE_DIR / "oracle_teacher", "--help"], ros_env)
    assert done.returncode == 0
    for param in params.SHARED + params.TEACHER:
        assert f"  {param.name} ({param.allowed()}" in done.stdout

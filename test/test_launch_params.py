"""What `ros2 launch` hands a node: launch/session.launch.py gives the learner `wait_for_teachers` as a dict, and
launch_ros writes such parameters to a file with yaml.dump after turning every list into a tuple, so the file
says `!!python/tuple`. The learner must start from it with the value (issue 11: under `ros2 launch` it exited 2,
"not valid YAML", and the session never started). launch is not installable here: the file is written as
launch_ros (jazzy, launch_ros/actions/node.py) writes it."""
import yaml

from test_live_params import param_calls


def launch_ros_params_file(path, params):
    """A params file as launch_ros writes one for a node's dict parameters (a node with no namespace given)."""
    normalised = {name: tuple(value) if isinstance(value, list) else value for name, value in params.items()}
    path.write_text(yaml.dump({"/**": {"ros__parameters": normalised}}, default_flow_style=False))
    return path


def test_a_node_starts_from_the_params_file_ros2_launch_writes(tmp_path, ros_env, processes):
    written = launch_ros_params_file(tmp_path / "launch_params_x", {"wait_for_teachers": ["alpha", "beta"]})
    assert "!!python/tuple" in written.read_text()
    learner = processes.node("learner_node", "--ros-args", "--params-file", written,
                             "-p", "authentication:=false")
    (got,) = param_calls(ros_env, ["get", "learner_node", "wait_for_teachers"])
    assert learner.poll() is None, learner.log_path.read_text()
    assert got["value"] == ["alpha", "beta"]


def test_the_launch_files_own_values_win_over_the_same_keys_in_the_config(tmp_path, ros_env, processes):
    """session.launch.py gives its own values (the learner's wait_for_teachers, the env's episodes) as dicts
    after the config, and launch_ros writes them under /** in a later file. A plain `-p NAME:=VALUE` loses to a
    config's `learner_node:` section (docs/DESIGN.md), but a later file's /** wins over it: the launch's value
    holds, as under `mtaps session`."""
    config = tmp_path / "session.yaml"
    config.write_text(yaml.safe_dump({"learner_node": {"ros__parameters": {"wait_for_teachers": ["from_config"],
                                                                            "authentication": False}}}))
    launched = launch_ros_params_file(tmp_path / "launch_params_x", {"wait_for_teachers": ["alpha", "beta"]})
    learner = processes.node("learner_node", "--ros-args", "--params-file", config, "--params-file", launched)
    (got,) = param_calls(ros_env, ["get", "learner_node", "wait_for_teachers"])
    assert learner.poll() is None, learner.log_path.read_text()
    assert got["value"] == ["alpha", "beta"]

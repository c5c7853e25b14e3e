"""The params-file loader: shipped configs load, bad values are refused naming the file, key and range."""

import pytest
import yaml

from mtaps_ros.core import params as param_table
from mtaps_ros.core.config import ConfigError, config_dir, load_config, resolve_map, scaled_schedule

EXPERIMENTS = config_dir() / "experiments"


@pytest.mark.parametrize("panel, map_name, theta, likelihood, accuracy", [
    ("fig2a", "env_a", 0.01, 0.9, 1.0), ("fig2b", "env_a", 0.1, 0.9, 1.0), ("fig2c", "env_b", 0.01, 0.7, 0.8)])
def test_shipped_panels_match_the_issue_table(panel, map_name, theta, likelihood, accuracy):
    config = load_config(EXPERIMENTS / f"{panel}.yaml")
    assert config.shared.map == map_name and config.trials == 40 and config.shared.max_moves == 40
    assert set(config.conditions) == {"naive", "single", "dm_taps"}
    for condition in config.conditions.values():
        assert condition.learner.theta == theta and condition.learner.learning_rate == 0.7
        assert condition.learner.confidence == 1.0
        for teacher_id in condition.teachers:
            assert config.teachers[teacher_id].likelihood == likelihood
            assert config.teachers[teacher_id].accuracy == accuracy
    assert config.conditions["naive"].learner.algorithm == "plain"
    assert config.conditions["single"].teachers == ("perfect",)
    right, left = config.teachers["biased_right"], config.teachers["biased_left"]
    assert right.leave_episode == left.join_episode == config.episodes // 2
    assert (right.rows == (0, 1)) == (map_name == "env_b")
    config.load_grid()


def write(tmp_path, document):
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


def base_document():
    return yaml.safe_load((EXPERIMENTS / "smoke.yaml").read_text())


@pytest.mark.parametrize("section, key, value, message", [
    ("learner_node", "theta", 1.5, "learner_node.theta: out of range: 1.5; allowed: a double in [0.0, 1.0]"),
    ("learner_node", "algorithm", "sarsa", "learner_node.algorithm: not allowed: 'sarsa'; allowed: one of dm_taps"),
    ("learner_node", "tau", "hot", "learner_node.tau: not a number"),
    ("/**", "max_moves", 2.5, "/**.max_moves: not an integer"),
    ("/**", "seed", -3, "/**.seed: out of range"),
    ("biased_left", "prefer", "up", "biased_left.prefer: not allowed: 'up'"),
    ("biased_left", "rows", [0, "x"], "biased_left.rows: not a list of integers"),
    ("perfect", "likelihood", True, "perfect.likelihood: not a number"),
    ("learner_node", "thetta", 0.1, "learner_node: unknown key 'thetta'"),
])
def test_bad_values_are_refused_naming_file_key_and_allowed_values(tmp_path, section, key, value, message):
    document = base_document()
    document[section]["ros__parameters"][key] = value
    path = write(tmp_path, document)
    with pytest.raises(ConfigError) as error:
        load_config(path)
    assert str(error.value).startswith(str(path)) and message in str(error.value)


@pytest.mark.parametrize("change, message", [
    (lambda d: d["mtaps"]["ros__parameters"]["conditions"]["naive"].update(teachers=["nobody"]),
     "mtaps.conditions.naive.teachers: 'nobody' has no teacher section"),
    (lambda d: d["mtaps"]["ros__parameters"]["conditions"]["naive"].update(theta=2.0),
     "mtaps.conditions.naive.theta: out of range"),
    (lambda d: d["mtaps"]["ros__parameters"]["conditions"]["naive"].update(colour="red"),
     "mtaps.conditions.naive: unknown key 'colour'"),
    (lambda d: d["/**"]["ros__parameters"].update(map="env_zz"), "/**.map: no map file"),
    (lambda d: d.update(learner_node={"theta": 0.1}), "section 'learner_node' needs a 'ros__parameters'"),
])
def test_bad_structure_is_refused_naming_the_key(tmp_path, change, message):
    document = base_document()
    change(document)
    with pytest.raises(ConfigError, match=message.replace("*", r"\*")):
        load_config(write(tmp_path, document))


def test_unreadable_and_non_yaml_files_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.yaml")
    (tmp_path / "broken.yaml").write_text("a: [b")
    with pytest.raises(ConfigError, match="broken.yaml: not valid YAML"):
        load_config(tmp_path / "broken.yaml")


def test_defaults_come_from_the_params_table(tmp_path):
    document = {"perfect": {"ros__parameters": {"model": "perfect"}},
                "mtaps": {"ros__parameters": {"conditions": {"single": {"teachers": ["perfect"]}}}}}
    config = load_config(write(tmp_path, document))
    learner_defaults = param_table.defaults("learner_node")
    assert config.learner.theta == learner_defaults["theta"] and config.learner.tau == learner_defaults["tau"]
    assert config.shared.gamma == param_table.defaults("shared")["gamma"] == config.learner.gamma
    assert config.teachers["perfect"].likelihood == param_table.defaults("teacher")["likelihood"]


def test_map_is_a_name_or_a_path_relative_to_the_config(tmp_path):
    assert resolve_map("env_b") == config_dir() / "maps" / "env_b.yaml"
    (tmp_path / "mine.yaml").write_text("grid: |\n  S.G\n")
    document = base_document()
    document["/**"]["ros__parameters"]["map"] = "mine.yaml"
    config = load_config(write(tmp_path, document))
    assert config.map_path == tmp_path / "mine.yaml" and config.load_grid().num_states == 3


def test_schedules_scale_with_the_episode_count():
    config = load_config(EXPERIMENTS / "fig2a.yaml")
    assert scaled_schedule(config.teachers["biased_right"], 100, 100) == (0, 50)
    assert scaled_schedule(config.teachers["biased_left"], 30, 100) == (15, -1)
    assert scaled_schedule(config.teachers["biased_right"], 7, 100) == (0, 4)


def test_every_param_has_what_a_ros_descriptor_needs():
    for group_name, params in param_table.GROUPS.items():
        for param in params:
            assert param.description and param.type in {
                "bool", "integer", "double", "string", "integer_array", "string_array", "mapping"}
            assert param.choices is None or param.default in param.choices
            if param.min is not None and param.default is not None and param.type in ("integer", "double"):
                assert param.min <= param.default <= param.max, (group_name, param.name)


def test_the_dataclasses_carry_exactly_the_tables_parameters_and_defaults():
    """Each default is written once, in core/params.py: the dataclasses take theirs from it."""
    from dataclasses import fields

    from mtaps_ros.core import params
    from mtaps_ros.core.config import SharedParams
    from mtaps_ros.core.learner import LearnerParams
    from mtaps_ros.core.teachers import TeacherParams

    learner = {p.name: p.default for p in params.LEARNER_NODE if p.name != "tables_file"}
    learner["gamma"] = params.group("shared")["gamma"].default
    assert {f.name: f.default for f in fields(LearnerParams)} == learner
    assert {f.name: f.default for f in fields(TeacherParams)} == params.defaults("teacher")
    assert {f.name: f.default for f in fields(SharedParams)} == params.defaults("shared")

"""Load a ROS 2 parameters file (docs/DESIGN.md) into validated dataclasses, with defaults from params.py.

Every refusal is a ConfigError naming the file, the key and what is allowed."""
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path

import yaml

from mtaps_ros.core import params as param_table
from mtaps_ros.core.gridworld import load_map
from mtaps_ros.core.learner import LearnerParams
from mtaps_ros.core.teachers import TeacherModel, teacher_params

SHARED_SECTION, ENV_SECTION, LEARNER_SECTION, MTAPS_SECTION = "/**", "env_node", "learner_node", "mtaps"
NODE_SECTIONS = (SHARED_SECTION, ENV_SECTION, LEARNER_SECTION, MTAPS_SECTION)
LEARNER_ONLY_KEYS = ("tables_file",) + tuple(p.name for p in param_table.LEARNER_LIVE)  # not LearnerParams fields


class ConfigError(ValueError):
    """A config file that cannot be run; the message names the file and the key."""


_SHARED_DEFAULT = param_table.defaults("shared")     # each default written once, in the parameter table


@dataclass(frozen=True)
class SharedParams:
    """The keys every node reads (the "/**" section); core/params.py's SHARED rows."""
    map: str = _SHARED_DEFAULT["map"]
    seed: int = _SHARED_DEFAULT["seed"]
    trial: int = _SHARED_DEFAULT["trial"]
    gamma: float = _SHARED_DEFAULT["gamma"]
    max_moves: int = _SHARED_DEFAULT["max_moves"]


@dataclass(frozen=True)
class Condition:
    """One experiment condition: the learner it runs and the teachers it is taught by."""
    name: str
    learner: LearnerParams
    teachers: tuple


@dataclass(frozen=True)
class Config:
    source: str
    shared: SharedParams
    map_path: Path
    env: dict
    learner: LearnerParams
    learner_node: dict  # every learner_node key, LearnerParams ones included
    teachers: dict  # teacher id -> TeacherParams
    episodes: int
    trials: int
    session_teachers: tuple
    conditions: dict  # name -> Condition
    other_sections: dict  # sections of nodes this loader does not know, left as they are
    move_cost_on_terminal: bool = False
    auth: dict = field(default_factory=dict)  # the /** section's auth keys (authentication, keystore, ...)
    people: tuple = ()  # mtaps.people: the persons who may teach, beside the oracles

    def load_grid(self):
        return load_map(self.map_path, move_cost_on_terminal=self.move_cost_on_terminal)


def config_dir():
    """config/ next to the source tree, else the installed share/mtaps_ros/config."""
    candidates = (Path(__file__).resolve().parents[2] / "config", Path(sys.prefix) / "share" / "mtaps_ros" / "config")
    for candidate in candidates:
        if (candidate / "maps").is_dir():
            return candidate
    return candidates[-1]


def resolve_map(value, relative_to=None):
    """A map name in config/maps/ (`env_a`), or a path to a map YAML (absolute, from cwd, or from the config)."""
    if "/" not in value and not value.endswith((".yaml", ".yml")):
        return config_dir() / "maps" / f"{value}.yaml"
    path = Path(value)
    if not path.is_absolute() and not path.exists() and relative_to is not None:
        path = Path(relative_to).parent / path
    return path


def check_value(param, value, where):
    """`value` converted to the param's type, or ConfigError naming `where` and the allowed values."""
    def refuse(what):
        return ConfigError(f"{where}: {what} {value!r}; allowed: {param.allowed()}")

    is_int = isinstance(value, int) and not isinstance(value, bool)
    if param.type == param_table.BOOL:
        if not isinstance(value, bool):
            raise refuse("not a bool:")
    elif param.type == param_table.INTEGER:
        if not is_int:
            raise refuse("not an integer:")
    elif param.type == param_table.DOUBLE:
        if not (is_int or isinstance(value, float)):
            raise refuse("not a number:")
        value = float(value)
    elif param.type == param_table.STRING:
        if not isinstance(value, str):
            raise refuse("not a string:")
    elif param.type == param_table.INTEGER_ARRAY:
        if not isinstance(value, list) or not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            raise refuse("not a list of integers:")
        for item in value:
            check_range(param, item, refuse)
        return tuple(value)
    elif param.type == param_table.STRING_ARRAY:
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise refuse("not a list of strings:")
        return tuple(value)
    elif param.type == param_table.MAPPING:
        if not isinstance(value, dict):
            raise refuse("not a mapping:")
        return value
    check_range(param, value, refuse)
    return value


def check_range(param, value, refuse):
    if param.choices is not None and value not in param.choices:
        raise refuse("not allowed:")
    if param.min is not None and not param.min <= value <= param.max:
        raise refuse("out of range:")


def validate_section(group_name, values, where):
    """The values of one section checked against a params.py group (or a tuple of groups), with defaults for
    missing keys."""
    if values is None:
        values = {}
    if not isinstance(values, dict):
        raise ConfigError(f"{where}: expected a mapping of parameters, got {type(values).__name__}")
    names = group_name if isinstance(group_name, tuple) else (group_name,)
    table = {key: param for name in names for key, param in param_table.group(name).items()}
    unknown = sorted(set(values) - set(table))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; known keys: {', '.join(table)}")
    return {name: check_value(param, values[name], f"{where}.{name}") if name in values else param.default
            for name, param in table.items()}


def ros_parameters(document, section, source):
    """The `ros__parameters` mapping of one top-level section (empty when the section is absent)."""
    if section not in document:
        return {}
    body = document[section]
    if not isinstance(body, dict) or "ros__parameters" not in body:
        raise ConfigError(f"{source}: section {section!r} needs a 'ros__parameters' mapping")
    return body["ros__parameters"]


def learner_params(values, gamma):
    """LearnerParams from learner_node values (already validated) and the shared gamma."""
    fields = {key: value for key, value in values.items() if key not in LEARNER_ONLY_KEYS}
    return LearnerParams(gamma=gamma, **fields)


def load_config(path):
    """A validated Config from a ROS params file; ConfigError naming the file and key on any problem."""
    source = str(path)
    try:
        document = yaml.safe_load(Path(path).read_text())
    except OSError as error:
        raise ConfigError(f"{source}: cannot read the config ({error.strerror})") from None
    except yaml.YAMLError as error:
        raise ConfigError(f"{source}: not valid YAML ({error})") from None
    if not isinstance(document, dict):
        raise ConfigError(f"{source}: a params file is a mapping of node sections")
    shared_values = validate_section(("shared", "auth"), ros_parameters(document, SHARED_SECTION, source),
                                     f"{source}: {SHARED_SECTION}")
    auth = {name: shared_values.pop(name) for name in param_table.group("auth")}
    shared = SharedParams(**shared_values)
    env = validate_section("env_node", ros_parameters(document, ENV_SECTION, source), f"{source}: {ENV_SECTION}")
    learner_node = validate_section(("learner_node", "learner_live"), ros_parameters(document, LEARNER_SECTION, source),
                                    f"{source}: {LEARNER_SECTION}")
    mtaps = validate_section("mtaps", ros_parameters(document, MTAPS_SECTION, source), f"{source}: {MTAPS_SECTION}")
    teachers, other_sections = {}, {}
    named_teachers = set(mtaps["teachers"] or ())
    for condition in (mtaps["conditions"] or {}).values():
        if isinstance(condition, dict) and isinstance(condition.get("teachers"), list):
            named_teachers |= set(map(str, condition["teachers"]))
    for section in document:
        if section in NODE_SECTIONS:
            continue
        values = ros_parameters(document, section, source)
        if section in named_teachers or (isinstance(values, dict) and "model" in values):
            teachers[section] = teacher_params(validate_section("teacher", values, f"{source}: {section}"))
        else:
            other_sections[section] = document[section]
    learner = learner_params(learner_node, shared.gamma)
    conditions = {name: parse_condition(name, spec, learner, teachers, f"{source}: mtaps.conditions.{name}")
                  for name, spec in (mtaps["conditions"] or {}).items()}
    for teacher_id in mtaps["teachers"] or ():
        if teacher_id not in teachers:
            raise ConfigError(f"{source}: mtaps.teachers names {teacher_id!r}, which has no section")
    map_path = resolve_map(shared.map, relative_to=path)
    if not map_path.is_file():
        raise ConfigError(f"{source}: /**.map: no map file {str(map_path)!r} for {shared.map!r}")
    return Config(source=source, shared=shared, map_path=map_path, env=env, learner=learner,
                  learner_node=learner_node, teachers=teachers, episodes=mtaps["episodes"], trials=mtaps["trials"],
                  session_teachers=tuple(mtaps["teachers"] or ()), conditions=conditions,
                  other_sections=other_sections, move_cost_on_terminal=mtaps["move_cost_on_terminal"], auth=auth,
                  people=tuple(mtaps["people"] or ()))


def parse_condition(name, spec, learner, teachers, where):
    """A Condition: the learner_node keys it overrides and the teacher sections it uses."""
    if not isinstance(spec, dict):
        raise ConfigError(f"{where}: expected a mapping with 'teachers' and learner overrides")
    overrides = dict(spec)
    names = overrides.pop("teachers", None)
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ConfigError(f"{where}.teachers: expected a list of teacher section names, got {names!r}")
    for teacher_id in names:
        if teacher_id not in teachers:
            raise ConfigError(f"{where}.teachers: {teacher_id!r} has no teacher section in the file")
    table = param_table.group("learner_node")
    for key, value in overrides.items():
        if key not in table or key in LEARNER_ONLY_KEYS:
            raise ConfigError(f"{where}: unknown key {key!r}; a condition overrides learner_node keys")
        overrides[key] = check_value(table[key], value, f"{where}.{key}")
    return Condition(name=name, learner=replace(learner, **overrides), teachers=tuple(names))


def scaled_schedule(teacher, episodes, configured_episodes):
    """(join, leave) episodes of a teacher, scaled by episodes / configured_episodes when they differ."""
    if episodes == configured_episodes:
        return teacher.join_episode, teacher.leave_episode
    scale = episodes / configured_episodes
    leave = -1 if teacher.leave_episode < 0 else int(round(teacher.leave_episode * scale))
    return int(round(teacher.join_episode * scale)), leave


def teacher_from_description(description, grid, gamma, source="TeacherEvent.description"):
    """The TeacherModel that describe() wrote, on `grid`; ConfigError naming `source` and the key when the
    YAML is not a valid teacher."""
    try:
        values = yaml.safe_load(description) or {}
    except yaml.YAMLError as error:
        raise ConfigError(f"{source}: not valid YAML ({error})") from None
    return TeacherModel(teacher_params(validate_section("teacher", values, source)), grid, gamma)

"""docs/DESIGN.md against the code: every module path it names exists, every class, function, method and
message it names in backticks is defined where it says, and its config example holds only real parameters
with values the loader accepts (the learner's and the env's at their defaults, as the example says).

Names are read from the text, not listed here, so a rename in the code or a typo in the page fails."""
import ast
import re
from pathlib import Path

import pytest
import yaml

from mtaps_ros import topics
from mtaps_ros.core import params as table
from mtaps_ros.core.config import check_value

ROOT = Path(__file__).resolve().parent.parent
DESIGN = (ROOT / "docs" / "DESIGN.md").read_text()
PACKAGE = ROOT / "mtaps_ros"
TOP_DIRS = ("mtaps_ros", "test", "bench", "tools", "config", "launch", "msg_schemas", "docs")
PACKAGE_DIRS = ("core", "bag", "nodes", "cli")
PATH = re.compile(r"\b((?:%s)/[\w/.*-]*\.(?:py|msg|yaml|xml|md|npz))\b" % "|".join(TOP_DIRS + PACKAGE_DIRS))
CALL = re.compile(r"^([A-Za-z_][\w.]*)\(")
DOTTED = re.compile(r"^([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)+)$")
CLASS_LIKE = re.compile(r"^[A-Z][a-z]+(?:[A-Z][a-z0-9]*)+$|^[A-Z][a-z]{3,}$")
# Backticked words that are not names in this code: other tools, the paper's symbols, words of the prose.
NOT_OURS = {"Parameter", "ParameterEvent", "Empty", "Header", "Node", "Duration", "Metadata", "Chunk", "Chunks",
            "Schema", "Channel", "Footer", "DataEnd", "Statistics", "MessageIndex", "ChunkIndexes", "Lz4",
            "BagMessage", "Cut", "TopicRecord",
            "AE", "A_n", "P", "T", "pi_F", "sigmoid", "min"}
# Names of the page's examples that stand for an instance: the class whose member follows.
INSTANCES = {"bag": "BagWriter", "model": "TeacherModel", "observer": "HeadlessRecorder"}


def backticked(text):
    return re.findall(r"`([^`\n]+)`", text)


def definitions():
    """{module path: {names defined at module level, and Class.member for every class member}} of mtaps_ros."""
    found = {}
    for path in PACKAGE.rglob("*.py"):
        names = set()
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                names.add(node.name)
            if isinstance(node, ast.ClassDef):
                for member in ast.walk(node):
                    if isinstance(member, (ast.FunctionDef, ast.AsyncFunctionDef)):
                        names.add(f"{node.name}.{member.name}")
                    elif isinstance(member, ast.Attribute) and isinstance(member.value, ast.Name) \
                            and member.value.id == "self":
                        names.add(f"{node.name}.{member.attr}")
                    elif isinstance(member, (ast.AnnAssign, ast.Assign)):
                        for target in (member.targets if isinstance(member, ast.Assign) else [member.target]):
                            if isinstance(target, ast.Name):
                                names.add(f"{node.name}.{target.id}")
            for target in (node.targets if isinstance(node, ast.Assign) else
                           [node.target] if isinstance(node, ast.AnnAssign) else []):
                if isinstance(target, ast.Name):
                    names.add(target.id)
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names.update((alias.asname or alias.name).split(".")[0] for alias in node.names)
        found[path.relative_to(PACKAGE).with_suffix("").as_posix()] = names
    return found


DEFINED = definitions()
MESSAGES = {path.stem for path in (ROOT / "msg_schemas" / "msg").glob("*.msg")}
ALL_NAMES = set().union(*DEFINED.values()) | MESSAGES


def module_of(prefix):
    """The modules a dotted prefix can name (`core.config`, `qos`, `mtaps_ros.nodes`)."""
    parts = prefix.removeprefix("mtaps_ros.").replace(".", "/")
    return [module for module in DEFINED
            if parts in (module, module.removesuffix("/__init__")) or module.endswith("/" + parts)]


def test_every_path_it_names_exists():
    missing = []
    for path in sorted(set(PATH.findall(DESIGN))):
        if "*" in path or "<" in path:
            continue
        candidates = [ROOT / path, PACKAGE / path]
        if not any(candidate.exists() for candidate in candidates):
            missing.append(path)
    assert not missing, f"docs/DESIGN.md names paths that do not exist: {missing}"


def name_problem(name):
    """Why a backticked name is not one the code defines, or ''."""
    if name in ALL_NAMES or name in NOT_OURS or module_of(name):
        return ""
    head, _, member = name.rpartition(".")
    if not head:        # a method named on its own, under its class's section
        return "" if any(n.endswith("." + name) for names in DEFINED.values() for n in names) else \
            f"{name}: not defined anywhere in mtaps_ros"
    if head == "mtaps":     # a config key of the mtaps section
        return "" if member in {param.name for param in table.MTAPS} else f"{name}: not an mtaps parameter"
    head = INSTANCES.get(head, head)
    if head in ALL_NAMES and any(f"{head}.{member}" in names for names in DEFINED.values()):
        return ""       # Class.member
    modules = module_of(head) if head else []
    if modules and any(member in DEFINED[module] for module in modules):
        return ""       # module.function
    if head and not modules and head.split(".")[-1] not in ALL_NAMES:
        return f"{name}: no module or class {head!r}"
    return f"{name}: not defined {'in ' + head if head else 'anywhere in mtaps_ros'}"


def named_in_backticks():
    names = set()
    for span in backticked(DESIGN):
        call = CALL.match(span)
        if call:
            names.add(call.group(1))
        elif DOTTED.match(span) and not PATH.search(span) and not re.search(r"\.(py|yaml|json|md|msg|mcap)\b", span):
            names.add(span)
        elif CLASS_LIKE.match(span):
            names.add(span)
    return sorted(name for name in names if not name.startswith(("np.", "numpy.", "dataclasses.", "os.")))


def test_every_class_function_and_method_it_names_is_defined():
    names = named_in_backticks()
    assert len(names) > 40, "the parser found too few names to be reading the page"
    problems = [problem for problem in map(name_problem, names) if problem]
    assert not problems, "docs/DESIGN.md names what the code does not define:\n" + "\n".join(problems)


@pytest.mark.parametrize("name", ["Learner.arrive", "core.gridworld.env_step", "TeacherModel.respond", "Recorder"])
def test_the_check_accepts_real_names_and_refuses_made_up_ones(name):
    assert name_problem(name) == ""
    assert name_problem(name + "_renamed") != ""


def config_example():
    block = DESIGN.split("## Config files", 1)[1].split("```yaml", 1)[1].split("```", 1)[0]
    return yaml.safe_load(block)


def test_the_config_example_holds_real_parameters_and_the_stated_defaults():
    example = config_example()
    sections = {"/**": table.SHARED, "env_node": table.ENV_NODE, "learner_node": table.LEARNER_NODE,
                "biased_right": table.TEACHER, "mtaps": table.MTAPS}
    for section, params in sections.items():
        by_name = {param.name: param for param in params}
        for key, value in example[section]["ros__parameters"].items():
            assert key in by_name, f"DESIGN.md's config example: {section}: {key} is not a parameter"
            check_value(by_name[key], value, f"DESIGN.md {section}: {key}")
            if section == "learner_node":
                assert value == by_name[key].default, \
                    f"DESIGN.md's config example: learner_node {key}: {value}, the default is {by_name[key].default}"


def test_the_topics_table_is_topics_py():
    section = DESIGN.split("## Topics", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        if len(cells) == 3 and cells[0].startswith("`/mtaps/") and "<id>" not in cells[0]:
            rows[cells[0].strip("`")] = cells
    table_topics = [*topics.BY_KEY.values(), *topics.BESIDE.values(), topics.PARAMETER_CHANGES]
    assert set(rows) == {topic.name for topic in table_topics}
    for topic in table_topics:
        _, type_name, qos = rows[topic.name]
        assert type_name.split()[0].strip("`") == topic.type_name, topic.name
        assert qos.startswith("reliable, " + ("transient_local" if topic.transient_local else "volatile")), topic.name
        assert re.search(rf"depth {topic.depth}\b", qos), f"{topic.name}: {qos}, topics.py: depth {topic.depth}"


def test_the_commands_it_lists_are_the_cli_s():
    from mtaps_ros.cli import COMMANDS
    listed = DESIGN.split("the `mtaps` command (", 1)[1].split(")", 1)[0]
    assert set(re.findall(r"`([\w-]+)`", listed)) == set(COMMANDS)


def test_the_observer_calls_it_lists_are_the_headless_recorder_s():
    """The runner's observer contract: each `observer.NAME(arguments)` line names HeadlessRecorder's
    parameters, in order."""
    import inspect

    from mtaps_ros.bag.headless import HeadlessRecorder
    calls = re.findall(r"`observer\.(\w+)\(([^)]*)\)`", DESIGN)
    assert len(calls) == 6
    for name, arguments in calls:
        documented = [argument.split("=")[0].strip() for argument in arguments.split(",")]
        actual = list(inspect.signature(getattr(HeadlessRecorder, name)).parameters)[1:]
        assert documented == actual, f"observer.{name}: DESIGN.md {documented}, bag/headless.py {actual}"

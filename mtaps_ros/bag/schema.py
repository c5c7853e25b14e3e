"""Message definitions for MCAP, without rclpy: the `ros2msg` schema texts rosbag2 writes, the RIHS01 type
hashes rosidl computed at build time, and CDR encoders built from the same texts. The .msg files in
msg_schemas/ are the schemas; everything here is derived from them (and from the std_msgs and
builtin_interfaces files installed in the venv) so that a bag and the built messages cannot disagree."""
import functools
import json
import os
import re
import sys
from pathlib import Path

INTERFACES_PACKAGE = "mtaps_interfaces"
SOURCE_MSG_DIR = Path(__file__).resolve().parents[2] / "msg_schemas" / "msg"
INSTALLED_MSG_DIR = Path(sys.prefix) / "share" / "mtaps_ros" / "msg_schemas" / "msg"

# What rosbag2 (rosbag2_cpp LocalMessageDefinitionSource) treats as a field type and as a primitive.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
               "uint32", "int64", "uint64", "string", "wstring", "time", "duration"}
_DELIMITER = "=" * 80 + "\n"


class SchemaError(Exception):
    """A type whose definition cannot be found or read; the message names the type and the file."""


def split_type(type_name):
    """'pkg/msg/Type' or 'pkg/Type' -> ('pkg', 'Type')."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg" or len(parts) == 2:
        return parts[0], parts[-1]
    raise SchemaError(f"not a message type name: {type_name!r} (expected pkg/msg/Type)")


def full_type(type_name):
    """'pkg/Type' -> 'pkg/msg/Type', the form rosbag2 uses for schema and topic type names."""
    package, name = split_type(type_name)
    return f"{package}/msg/{name}"


def _share_dirs(package):
    """The share/<package> directories to look in: the ament index prefixes, then this interpreter's prefix
    (the ROS wheels install the venv as a prefix but do not set AMENT_PREFIX_PATH)."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p] + [sys.prefix]
    return [Path(prefix) / "share" / package for prefix in dict.fromkeys(prefixes)]


def msg_file(type_name):
    """The .msg file of a type: ours from msg_schemas/ (source tree first, else the installed copy), other
    packages' from their share/<pkg>/msg."""
    package, name = split_type(type_name)
    if package == INTERFACES_PACKAGE:
        candidates = [SOURCE_MSG_DIR / f"{name}.msg", INSTALLED_MSG_DIR / f"{name}.msg"]
    else:
        candidates = [share / "msg" / f"{name}.msg" for share in _share_dirs(package)]
    for path in candidates:
        if path.is_file():
            return path
    raise SchemaError(f"no definition for {type_name}: none of {', '.join(map(str, candidates))} exists")


@functools.lru_cache(maxsize=None)
def _msg_text(type_name):
    return msg_file(type_name).read_text()


def _dependencies(text, package):
    """The non-primitive field types of a .msg text, as written ('std_msgs/Header'), sorted as rosbag2's
    std::set sorts them; a bare 'Type' means one of the same package."""
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVES:
            continue
        found.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(found)


@functools.lru_cache(maxsize=None)
def msgdef_text(type_name):
    """The full `ros2msg` schema text of a type, as rosbag2 writes it into MCAP: the type's own .msg text,
    then, depth first and each once, "\\n" + 80 '=' + "\\nMSG: pkg/Type\\n" + the dependency's text."""
    seen = set()

    def append_recursive(name):
        package, _ = split_type(name)
        text = _msg_text(name)
        result = text
        for dependency in _dependencies(text, package):
            if dependency not in seen:
                seen.add(dependency)
                result += "\n" + _DELIMITER + f"MSG: {dependency}\n" + append_recursive(dependency)
        return result

    return append_recursive(full_type(type_name))


@functools.lru_cache(maxsize=None)
def type_hash(type_name):
    """The RIHS01 hash rosidl wrote into share/<pkg>/msg/<Type>.json when it built the messages; rmw offers
    the same value as a publisher's topic_type_hash, so the bag's channels carry what the graph reports."""
    package, name = split_type(type_name)
    wanted = full_type(type_name)
    candidates = [share / "msg" / f"{name}.json" for share in _share_dirs(package)]
    for path in candidates:
        if path.is_file():
            try:
                hashes = json.loads(path.read_text())["type_hashes"]
                return next(entry["hash_string"] for entry in hashes if entry["type_name"] == wanted)
            except (ValueError, KeyError, StopIteration) as error:
                raise SchemaError(f"{path}: no type_hashes entry for {wanted} ({error!r})") from None
    raise SchemaError(f"no type hash for {wanted}: none of {', '.join(map(str, candidates))} exists "
                      f"(build the messages with `make setup`)")


@functools.lru_cache(maxsize=None)
def encoder(type_name):
    """A function dict -> CDR bytes for a type, built by mcap-ros2-support from msgdef_text, so that what the
    headless runner writes decodes exactly like what DDS delivered. Missing fields encode as defaults."""
    from mtaps_ros.bag.mcap_ros2_private import encoders

    name = full_type(type_name)
    return encoders(name, msgdef_text(name))[name]

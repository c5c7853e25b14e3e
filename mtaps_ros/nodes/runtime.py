"""What every node shares: `--help` listing its parameters, parameters declared from the one table in
core/params.py (with descriptors and ranges; the live ones changeable at run time, every other one read-only),
bad input turned into one clear line and exit code 2 instead of a traceback, and a spin loop that ends cleanly
on Ctrl-C and SIGTERM so that nodes can save and say LEAVE."""
import argparse
import faulthandler
import re
import signal
import sys
from pathlib import Path

import yaml

from mtaps_ros.core import params as table
from mtaps_ros.nodes import dds_profile

EXIT_BAD_INPUT = 2
# The longest a node's middleware teardown (destroy, shutdown, the interpreter's exit) may take.
TEARDOWN_DEADLINE_S = 20.0
# How much of a text from a message, a file or a command line may reach a terminal or a log: per word, per line.
SHOWN_WORD, SHOWN_LINE = 120, 1000
# The --params-file arguments of this process, once parse_command_line has seen them: the unknown-key check
# needs their wildcard sections, which rclpy merges with the node's own.
_PARAMS_FILES = []


class BadInput(Exception):
    """Input a node cannot start with (a parameter, a file); the message names it and what is allowed."""


def params_files(argv):
    """The --params-file arguments in a ROS command line, to name them in error messages."""
    return [argv[i + 1] for i, arg in enumerate(argv[:-1]) if arg == "--params-file"]


def shown(text, word_limit=SHOWN_WORD, limit=SHOWN_LINE):
    """`text` as it may reach a terminal or a log: control characters replaced, any word (a path, an id: they
    can be 100 kB) longer than `word_limit` cut in the middle saying how long it was, and the whole at most
    about `limit` characters."""
    from mtaps_ros.nodes.terminal import sanitise
    text = re.sub(rf"\S{{{word_limit + 1},}}", lambda word: _cut(word.group(), word_limit), sanitise(text))
    return _cut(text, limit)


def _cut(text, limit):
    return text if len(text) <= limit else f"{text[:limit // 2]}...({len(text)} characters)...{text[-limit // 4:]}"


class ParamsFileLoader(yaml.SafeLoader):
    """The safe loader, also reading `!!python/tuple` as a list. `ros2 launch` hands a node the parameters a
    launch file gives as a dict in a file written with yaml.dump, where launch_ros has made every list a tuple;
    rcl reads that tag as a plain sequence, and so must the checks here."""


ParamsFileLoader.add_constructor("tag:yaml.org,2002:python/tuple",
                                 lambda loader, node: loader.construct_sequence(node, deep=True))


def read_params_file(path):
    """The YAML mapping of a --params-file; BadInput naming it when it cannot be read (rcl's own error is a
    traceback)."""
    try:
        document = yaml.load(Path(path).read_text(), Loader=ParamsFileLoader)
    except OSError as error:
        raise BadInput(f"{path}: cannot read the parameters file ({error.strerror})") from None
    except (yaml.YAMLError, UnicodeDecodeError) as error:
        raise BadInput(f"{path}: not valid YAML ({str(error).splitlines()[0]})") from None
    if not isinstance(document, dict):
        raise BadInput(f"{path}: a parameters file is a mapping of node sections")
    return document


def wildcard_keys(files):
    """The parameter names set by the wildcard sections (`/**`) of `files`: rclpy hands them to every node."""
    keys = set()
    for path in files:
        for section, body in read_params_file(path).items():
            if "*" in str(section) and isinstance(body, dict) and isinstance(body.get("ros__parameters"), dict):
                keys.update(body["ros__parameters"])
    return keys


def refuse_unknown_keys(node, params, source):
    """BadInput for a parameter given to this node (its own section, or -p) that it does not declare; a
    wildcard section may set any key of core/params.py, since it serves every node. rclpy keeps what it was
    given only in the node's _parameter_overrides, and ignores what is never declared."""
    known_anywhere = {param.name for group in table.GROUPS.values() for param in group}
    shared = wildcard_keys(_PARAMS_FILES) & known_anywhere
    unknown = sorted(name for name in node._parameter_overrides
                     if not node.has_parameter(name) and name not in shared)
    if unknown:
        raise BadInput(f"{source}: {node.get_name()}: unknown key {unknown[0]!r}; known keys: "
                       f"{', '.join(param.name for param in params)}")


def help_epilog(params):
    lines = ["parameters (set with --ros-args -p NAME:=VALUE or --params-file FILE):"]
    lines += [f"  {p.name} ({p.allowed()}, default {p.default!r}{', settable while running' if p.live else ''}): "
              f"{p.description}" for p in params]
    return "\n".join(lines)


def parse_command_line(prog, doc, params, argv, configure=None):
    """argparse over the non-ROS arguments: --help prints the docstring and the parameter table. A params
    file that cannot be read, or ROS arguments rcl cannot parse, is one line and exit 2 (SystemExit)."""
    from rclpy.utilities import remove_ros_args
    parser = argparse.ArgumentParser(prog=prog, description=doc, epilog=help_epilog(params),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    if configure:
        configure(parser)
    _PARAMS_FILES[:] = params_files(argv)
    try:
        for path in _PARAMS_FILES:
            read_params_file(path)
        arguments = remove_ros_args(argv)[1:]
    except BadInput as error:
        exit_bad_input(prog, error)
    except RuntimeError as error:       # rcl's RCLInvalidROSArgsError
        exit_bad_input(prog, rcl_error_line(error))
    return parser.parse_args(arguments)


def rcl_error_line(error):
    """rcl's message without the C source locations it appends."""
    return str(error).split(", at /")[0]


def exit_bad_input(prog, error):
    print(f"{prog}: {shown(error)}", file=sys.stderr)
    raise SystemExit(EXIT_BAD_INPUT)


def descriptor(param, live=False):
    """The ParameterDescriptor of a table entry: read-only unless `live`. Doubles take dynamic typing so that
    `gamma: 1` in a params file is accepted as 1.0, as the config loader does; check_value enforces the type."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    from rclpy.parameter import Parameter
    kind = getattr(Parameter.Type, param.type.upper()).value
    described = ParameterDescriptor(name=param.name, type=kind, description=param.description,
                                    additional_constraints=param.allowed(),
                                    dynamic_typing=param.type == table.DOUBLE, read_only=not live)
    if param.min is not None and param.type == table.DOUBLE:
        described.floating_point_range = [FloatingPointRange(from_value=float(param.min),
                                                             to_value=float(param.max), step=0.0)]
    elif param.min is not None and param.type in (table.INTEGER, table.INTEGER_ARRAY):
        described.integer_range = [IntegerRange(from_value=int(param.min), to_value=int(param.max), step=0)]
    return described


def declare(node, params, source, on_change=None):
    """Declare `params` (core.params.Param) on `node` and return {name: value} checked by the same rules as
    the config loader; BadInput naming the source, the key and the allowed values otherwise.

    The live parameters (Param.live) stay settable when the node applies changes: `on_change({name: value})`
    is then called after every accepted set (see LiveParameters). Without it every parameter is read-only."""
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
    from rclpy.exceptions import ParameterUninitializedException
    from rclpy.parameter import Parameter
    from mtaps_ros.core.config import ConfigError, check_value
    values = {}
    for param in params:
        default = getattr(Parameter.Type, param.type.upper()) if param.default is None else param.default
        try:
            value = node.declare_parameter(param.name, default, descriptor(param, param.live and bool(on_change))).value
        except ParameterUninitializedException:
            value = None
        except (InvalidParameterTypeException, InvalidParameterValueException) as error:
            raise BadInput(f"{source}: {param.name}: {error}; allowed: {param.allowed()}") from None
        try:
            values[param.name] = None if value is None else check_value(
                param, list(value) if param.type.endswith("_array") else value, f"{source}: {param.name}")
        except ConfigError as error:
            raise BadInput(str(error)) from None
    refuse_unknown_keys(node, params, source)
    live = [param for param in params if param.live]
    if live and on_change:
        LiveParameters(node, live, on_change)
    return values


class LiveParameters:
    """The run-time side of the live parameters, what `ros2 param set` reaches: a set is checked by the config
    loader's rules (refused with the reason otherwise), then handed to the node's `on_change`, logged, and
    published as a ParameterEvent on /mtaps/parameter_changes (transient_local), which the recorder records
    with the session, so a scored bag shows when a value changed."""

    def __init__(self, node, params, on_change):
        from rcl_interfaces.msg import ParameterEvent
        from mtaps_ros.nodes import qos
        self.node, self.on_change = node, on_change
        self.params = {param.name: param for param in params}
        self.changes = node.create_publisher(ParameterEvent, *qos.PARAMETER_CHANGES,
                                             event_callbacks=qos.QUIET_PUBLISHER)
        node.add_on_set_parameters_callback(self.check)
        node.add_post_set_parameters_callback(self.apply)

    def checked(self, parameter):
        """The value of an rclpy Parameter converted as the config loader does (ConfigError if refused)."""
        from mtaps_ros.core.config import check_value
        return check_value(self.params[parameter.name], parameter.value, parameter.name)

    def check(self, parameters):
        from rcl_interfaces.msg import SetParametersResult
        from mtaps_ros.core.config import ConfigError
        for parameter in parameters:
            if parameter.name in self.params:
                try:
                    self.checked(parameter)
                except ConfigError as error:
                    return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def apply(self, parameters):
        from rcl_interfaces.msg import ParameterEvent
        changed = {p.name: self.checked(p) for p in parameters if p.name in self.params}
        if not changed:
            return
        self.on_change(changed)
        self.node.get_logger().info("set " + ", ".join(f"{name} = {value!r}" for name, value in changed.items())
                                    + ": in effect from the next step")
        event = ParameterEvent(node=self.node.get_fully_qualified_name(),
                               changed_parameters=[p.to_parameter_msg() for p in parameters if p.name in changed])
        event.stamp = self.node.get_clock().now().to_msg()
        self.changes.publish(event)


class StopRequest:
    """SIGINT (Ctrl-C, or a stop by pid) and SIGTERM only set a flag that the spin loop checks. An exception
    raised from a handler can land inside rclpy's C++ while it takes a message and surface there as an
    unrelated RuntimeError; a flag always ends the loop cleanly. Installing the handler also undoes a SIGINT
    that a non-interactive parent shell left ignored."""

    def __init__(self):
        self.requested = False
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, self.request)

    def request(self, signum, frame):
        self.requested = True


def run(prog, doc, params, build_node, argv=None, configure=None):
    """A node's main(): parse --help, start rclpy, build the node, spin it until it is finished, Ctrl-C or
    SIGTERM, then `node.close()` (save, LEAVE) while the middleware still runs. Returns the exit code."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    argv = list(sys.argv if argv is None else argv)
    options = parse_command_line(prog, doc, params, argv, configure)
    source = ", ".join(params_files(argv)) or "parameters"
    # Our own handlers: rclpy's would shut the context down before close() could publish LEAVE.
    try:
        dds_profile.apply()
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as error:       # rcl's RCLError, e.g. for a params file rcl cannot type
        print(f"{prog}: {shown(rcl_error_line(error))}", file=sys.stderr)
        return EXIT_BAD_INPUT
    stop = StopRequest()
    # SIGUSR1 writes every thread's Python stack to stderr (the node's log): a node that does not stop can say
    # where it is before it is killed (mtaps_ros/processes.py asks so)
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    node = executor = None
    try:
        node = build_node(options, source)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and not node.finished and not stop.requested:
            executor.spin_once(timeout_sec=0.1)
        return getattr(node, "exit_code", 0)     # a node that finished because it could not go on says so
    except BadInput as error:
        print(f"{prog}: {shown(error)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:
        if node is not None:
            node.close()            # saves, says LEAVE, writes a bag's index: never cut short
        # After close, nothing of ours is left to lose: a middleware teardown (or the interpreter's exit) that
        # hangs has its stacks written to the log after TEARDOWN_DEADLINE_S, and the process ends with exit 1
        faulthandler.dump_traceback_later(TEARDOWN_DEADLINE_S, exit=True)
        if node is not None:
            node.destroy_node()
        if executor is not None:    # now, not in its __del__ after shutdown (a traceback on stderr then)
            executor.shutdown()
        rclpy.try_shutdown()

"""What every node shares: `--help` listing its parameters, parameters declared from the one table in
core/params.py (with descriptors and ranges), bad input turned into one clear line and exit code 2 instead of
a traceback, and a spin loop that ends cleanly on Ctrl-C and SIGTERM so that nodes can save and say LEAVE."""
import argparse
import signal
import sys

from mtaps_ros.core import params as table

EXIT_BAD_INPUT = 2


class BadInput(Exception):
    """Input a node cannot start with (a parameter, a file); the message names it and what is allowed."""


def params_files(argv):
    """The --params-file arguments in a ROS command line, to name them in error messages."""
    return [argv[i + 1] for i, arg in enumerate(argv[:-1]) if arg == "--params-file"]


def help_epilog(params):
    lines = ["parameters (set with --ros-args -p NAME:=VALUE or --params-file FILE):"]
    lines += [f"  {p.name} ({p.allowed()}, default {p.default!r}): {p.description}" for p in params]
    return "\n".join(lines)


def parse_command_line(prog, doc, params, argv, configure=None):
    """argparse over the non-ROS arguments: --help prints the docstring and the parameter table."""
    from rclpy.utilities import remove_ros_args
    parser = argparse.ArgumentParser(prog=prog, description=doc, epilog=help_epilog(params),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    if configure:
        configure(parser)
    return parser.parse_args(remove_ros_args(argv)[1:])


def descriptor(param):
    """The ParameterDescriptor of a table entry. Doubles take dynamic typing so that `gamma: 1` in a params
    file is accepted as 1.0, as the config loader does; the loader's check_value enforces the type."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    from rclpy.parameter import Parameter
    kind = getattr(Parameter.Type, param.type.upper()).value
    described = ParameterDescriptor(name=param.name, type=kind, description=param.description,
                                    additional_constraints=param.allowed(),
                                    dynamic_typing=param.type == table.DOUBLE)
    if param.min is not None and param.type == table.DOUBLE:
        described.floating_point_range = [FloatingPointRange(from_value=float(param.min),
                                                             to_value=float(param.max), step=0.0)]
    elif param.min is not None and param.type in (table.INTEGER, table.INTEGER_ARRAY):
        described.integer_range = [IntegerRange(from_value=int(param.min), to_value=int(param.max), step=0)]
    return described


def declare(node, params, source):
    """Declare `params` (core.params.Param) on `node` and return {name: value} checked by the same rules as
    the config loader; BadInput naming the source, the key and the allowed values otherwise."""
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
    from rclpy.exceptions import ParameterUninitializedException
    from rclpy.parameter import Parameter
    from mtaps_ros.core.config import ConfigError, check_value
    values = {}
    for param in params:
        default = getattr(Parameter.Type, param.type.upper()) if param.default is None else param.default
        try:
            value = node.declare_parameter(param.name, default, descriptor(param)).value
        except ParameterUninitializedException:
            value = None
        except (InvalidParameterTypeException, InvalidParameterValueException) as error:
            raise BadInput(f"{source}: {param.name}: {error}; allowed: {param.allowed()}") from None
        try:
            values[param.name] = None if value is None else check_value(
                param, list(value) if param.type.endswith("_array") else value, f"{source}: {param.name}")
        except ConfigError as error:
            raise BadInput(str(error)) from None
    return values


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
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopRequest()
    node = executor = None
    try:
        node = build_node(options, source)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and not node.finished and not stop.requested:
            executor.spin_once(timeout_sec=0.1)
        return getattr(node, "exit_code", 0)     # a node that finished because it could not go on says so
    except BadInput as error:
        print(f"{prog}: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        if executor is not None:    # now, not in its __del__ after shutdown (a traceback on stderr then)
            executor.shutdown()
        rclpy.try_shutdown()

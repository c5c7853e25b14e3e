"""`mtaps`: one command, a subcommand per job. Each subcommand lives in its own module, imported lazily,
so that `mtaps experiment` or `mtaps score` never import rclpy."""
import argparse
import importlib
import sys

# subcommand -> module defining `configure(parser)` and `run(args) -> int`
COMMANDS = {
    "experiment": "mtaps_ros.core.experiment_cli",
    "session": "mtaps_ros.session",
    "teach": "mtaps_ros.nodes.human_teacher",
    "score": "mtaps_ros.bag.score",
    "compare": "mtaps_ros.bag.compare",
    "play": "mtaps_ros.bag.play",
    "recover": "mtaps_ros.bag.recover",
    "fit-teacher": "mtaps_ros.bag.fit_teacher",
}


def build_parser():
    parser = argparse.ArgumentParser(prog="mtaps", description=__doc__.split("\n")[0])
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        sub = subparsers.add_parser(name, help=module.__doc__.strip().split("\n")[0],
                                    description=module.__doc__)
        module.configure(sub)
        sub.set_defaults(run=module.run)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())

"""mtaps: run experiments and live sessions, teach from a terminal, and score, compare, replay, repair
and fit teachers from recorded bags.

Each subcommand lives in its own module (the commands that span layers in this package, which may import
everything; the bag commands in mtaps_ros/bag) (with `configure(parser)` and `run(args) -> int`, its docstring the
help text). Only the chosen one is imported, so `mtaps experiment` and `mtaps score` never load rclpy."""
import argparse
import importlib
import sys

# subcommand -> (module, one-line summary for `mtaps --help`)
COMMANDS = {
    "experiment": ("mtaps_ros.cli.experiment", "run a Figure 2 experiment headless, over many trials"),
    "session": ("mtaps_ros.cli.session", "run a live session: env, learner and oracle teachers as ROS 2 nodes"),
    "teach": ("mtaps_ros.nodes.human_teacher", "teach the learner from this terminal (+/- keys)"),
    "watch": ("mtaps_ros.cli.watch", "watch a live session: progress, teachers and their counts, warnings"),
    "pace": ("mtaps_ros.cli.pace", "pause, resume or start a paced session"),
    "score": ("mtaps_ros.bag.score", "score recorded sessions: rewards, Q-difference, teachers, switch dips"),
    "compare": ("mtaps_ros.bag.compare", "overlay sessions or conditions in the Figure 2 layout"),
    "play": ("mtaps_ros.cli.play", "replay a bag onto live topics, with its timing or scaled"),
    "recover": ("mtaps_ros.bag.recover", "repair a bag whose writer died without closing it"),
    "check": ("mtaps_ros.bag.check", "check that bags are ordered, indexed and consistent, as mcap doctor does"),
    "fit-teacher": ("mtaps_ros.bag.fit_teacher", "fit the Section 4 teacher model to a recorded teacher"),
    "keys": ("mtaps_ros.cli.keys", "create and list teachers' secret keys in a keystore directory"),
}


def build_parser(chosen):
    """The parser, with the `chosen` subcommand's module imported and its options configured."""
    parser = argparse.ArgumentParser(prog="mtaps", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module_name, summary) in COMMANDS.items():
        sub = subparsers.add_parser(name, help=summary, formatter_class=argparse.RawDescriptionHelpFormatter)
        if name == chosen:
            module = importlib.import_module(module_name)
            sub.description = module.__doc__
            module.configure(sub)
            sub.set_defaults(run=module.run)
    return parser


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    chosen = next((arg for arg in argv if not arg.startswith("-")), None)
    args = build_parser(chosen).parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())

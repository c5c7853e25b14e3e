"""`mtaps session` with its oracle teachers on the other host: run inside host A's namespace as
`python netns_session.py TEACHER_NAMESPACE SESSION_ARGS...`. The session's own code runs unchanged; only
each teacher's command is prefixed with `ip netns exec TEACHER_NAMESPACE`, so env, learner and the session's
observer are on host A and every teacher is on host B."""
import sys

from mtaps_ros.cli import session


def main(teacher_namespace, session_args):
    local_commands = session.node_commands

    def split_commands(*args, **kwargs):
        remote = ("ip", "netns", "exec", teacher_namespace)
        return [(name, [*remote, *argv] if name not in ("recorder", "env_node", "learner_node") else argv)
                for name, argv in local_commands(*args, **kwargs)]

    session.node_commands = split_commands
    return run(session_args)


def run(session_args):
    import argparse
    parser = argparse.ArgumentParser(prog="netns_session")
    session.configure(parser)
    return session.run(parser.parse_args(session_args))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2:]))

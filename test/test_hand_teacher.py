"""A teacher made of the `ros2 topic pub` lines of docs/teacher-protocol.md, run as written (through
test/scripts/topic_pub.py, what `ros2 topic pub` does with those options): the learner admits it, does not declare it
LOST, applies its Feedback and merges it on its LEAVE. Without the documented QoS options the same lines fail
the way issue 11 found: the ARRIVE never matches, the alive line is declared LOST."""
import shlex

import yaml

from conftest import ROOT, VENV, wait_for
from helpers.ros_observer import observing
from mtaps_ros.nodes.qos import LIVELINESS_ASSERT_PERIOD_S, LIVELINESS_LEASE_S

DOC = ROOT / "docs" / "teacher-protocol.md"
README = ROOT / "README.md"
TOPIC_PUB = ROOT / "test" / "scripts" / "topic_pub.py"
TEACHER = "me"
# A learner declares a teacher whose heartbeat it never matched LOST this long after its ARRIVE
# (learner_node.LIVELINESS_MATCH_TIMEOUT_S); a status stamped later than that, with the teacher present, shows
# it was not.
MATCH_TIMEOUT_S = 3.0
# A teacher made of ros2 topic pub lines cannot sign its messages: the env and the learner trust the network.
TRUSTED = ("-p", "authentication:=false")
MAX_MOVES = ("-p", "max_moves:=10")      # short episodes: a status every 2 s at most
FEEDBACK_SUBSCRIBERS = 3     # env, learner and the test's observer
PACED_ENV = ("-p", "mode:=paced", "-p", "rate:=5.0", "-p", "episodes:=100000", *MAX_MOVES)


def documented_lines(path=DOC):
    """A doc's `ros2 topic pub` lines as argv lists (after `ros2 topic pub`), by what they publish:
    'alive', 'ARRIVE', 'LEAVE', 'feedback'."""
    lines = {}
    for line in path.read_text().splitlines():
        if not line.strip().startswith("ros2 topic pub "):
            continue
        argv = shlex.split(line.strip())[3:]
        topic = next(word for word in argv if word.startswith("/"))
        if topic.endswith("/alive"):
            lines["alive"] = argv
        elif topic == "/mtaps/feedback":
            lines["feedback"] = argv
        else:
            lines[{0: "ARRIVE", 1: "LEAVE"}[yaml.safe_load(argv[-1])["kind"]]] = argv
    assert set(lines) == {"alive", "ARRIVE", "LEAVE", "feedback"}, lines
    return lines


def with_values(argv, **values):
    """A documented line with some message values filled in, as a person copies it."""
    message = yaml.safe_load(argv[-1])
    message.update(values)
    return argv[:-1] + [yaml.safe_dump(message, default_flow_style=True).strip()]


def with_option(argv, option, value):
    """A documented line with the value of one of its options changed, as the doc tells a person to."""
    at = argv.index(option)
    return argv[:at + 1] + [str(value)] + argv[at + 2:]


def option_value(argv, option):
    return argv[argv.index(option) + 1]


def without_options(argv, *options):
    """A line without the named options (each followed by its value)."""
    kept, skip = [], False
    for word in argv:
        if skip:
            skip = False
        elif word in options:
            skip = True
        else:
            kept.append(word)
    return kept


def topic_pub(processes, argv, name):
    return processes.start(VENV / "bin" / "python", TOPIC_PUB, *argv, name=name)


def teachers_in(status):
    return [t["teacher_id"] for t in status["teachers"]] if status else []


def test_the_readme_gives_the_lines_of_the_teacher_protocol():
    assert documented_lines(README) == documented_lines(DOC)


def test_the_documented_alive_line_renews_its_lease_as_often_as_presence_does():
    """rmw_fastrtps announces an AUTOMATIC lease every 2/3 of it, so one late announcement lapses it: a 1 s
    AUTOMATIC line was declared LOST on a loaded machine. Each publish of a manual_by_topic line renews it."""
    alive = documented_lines()["alive"]
    assert option_value(alive, "--qos-liveliness") == "manual_by_topic"
    assert float(option_value(alive, "--qos-liveliness-lease-duration-seconds")) <= LIVELINESS_LEASE_S
    assert float(option_value(alive, "-r")) * LIVELINESS_ASSERT_PERIOD_S >= 1.0


def test_the_documented_ros2_topic_pub_lines_make_a_teacher(ros_env, processes):
    lines = documented_lines()
    assert "transient_local" in lines["ARRIVE"] and "--qos-liveliness-lease-duration-seconds" in lines["alive"]
    processes.node("env_node", "--ros-args", *TRUSTED, *PACED_ENV)
    with observing(ros_env) as seen:
        alive = topic_pub(processes, lines["alive"], "alive")
        arrive = topic_pub(processes, lines["ARRIVE"], "arrive")
        # started after the ARRIVE was published: it gets it from the ARRIVE line's history
        processes.node("learner_node", "--ros-args", *TRUSTED, *MAX_MOVES, "-p", f"wait_for_teachers:=[{TEACHER}]",
                       "-p", "wait_for_subscribers:=1")
        admitted = wait_for(lambda: next((s for s in seen.statuses if TEACHER in teachers_in(s)), None), 60,
                            message="the learner admitting the hand-made teacher")
        later = wait_for(lambda: next((s for s in seen.statuses
                                       if s["stamp"] >= admitted["stamp"] + MATCH_TIMEOUT_S + 0.5), None), 60,
                         message="a status after the heartbeat match timeout")
        assert TEACHER in teachers_in(later), "declared LOST: its alive line's lease was not matched"

        step = wait_for(lambda: next((t for t in reversed(seen.transitions) if t["stamp"] > later["stamp"]), None),
                        30, message="a step to judge")
        # -w: the feedback subscribers, which the doc says to count; here the observer is a third, like a recorder
        reply = with_values(lines["feedback"], episode=step["episode"], step=step["step"], state=step["state"],
                            action=step["action"])
        topic_pub(processes, with_option(reply, "-w", FEEDBACK_SUBSCRIBERS), "feedback")
        wait_for(lambda: any(t["teacher_id"] == TEACHER and t["feedback_count"] > 0
                             for t in (seen.status or {}).get("teachers", [])), 30,
                 message="the learner applying the hand-made Feedback")

        episode = seen.status["episode"]
        topic_pub(processes, with_values(lines["LEAVE"], episode=episode), "leave")
        merged = wait_for(lambda: next((s for s in seen.statuses if TEACHER in s["merged_teacher_ids"]), None), 30,
                          message="the hand-made teacher merged on its LEAVE")
        assert TEACHER not in teachers_in(merged)
        processes.stop(alive)
        processes.stop(arrive)
        stopped = seen.statuses[-1]["stamp"]
        wait_for(lambda: any(s["stamp"] >= stopped + 2.0 for s in seen.statuses), 30,
                 message="a status 2 s after the alive line stopped")
        kinds = [(e["teacher_id"], e["kind"]) for e in seen.events]
    assert (TEACHER, "ARRIVE") in kinds and (TEACHER, "LEAVE") in kinds
    assert (TEACHER, "LOST") not in kinds


def test_without_the_documented_qos_the_lines_fail_as_the_doc_says(ros_env, processes):
    lines = documented_lines()
    processes.node("env_node", "--ros-args", *TRUSTED, *PACED_ENV)
    with observing(ros_env) as seen:
        # the ARRIVE at default durability: the learner's log names the mismatch
        learner = processes.node("learner_node", "--ros-args", *TRUSTED, *MAX_MOVES, "-p", "wait_for_subscribers:=1")
        topic_pub(processes, without_options(lines["ARRIVE"], "--qos-durability"), "volatile_arrive")
        wait_for(lambda: "offering incompatible QoS" in learner.log_path.read_text(), 60,
                 message="the learner's incompatible-QoS line")
        assert "teacher_events" in learner.log_path.read_text()
        # the alive line at the default liveliness: never matched, so LOST once the ARRIVE came
        topic_pub(processes, without_options(lines["alive"], "--qos-liveliness",
                                             "--qos-liveliness-lease-duration-seconds"), "no_lease_alive")
        topic_pub(processes, lines["ARRIVE"], "arrive")
        wait_for(lambda: (TEACHER, "LOST") in [(e["teacher_id"], e["kind"]) for e in seen.events], 60,
                 message="the learner declaring the teacher without a lease LOST")

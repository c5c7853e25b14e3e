"""config/sros2/policy.xml, the DDS Security access-control policy (sros2 format). sros2 and a Fast DDS with
security cannot run here (docs/security.md), so this checks its structure and that it grants exactly the
publishers the design has: every session topic has its one kind of publisher, and nobody else may publish it."""
import fnmatch
import xml.etree.ElementTree as ET
from pathlib import Path

from mtaps_ros import topics

POLICY = Path(__file__).resolve().parent.parent / "config" / "sros2" / "policy.xml"
ENV_STATE = topics.ENV_STATE.name
TEACHERS = ("biased_right", "biased_left", "alice")


def grants():
    """{enclave: {"publish": [expressions], "subscribe": [...]}}, checking sros2's element structure on the way."""
    root = ET.parse(POLICY).getroot()
    assert root.tag == "policy" and root.get("version") == "0.2.0"
    found = {}
    for context in root.find("contexts"):
        assert context.tag == "context" and context.get("path").startswith("/mtaps/")
        (profile,) = context.find("profiles")
        assert profile.tag == "profile" and profile.get("ns") == "/" and profile.get("node")
        rules = found.setdefault(context.get("path"), {"publish": [], "subscribe": []})
        for group in profile:
            assert group.tag in ("topics", "services")
            assert set(group.attrib) <= {"publish", "subscribe", "reply", "request"}
            assert set(group.attrib.values()) == {"ALLOW"}
            for mode in ("publish", "subscribe"):
                if group.tag == "topics" and group.get(mode):
                    rules[mode] += [topic.text for topic in group]
    return found


def may(rules, mode, topic):
    return any(fnmatch.fnmatchcase(topic, expression) for expression in rules[mode])


def test_each_session_topic_has_exactly_its_publishers():
    found = grants()
    teachers = {f"/mtaps/teachers/{t}" for t in TEACHERS}
    expected = {topics.ACTION.name: {"/mtaps/learner"}, topics.STATUS.name: {"/mtaps/learner"},
                topics.TRANSITION.name: {"/mtaps/env"}, topics.ENV_INFO.name: {"/mtaps/env"},
                ENV_STATE: {"/mtaps/env"}, topics.FEEDBACK.name: teachers,
                topics.TEACHER_EVENTS.name: teachers | {"/mtaps/learner"},
                topics.MARKERS.name: {"/mtaps/learner"},
                topics.PACE.name: {"/mtaps/teachers/alice", "/mtaps/pace"}}     # a ready key; the experimenter
    assert set(expected) == {t.name for t in [*topics.BY_KEY.values(), *topics.BESIDE.values()]}
    for topic, publishers in expected.items():
        assert {enclave for enclave, rules in found.items() if may(rules, "publish", topic)} == publishers, topic
    for teacher in TEACHERS:
        alive = f"/mtaps/teachers/{teacher}/alive"
        assert {e for e, rules in found.items() if may(rules, "publish", alive)} == {f"/mtaps/teachers/{teacher}"}
        assert may(found["/mtaps/learner"], "subscribe", alive) and may(found["/mtaps/env"], "subscribe", alive)
    assert {e for e, rules in found.items() if may(rules, "publish", "/mtaps/teachers/alice/keys")} == \
        {"/mtaps/teachers/alice"}                                       # the study log


def test_every_topic_a_node_reads_is_granted_to_it():
    found = grants()
    reads = {"/mtaps/env": [topics.ACTION, topics.FEEDBACK, topics.TEACHER_EVENTS, topics.PACE],
             "/mtaps/learner": [topics.TRANSITION, topics.FEEDBACK, topics.TEACHER_EVENTS, topics.ENV_INFO],
             "/mtaps/teachers/alice": [topics.ACTION, topics.TRANSITION, topics.ENV_INFO, topics.STATUS],
             "/mtaps/recorder": [*topics.BY_KEY.values(), *topics.BESIDE.values()],
             "/mtaps/pace": [topics.ENV_STATE],
             "/mtaps/session": [topics.TRANSITION, topics.FEEDBACK, topics.TEACHER_EVENTS, topics.STATUS]}
    for enclave, needed in reads.items():
        assert all(may(found[enclave], "subscribe", topic.name) for topic in needed), enclave
    assert all(not may(found[e], "publish", topics.FEEDBACK.name) for e in ("/mtaps/recorder", "/mtaps/session"))

"""mcap-ros2-support's private API, used only through bag/mcap_ros2_private.py: fails loudly, naming what
changed, when the pinned library's schema parse or dynamic encoder is not what the adapter expects."""
from importlib.metadata import version

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from mtaps_ros.bag import mcap_ros2_private, schema

TYPE = "mtaps_interfaces/msg/LearnerStatus"


def test_the_pinned_version_is_the_one_the_adapter_was_checked_against():
    assert version("mcap-ros2-support") == mcap_ros2_private.PINNED_VERSION, (
        "mcap-ros2-support changed: check bag/mcap_ros2_private.py against the new version's private API, "
        "then update PINNED_VERSION")


def test_for_each_msgdef_gives_the_type_and_its_dependencies_with_their_fields():
    found = {}
    mcap_ros2_private.for_each_msgdef(TYPE, schema.msgdef_text(TYPE), lambda full, short, msgdef: found.update(
        {full: (short, msgdef)}))
    # the type by its schema name, each dependency by the name of its MSG: line (pkg/Type)
    assert set(found) == {TYPE, "mtaps_interfaces/TeacherTables", "std_msgs/Header",
                          "builtin_interfaces/Time"}, "for_each_msgdef: other names than the schema's types"
    short, msgdef = found[TYPE]
    assert short == "mtaps_interfaces/LearnerStatus"
    fields = {field.name: field.type for field in msgdef.fields}
    assert fields["global_q"].type == "float64" and fields["global_q"].is_array, "MessageSpecification changed"
    assert not fields["teachers"].is_primitive_type() and fields["teachers"].pkg_name == "mtaps_interfaces"
    assert msgdef.msg_name == "LearnerStatus"


def test_encoders_write_what_the_public_decoder_reads():
    encode = mcap_ros2_private.encoders(TYPE, schema.msgdef_text(TYPE))[TYPE]
    data = encode({"episode": 7, "num_states": 1, "num_actions": 2, "global_q": [0.5, -1.0],
                   "teachers": [{"teacher_id": "t", "q": [1.0, 2.0], "feedback_count": 3}]})
    decode = DecoderFactory().decoder_for("cdr", Schema(id=1, name=TYPE, encoding="ros2msg",
                                                        data=schema.msgdef_text(TYPE).encode()))
    message = decode(data)
    assert (message.episode, list(message.global_q), message.teachers[0].teacher_id) == (7, [0.5, -1.0], "t")

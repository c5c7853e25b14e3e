"""The only door to mcap-ros2-support's private API (its modules starting with `_`): the project needs the
library's parse of a `ros2msg` schema text and its dynamic CDR encoder, which it uses itself but does not
export. Everything else imports them from here, and test/test_mcap_ros2_private.py fails loudly, naming
the function, when the pinned library (requirements.txt) changes them."""
from mcap_ros2._dynamic import _for_each_msgdef, serialize_dynamic

PINNED_VERSION = "0.5.5"     # the version of requirements.txt these were checked against


def for_each_msgdef(schema_name, schema_text, add):
    """Call add(full name "pkg/msg/Type", short name "pkg/Type", MessageSpecification) for the type and
    every dependency in a `ros2msg` schema text, as the library's decoder parses it."""
    _for_each_msgdef(schema_name, schema_text, add)


def encoders(schema_name, schema_text):
    """{type name: function(dict) -> CDR bytes} for the type of a schema text and its dependencies: the
    encoder mcap_ros2.writer.Writer itself uses."""
    return serialize_dynamic(schema_name, schema_text)

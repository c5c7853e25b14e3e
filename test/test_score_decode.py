"""The scorer's decoder (bag/decode.py) against mcap-ros2-support's own: every message of a headless bag,
every type of the project, decodes to the same field values."""
from helpers.headless_bags import recorded  # noqa: F401  (the module fixture)
from mtaps_ros.bag.decode import FastDecoderFactory
from mtaps_ros.bag.qos import TOPICS
from mtaps_ros.bag.reader import BagReader


def fields(message):
    """A decoded message (namedtuple or the library's namespace) as nested plain values, by field name."""
    if isinstance(message, (list, tuple)) and not hasattr(message, "_fields"):
        return [fields(item) for item in message]
    names = getattr(message, "_fields", None) or getattr(message, "__slots__", None)
    if names is None:
        return message
    return {name: fields(getattr(message, name)) for name in names}


def test_every_message_decodes_as_the_library_decodes_it(recorded):
    bag = recorded[0] / "dm_taps" / "trial_001"
    library = list(BagReader(bag).messages())
    fast = list(BagReader(bag, FastDecoderFactory()).messages())
    # EnvState is the live env's (late joiners, the session's end): the headless runner has no env node.
    assert {m.topic for m in fast} == set(TOPICS)
    assert len(fast) == len(library) > 100
    for mine, theirs in zip(fast, library):
        assert (mine.topic, mine.log_time_ns) == (theirs.topic, theirs.log_time_ns)
        assert fields(mine.message) == fields(theirs.message), mine.topic
    status = next(m.message for m in fast if m.topic == "/mtaps/learner/status")
    assert status.teachers and len(status.global_q) == status.num_states * status.num_actions
    assert type(status.global_q[0]) is float and type(status.teachers[0].feedback_count) is int

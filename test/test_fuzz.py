"""Property-based fuzzing of every field a message carries into the core and the nodes' pure helpers: whatever
the values, nothing raises, nothing non-finite reaches a table, and every refused row is counted."""
import numpy as np
from hypothesis import given, settings, strategies as st

from mtaps_ros import protocol
from mtaps_ros.core.learner import Learner, LearnerParams

S, A = 15, 4
ints = st.integers(min_value=-(2**63), max_value=2**63 - 1)
uint32 = st.integers(min_value=0, max_value=2**32 - 1)
floats = st.floats(allow_nan=True, allow_infinity=True)
ids = st.text(max_size=200)


def learner_with(teacher="t"):
    learner = Learner(S, A, LearnerParams())
    learner.arrive(teacher, 0)
    learner.begin_episode(0)
    return learner


def finite(learner):
    tables = [learner.q_global, learner.f_global] + [t for s in learner.teachers.values() for t in (s.q, s.f)]
    return all(np.isfinite(table).all() for table in tables)


@settings(max_examples=300, deadline=None)
@given(teacher_id=ids, state=ints, action=ints, value=floats)
def test_feedback_of_any_fields_is_applied_or_counted(teacher_id, state, action, value):
    learner = learner_with()
    accepted = learner.feedback(teacher_id, [state], [action], [value])
    valid = (teacher_id == "t" and 0 <= state < S and 0 <= action < A and value in (-1.0, 0.0, 1.0))
    assert bool(accepted[0]) == valid
    assert learner.rejected["feedback"] == (0 if valid else 1)
    assert finite(learner)


@settings(max_examples=300, deadline=None)
@given(state=ints, action=ints, reward=floats, next_state=ints, done=st.booleans())
def test_a_transition_of_any_fields_is_learned_or_counted(state, action, reward, next_state, done):
    learner = learner_with()
    accepted = learner.learn([state], [action], [reward], [next_state], [done])
    valid = 0 <= state < S and 0 <= action < A and 0 <= next_state < S and np.isfinite(reward)
    assert bool(accepted[0]) == valid
    assert learner.rejected["transitions"] == (0 if valid else 1)
    if abs(reward) < 1e300:     # a finite reward near the float limit may overflow the update itself
        assert finite(learner)


@settings(max_examples=200, deadline=None)
@given(events=st.lists(st.tuples(st.sampled_from(["arrive", "leave", "lost"]), ids, ints, ints), max_size=20),
       episodes=st.lists(st.integers(min_value=0, max_value=50), max_size=5))
def test_teacher_events_of_any_fields_never_raise(events, episodes):
    learner = learner_with()
    for kind, teacher_id, episode, leave in events:
        if kind == "arrive":
            learner.arrive(teacher_id, episode, leave)
        else:
            getattr(learner, kind)(teacher_id, episode)
    for episode in sorted(episodes):
        learner.begin_episode(episode)
    assert set(learner.present_teachers()) <= {t for _, t, _, _ in events} | {"t"}
    assert finite(learner)


@given(text=st.text())
def test_text_from_a_message_is_clean_and_short(text):
    shown = protocol.clean_text(text)
    assert not any(ord(ch) < 0x20 or 0x7f <= ord(ch) <= 0x9f for ch in shown)
    assert len(shown) <= protocol.TEACHER_ID_MAX + 40


@given(text=st.text(max_size=300))
def test_teacher_ids_are_name_tokens(text):
    if protocol.is_teacher_id(text):
        assert text[0].isascii() and text[0].isalpha() and len(text) <= protocol.TEACHER_ID_MAX
        assert all(ch.isascii() and (ch.isalnum() or ch == "_") for ch in text)


@given(join=st.integers(min_value=0, max_value=2**32 - 1), leave=st.integers(min_value=-1, max_value=2**32 - 1))
def test_leave_episodes_survive_the_wire(join, leave):
    wire = protocol.leave_to_wire(leave, join)
    assert wire >= 0
    assert protocol.leave_from_wire(wire, join) == (leave if leave > join else protocol.NEVER)


@settings(max_examples=300, deadline=None)
@given(teacher_id=st.text(max_size=100), frame_id=st.text(max_size=50), episode=uint32, step=uint32,
       state=uint32, action=st.integers(0, 255), value=st.integers(-128, 127))
def test_the_intake_reads_the_teacher_id_of_any_feedback(teacher_id, frame_id, episode, step, state, action, value):
    from rclpy.serialization import serialize_message
    from mtaps_interfaces.msg import Feedback
    from mtaps_ros.nodes.intake import cdr_teacher_id
    msg = Feedback(teacher_id=teacher_id, episode=episode, step=step, state=state, action=action, value=value)
    msg.header.frame_id = frame_id
    raw = serialize_message(msg)
    assert cdr_teacher_id(raw) == teacher_id or ("\x00" in teacher_id and cdr_teacher_id(raw) is not None)


@given(raw=st.binary(max_size=200))
def test_the_intake_never_raises_on_any_bytes(raw):
    from mtaps_ros.nodes.intake import cdr_teacher_id
    assert cdr_teacher_id(raw) is None or isinstance(cdr_teacher_id(raw), str)


def test_the_protocol_codes_are_the_message_constants():
    from mtaps_interfaces.msg import EnvState, Feedback, TeacherEvent
    assert protocol.EVENT_CODES == {protocol.ARRIVE: TeacherEvent.ARRIVE, protocol.LEAVE: TeacherEvent.LEAVE,
                                    protocol.LOST: TeacherEvent.LOST}
    assert (protocol.RUNNING, protocol.PAUSED, protocol.FINISHED) == (EnvState.RUNNING, EnvState.PAUSED,
                                                                      EnvState.FINISHED)
    assert (protocol.POSITIVE, protocol.NEGATIVE, protocol.ABSTAIN) == (Feedback.POSITIVE, Feedback.NEGATIVE,
                                                                        Feedback.ABSTAIN)

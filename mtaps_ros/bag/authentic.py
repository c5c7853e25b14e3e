"""Which teacher messages of a recorded session were authentic (docs/security.md). The recorder keeps the CDR
as it came, so a bag holds every Feedback and TeacherEvent with its sequence number and tag, and EnvInfo the
session nonce: with the session's keystore (`mtaps score BAG --keys DIR`) each message is checked as the
learner checked it, in the order it was received. Without the keys only signed and unsigned are told apart.
A bag recorded before authentication existed has no nonce and no tags: it says so, and everything in it
counts, as it did then."""
from mtaps_ros.bag.session import LOST
from mtaps_ros.core.auth import Verdict, Verifier, message_fields


def has_tags(session):
    return getattr(session.env_info, "session_nonce", None) is not None


def check_messages(session, keys=None):
    """(report, feedback, events): the per-teacher verdict counts of the bag's teacher messages, and, with
    `keys`, the Feedback and TeacherEvents that pass (the learner's LOST events are its own, never signed, and
    are kept); without keys, or in a bag without tags, every message is kept."""
    if not has_tags(session):
        return {"checked": False, "note": "recorded before authentication: no nonce, no tags"}, \
            session.feedback, session.events
    verifier = Verifier(keys, session.env_info.session_nonce) if keys is not None else None
    counts, kept = {}, {"feedback": [], "teacher_event": []}
    for kind, messages in (("feedback", session.feedback), ("teacher_event", session.events)):
        for msg in messages:
            if kind == "teacher_event" and msg.kind == LOST:
                kept[kind].append(msg)
                continue
            fields = message_fields(kind, msg)
            if verifier is None:
                verdict = "signed" if any(bytes(fields["tag"] or b"")) else "unsigned"
            else:
                verdict = verifier.check(kind, fields)
                if verdict is Verdict.ACCEPTED:
                    kept[kind].append(msg)
                verdict = "authentic" if verdict is Verdict.ACCEPTED else verdict.value
            per_teacher = counts.setdefault(str(msg.teacher_id), {})
            per_kind = per_teacher.setdefault(kind, {})
            per_kind[verdict] = per_kind.get(verdict, 0) + 1
    report = {"checked": verifier is not None, "nonce": session.env_info.session_nonce, "teachers": counts}
    if verifier is None:
        return report, session.feedback, session.events
    return report, kept["feedback"], kept["teacher_event"]

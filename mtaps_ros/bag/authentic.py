"""Which teacher messages of a recorded session were authentic (docs/security.md). The recorder keeps the CDR
as it came, so a bag holds every Feedback and TeacherEvent with its sequence number and tag, and EnvInfo the
session nonce: with the session's keystore (`mtaps score BAG --keys DIR`) each message is checked as the
learner checked it, in the order it was received. Without the keys only signed and unsigned are told apart.
A bag recorded before authentication existed has no nonce and no tags: it says so, and everything in it
counts, as it did then."""
from mtaps_ros.bag.session import LOST
from mtaps_ros.core.auth import Verdict, Verifier, message_fields, nonce_text


def has_tags(session):
    return getattr(session.env_info, "session_nonce", None) is not None


def check_messages(session, keys=None):
    """(report, feedback, events, env_info): the per-teacher verdict counts of the bag's teacher messages and,
    with `keys`, the Feedback and TeacherEvents that pass (the learner's LOST events are its own, never signed,
    and are kept) and the session's EnvInfo: of the bag's EnvInfos (a fake env's may be among them), the one
    whose nonce the most messages verify under. Without keys, or in a bag without tags, everything is kept."""
    if not has_tags(session):
        return {"checked": False, "note": "recorded before authentication: no nonce, no tags"}, \
            session.feedback, session.events, session.env_info
    infos = list({nonce_text(info.session_nonce): info
                  for info in reversed(session.env_infos or [session.env_info])}.values())
    infos.reverse()                     # one per nonce, in the bag's order
    if keys is None:
        report, _ = verdicts(session, None)
        report["nonces"] = [nonce_text(info.session_nonce) for info in infos]
        return report, session.feedback, session.events, session.env_info
    checked = [(verdicts(session, Verifier(keys, nonce_text(info.session_nonce))), info) for info in infos]
    (report, kept), info = max(checked, key=lambda item: len(item[0][1]["feedback"]) + len(item[0][1]["teacher_event"]))
    report["other_nonces"] = [nonce_text(other.session_nonce) for other in infos if other is not info]
    return report, kept["feedback"], kept["teacher_event"], info


def verdicts(session, verifier):
    """(report, kept): verdict counts per teacher and kind ("signed"/"unsigned" without a verifier), and the
    messages the verifier accepts, in the bag's order."""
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
            per_kind = counts.setdefault(str(msg.teacher_id), {}).setdefault(kind, {})
            per_kind[verdict] = per_kind.get(verdict, 0) + 1
    nonce = verifier.nonce if verifier is not None else nonce_text(session.env_info.session_nonce)
    return {"checked": verifier is not None, "nonce": nonce, "teachers": counts}, kept

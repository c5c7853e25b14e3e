"""Who may teach, in the ROS shell (docs/security.md): the gate env_node and learner_node put in front of
every teacher message, and the signer a teacher signs its Feedback and TeacherEvents with. The checks
themselves are core/auth.py's; this module reads the parameters, turns a bad keystore or key file into one
line and exit 2, and moves tags between messages and the core's bytes."""
import numpy as np

from mtaps_ros.core.auth import (AllowList, KeystoreError, MESSAGE_FIELDS, Signer, TeacherGate, load_key,
                                 load_keystore, message_fields, nonce_text)
from mtaps_ros.nodes import runtime

# What each gated kind counts as in a node's Refusals (and so in LearnerStatus.rejected_*).
REFUSAL_KIND = {"feedback": "feedback", "teacher_event": "events"}
# Teacher events held until the session nonce is known (the learner's first EnvInfo), at most.
UNCHECKED_EVENTS_MAX = 10_000


class Admission:
    """A node's gate. The allow-list and keys are read from the node's parameters when it starts (a keystore
    that cannot be used: one line, exit 2); the gate exists once the session nonce is known (`start`)."""

    def __init__(self, node, p):
        self.log = node.get_logger().warning
        allowed = list(p["allowed_teachers"] or []) or None
        self.keys = None
        if p["authentication"]:
            if not p["keystore"]:
                raise runtime.BadInput("authentication is on, and no keystore: give keystore:=DIR (made by `mtaps "
                                       "keys create DIR ID...`), or authentication:=false on a trusted network")
            try:
                self.keys = load_keystore(p["keystore"], allowed)
            except KeystoreError as error:
                raise runtime.BadInput(f"keystore: {error}") from None
            allowed = allowed or sorted(self.keys)
        self.allow = AllowList(allowed)
        self.gate = None

    @property
    def started(self):
        return self.gate is not None

    def start(self, nonce):
        if self.gate is None:
            self.gate = TeacherGate(self.allow, self.keys, nonce, self.log)

    def admit(self, kind, msg, counts):
        """True when the gate admits `msg` (a Feedback or TeacherEvent); a refusal is counted in `counts` (a
        node's Refusals.counts) under the kind's refusal name, and logged by the gate, rate-limited."""
        if self.gate.admit(kind, message_fields(kind, msg)):
            return True
        counts[REFUSAL_KIND[kind]] += 1
        return False

    def describe(self):
        """The summary line: who may teach, whether tags are checked, and what was refused, by verdict and id."""
        if self.gate is None:
            return "no session nonce yet: nothing admitted or refused"
        refused = self.gate.refusals.counts
        details = ", ".join(f"{n} {verdict.value} from {name}" for (verdict, name), n in sorted(
            refused.items(), key=lambda item: (item[0][0].value, item[0][1])))
        return self.gate.describe() + (f" ({details})" if details else "")


class MessageSigner:
    """A teacher's signer: its key file is read when it starts (one that cannot be used: one line, exit 2),
    the nonce comes with the first EnvInfo (with `session_nonce`, when given). Without a key file its messages
    go unsigned."""

    def __init__(self, teacher_id, key_file, session_nonce=""):
        self.teacher_id, self.pinned_nonce = teacher_id, session_nonce
        try:
            self.key = load_key(key_file) if key_file else None
        except KeystoreError as error:
            raise runtime.BadInput(f"key_file: {error}") from None
        self.signer = None

    def takes(self, info):
        """Whether this EnvInfo is the session's: any is when no nonce was given, else the one with it."""
        return not self.pinned_nonce or nonce_text(info.session_nonce) == self.pinned_nonce

    def start(self, info):
        """Sign with the nonce of this EnvInfo from now on."""
        if self.key is not None and self.signer is None:
            self.signer = Signer(self.teacher_id, self.key, nonce_text(info.session_nonce))

    def sign(self, kind, msg):
        """`msg` signed (unchanged when there is no key, or no nonce yet)."""
        return sign_message(self.signer, kind, msg)


def sign_message(signer, kind, msg):
    """`msg` with its sequence and tag set by `signer` (a core Signer, or None: unsigned) over its fields as they
    are; its teacher_id must be the signer's."""
    if signer is not None:
        fields = {name: getattr(msg, name) for name, _ in MESSAGE_FIELDS[kind]}
        msg.sequence, tag = signer.sign(kind, fields)
        msg.tag = np.frombuffer(tag, dtype=np.uint8).copy()
    return msg

"""Who may teach in a session `mtaps session` runs (docs/security.md): the allow-list (mtaps.teachers and
mtaps.people, or /**.allowed_teachers), the keystore with a key per oracle (a temporary one unless
--keystore DIR is given), the session nonce, the node arguments that carry them, and the gate the session's
own observer applies, so that its summary credits nobody with a message the learner refused.

With authentication off (/**: authentication: false, for a trusted network) no keys are made, the
allow-list still holds, and the summary says so."""
import shutil
import sys
import tempfile
from dataclasses import dataclass, field

from mtaps_ros.core.auth import (AllowList, KeystoreError, Signer, TeacherGate, create_key, key_path, load_keystore,
                                 message_fields, new_nonce, open_keystore)


class SessionAuthError(Exception):
    """A keystore the session cannot use; one line."""


@dataclass
class SessionAuth:
    on: bool
    allowed: list                       # the allow-list; empty: anyone (authentication off, nobody named)
    nonce: str
    keystore: str = ""                  # '' when authentication is off
    temporary: bool = False             # made for this session, removed at its end
    keys: dict = field(default_factory=dict, repr=False)

    def node_args(self):
        """What env_node and learner_node are given beside the config (the config's /** holds the rest)."""
        args = ["-p", f"session_nonce:=\"{self.nonce}\""]       # quoted: all-decimal digits would be an integer
        args += ["-p", f"allowed_teachers:=[{', '.join(self.allowed)}]"] if self.allowed else []
        return args + (["-p", f"keystore:={self.keystore}"] if self.on else [])

    def keys_path(self, teacher_id):
        return key_path(self.keystore, teacher_id)

    def teacher_args(self, teacher_id):
        """An oracle's: its key, and the nonce, so that it takes no fake env's EnvInfo."""
        key = ["-p", f"key_file:={self.keys_path(teacher_id)}"] if self.on else []
        return ["-p", f"session_nonce:=\"{self.nonce}\"", *key]

    def observer_gate(self, log):
        """The gate of the session's observer: the learner's checks, on what the session counts."""
        return TeacherGate(AllowList(self.allowed or None), self.keys if self.on else None, self.nonce, log)

    def admit(self, gate, kind, msg):
        return gate.admit(kind, message_fields(kind, msg))

    def leave_signer(self, teacher_id):
        """A Signer for the LEAVE the session sends for a dead teacher (None when unsigned)."""
        return Signer(teacher_id, self.keys[teacher_id], self.nonce) if self.on and teacher_id in self.keys else None

    def describe(self):
        who = f"{len(self.allowed)} allow-listed teacher(s) ({', '.join(self.allowed)})" if self.allowed \
            else "any teacher id"
        if not self.on:
            return f"teacher messages: {who}, authentication OFF (trusted network): tags are not checked"
        where = "a temporary keystore" if self.temporary else f"keystore {self.keystore}"
        return f"teacher messages: {who}, HMAC-SHA256 tags and sequence numbers checked ({where})"

    def summary(self, gate):
        """The session summary's lines: how teachers were admitted, and what the session's observer refused."""
        refused = sorted(gate.refusals.counts.items(), key=lambda item: (item[0][0].value, item[0][1]))
        details = "".join(f"\n  {n} {verdict.value} from {name}" for (verdict, name), n in refused)
        return (f"{self.describe()}\nrefused teacher messages (seen by the session; the learner's and env's logs "
                f"count their own): {gate.refusals.total()}{details}")

    def close(self):
        if self.temporary:
            shutil.rmtree(self.keystore, ignore_errors=True)


def session_auth(config, keystore=None):
    """The session's authentication set-up. With authentication on, a key is made for every oracle and person
    without one in `keystore` (a temporary directory when None); a person's key path is printed, for the
    operator to hand over. SessionAuthError when the keystore cannot be used."""
    auth, nonce = config.auth, new_nonce()
    allowed = list(auth["allowed_teachers"] or ()) or list(dict.fromkeys(config.session_teachers + config.people))
    if not auth["authentication"]:
        return SessionAuth(False, allowed, nonce)
    if auth["keystore"] and keystore is None:
        keystore = auth["keystore"]
    temporary = keystore is None
    directory = tempfile.mkdtemp(prefix="mtaps-keys-") if temporary else str(keystore)
    try:
        open_keystore(directory, create=True)
        for teacher_id in allowed:
            if not key_path(directory, teacher_id).exists():
                create_key(directory, teacher_id)
                if teacher_id in config.people:
                    print(f"mtaps session: a key for {teacher_id}: {key_path(directory, teacher_id)} (hand it over; "
                          f"they run `mtaps teach --id {teacher_id} --key FILE`)", file=sys.stderr, flush=True)
        keys = load_keystore(directory, allowed)
    except KeystoreError as error:
        if temporary:
            shutil.rmtree(directory, ignore_errors=True)
        raise SessionAuthError(str(error)) from None
    return SessionAuth(True, allowed, nonce, directory, temporary, keys)

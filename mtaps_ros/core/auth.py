"""Who is teaching: per-teacher secret keys, HMAC-SHA256 tags on teacher messages, and the allow-list.

DDS Security (sros2) is the transport-level answer, but the PyPI Fast DDS build has no security libraries
(docs/security.md). This module is the application-level layer the nodes use instead: a teacher signs the
fields of each Feedback and TeacherEvent it sends; the learner and the env admit a message only when its
sender is allow-listed, its tag verifies under that sender's key, and its sequence number was never seen.

Canonical encoding (what a tag covers), all integers big-endian:
    b"mtaps-auth-v1\\0"                 domain separation from any other use of the key
    str(kind)                           "feedback" or "teacher_event": a tag of one type never passes as the other
    str(nonce)                          the session's nonce: a tag recorded in another session does not replay
    str(teacher_id)
    u64(sequence)                       per teacher and kind, increasing
    the kind's fields in MESSAGE_FIELDS order, each as its declared type
where str(x) = u32(len(utf8(x))) + utf8(x), and u8/i8/u32/u64 are fixed-width. header.stamp is left out on
purpose: clocks are not assumed to agree between hosts, stamps are for latency figures only.

Plain Python (hmac, hashlib, secrets): no rclpy, so bags, tests and tools can check tags too."""
import hashlib
import hmac
import os
import re
import secrets
import stat
import struct
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

TEACHER_ID = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
KEY_BYTES = 32
TAG_BYTES = 32
KEY_SUFFIX = ".key"
DOMAIN = b"mtaps-auth-v1\0"
# Sequence numbers below the highest accepted one by this much or more are refused as old; inside it, each
# number is accepted once (IPsec's anti-replay window, RFC 4303 3.4.3).
REPLAY_WINDOW = 64

# kind -> ((field, type), ...): the signed fields of each message, in encoding order (beside teacher_id,
# sequence and the nonce). Types: u8, i8, u32 (as in the .msg files), str.
MESSAGE_FIELDS = {
    "feedback": (("episode", "u32"), ("step", "u32"), ("state", "u32"), ("action", "u8"), ("value", "i8"),
                 ("moves_late", "u32"), ("retraction", "u8")),
    "teacher_event": (("kind", "u8"), ("episode", "u32"), ("leave_episode", "u32"), ("description", "str")),
}
_FORMATS = {"u8": ">B", "i8": ">b", "u32": ">I", "u64": ">Q"}
# Every field a gate reads from a message: the signed ones, and the tag.
GATED_FIELDS = {kind: ("teacher_id", "sequence", "tag") + tuple(name for name, _ in fields)
                for kind, fields in MESSAGE_FIELDS.items()}


class KeystoreError(Exception):
    """A keystore or key file that must not be used; the message is one line and never holds key bytes."""


class SecretKey:
    """A teacher's key. Its repr, str and any error about it never show the bytes; it cannot be pickled."""
    __slots__ = ("_bytes",)

    def __init__(self, key_bytes: bytes):
        if not isinstance(key_bytes, bytes) or len(key_bytes) != KEY_BYTES:
            raise ValueError(f"a key is {KEY_BYTES} bytes")
        self._bytes = key_bytes

    def mac(self, message: bytes) -> bytes:
        return hmac.new(self._bytes, message, hashlib.sha256).digest()

    def fingerprint(self) -> str:
        """16 hex digits that tell keys apart without revealing them (a hash, not the key)."""
        return hashlib.sha256(b"mtaps-key-fingerprint\0" + self._bytes).hexdigest()[:16]

    def hex(self) -> str:
        """The key as written in its file; only keystore code calls this."""
        return self._bytes.hex()

    def __repr__(self):
        return f"SecretKey(fingerprint={self.fingerprint()})"

    __str__ = __repr__

    def __reduce__(self):
        raise TypeError("a SecretKey is not pickled")


def _encode(value, kind: str) -> bytes:
    if kind == "str":
        data = str(value).encode("utf-8")
        return struct.pack(">I", len(data)) + data
    return struct.pack(_FORMATS[kind], int(value))


def message_fields(kind: str, msg) -> dict:
    """The fields a tag covers, and the tag, read off a message object (a ROS message or a decoded one): what
    the gate and the scorer check. A field the message lacks (a bag recorded before authentication) is None."""
    return {name: getattr(msg, name, None) for name in GATED_FIELDS[kind]}


NONCE_BYTES = 16


def new_nonce() -> str:
    """A session's nonce: 32 random hex digits (EnvInfo.session_nonce carries its 16 bytes)."""
    return secrets.token_hex(NONCE_BYTES)


def nonce_text(value) -> str:
    """The nonce as tags cover it, 32 hex digits, from EnvInfo.session_nonce's 16 bytes (an array or a list)."""
    return bytes(bytearray(value)).hex()


def canonical_bytes(kind: str, nonce: str, fields: Mapping) -> bytes:
    """The bytes a tag covers (see the module docstring). `fields` holds teacher_id, sequence and the kind's
    MESSAGE_FIELDS, e.g. a decoded message as a dict. struct.error / KeyError on values that do not fit."""
    parts = [DOMAIN, _encode(kind, "str"), _encode(nonce, "str"), _encode(fields["teacher_id"], "str"),
             _encode(fields["sequence"], "u64")]
    parts += [_encode(fields[name], field_type) for name, field_type in MESSAGE_FIELDS[kind]]
    return b"".join(parts)


def sign_fields(key: SecretKey, kind: str, nonce: str, fields: Mapping) -> bytes:
    """The 32-byte HMAC-SHA256 tag of a message's fields (teacher_id and sequence included)."""
    return key.mac(canonical_bytes(kind, nonce, fields))


class Signer:
    """A teacher's side: numbers and signs its messages. Sequences start from the teacher's own clock in ns,
    so a teacher restarted within a session continues above its earlier numbers (only its own clock is
    compared with itself; no two hosts' clocks are)."""

    def __init__(self, teacher_id: str, key: SecretKey, nonce: str, start: int | None = None):
        self.teacher_id, self._key, self.nonce = teacher_id, key, nonce
        first = time.time_ns() if start is None else start
        self._next = {kind: first for kind in MESSAGE_FIELDS}

    def sign(self, kind: str, fields: Mapping) -> tuple[int, bytes]:
        """(sequence, tag) for a message of `kind` with these fields (teacher_id and sequence are filled in)."""
        sequence = self._next[kind]
        self._next[kind] = sequence + 1
        return sequence, sign_fields(self._key, kind, self.nonce, dict(fields, teacher_id=self.teacher_id,
                                                                        sequence=sequence))

    def __repr__(self):
        return f"Signer({self.teacher_id!r})"


class Verdict(Enum):
    ACCEPTED = "accepted"
    NOT_ALLOWED = "not allowed"        # the id is not on the session's allow-list
    NO_KEY = "no key"                  # allowed, but the keystore has no key for it
    MISSING_TAG = "missing tag"
    BAD_TAG = "bad tag"
    REPLAYED = "replayed"              # this sequence number was already accepted
    OLD = "old"                        # below the replay window
    MALFORMED = "malformed"            # fields that do not encode (out of range, wrong type)


@dataclass
class _ReplayState:
    """Highest accepted sequence and a bitmap of the REPLAY_WINDOW numbers below it (bit i: highest - i)."""
    highest: int = -1
    seen: int = 0

    def verdict(self, sequence: int) -> Verdict:
        if sequence > self.highest:
            return Verdict.ACCEPTED
        behind = self.highest - sequence
        if behind >= REPLAY_WINDOW:
            return Verdict.OLD
        return Verdict.REPLAYED if self.seen >> behind & 1 else Verdict.ACCEPTED

    def record(self, sequence: int) -> None:
        if sequence > self.highest:
            shift = sequence - self.highest
            self.seen = ((self.seen << shift) | 1) & ((1 << REPLAY_WINDOW) - 1) if shift < REPLAY_WINDOW else 1
            self.highest = sequence
        else:
            self.seen |= 1 << (self.highest - sequence)


class Verifier:
    """The receiving side: checks a message's tag under its sender's key, then its sequence number. A forged
    message never moves the replay window, because the tag is checked first."""

    def __init__(self, keys: Mapping[str, SecretKey], nonce: str):
        self._keys, self.nonce = dict(keys), nonce
        self._replay: dict[tuple[str, str], _ReplayState] = {}

    def check(self, kind: str, fields: Mapping) -> Verdict:
        """The verdict on a decoded message (a dict with teacher_id, sequence, tag and the kind's fields);
        ACCEPTED records its sequence number."""
        key = self._keys.get(str(fields.get("teacher_id")))
        if key is None:
            return Verdict.NO_KEY
        tag = fields.get("tag")
        tag = b"" if tag is None else bytes(tag)
        if not any(tag):
            return Verdict.MISSING_TAG
        try:
            expected = sign_fields(key, kind, self.nonce, fields)
            sequence = int(fields["sequence"])
        except (KeyError, TypeError, ValueError, struct.error):
            return Verdict.MALFORMED
        if not hmac.compare_digest(tag, expected):
            return Verdict.BAD_TAG
        state = self._replay.setdefault((kind, str(fields["teacher_id"])), _ReplayState())
        verdict = state.verdict(sequence)
        if verdict is Verdict.ACCEPTED:
            state.record(sequence)
        return verdict

    def __repr__(self):
        return f"Verifier(teachers={sorted(self._keys)})"


# --- the allow-list, and logging refusals without flooding -------------------------------------------------
def printable(text, limit: int = 64) -> str:
    """An id as it may be logged: sender-controlled text, so control characters go and length is bounded."""
    text = "".join(ch if ch.isprintable() else "?" for ch in str(text))
    return text if len(text) <= limit else text[:limit] + "..."


@dataclass
class RefusalLog:
    """Counts refused messages by (verdict, id) and logs the first of each at once, then at most one line
    per `interval_s` with what was refused since. At most `max_ids` distinct ids are kept by name (a flood
    of made-up ids must not grow memory); the rest are counted under "<other>"."""
    log: Callable[[str], None]
    interval_s: float = 10.0
    max_ids: int = 1000
    clock: Callable[[], float] = time.monotonic
    counts: dict = field(default_factory=dict)
    _since_last: dict = field(default_factory=dict)
    _last_line: float = float("-inf")

    def refuse(self, verdict: Verdict, teacher_id, kind: str) -> None:
        name = printable(teacher_id)
        if (verdict, name) not in self.counts and len(self.counts) >= self.max_ids:
            name = "<other>"
        key = (verdict, name)
        first = key not in self.counts
        self.counts[key] = self.counts.get(key, 0) + 1
        now = self.clock()
        if first:
            self.log(f"refused {kind} from {name!r}: {verdict.value} (first; further ones are counted)")
            self._last_line = now
            return
        self._since_last[key] = self._since_last.get(key, 0) + 1
        if now - self._last_line >= self.interval_s:
            summary = ", ".join(f"{n} {v.value} from {t!r}" for (v, t), n in sorted(
                self._since_last.items(), key=lambda item: (item[0][0].value, item[0][1])))
            self.log(f"refused since the last report: {summary}")
            self._since_last.clear()
            self._last_line = now

    def total(self) -> int:
        return sum(self.counts.values())


class AllowList:
    """The teachers who may take part (the session config names them). None: open, everyone may (a trusted
    network; the session summary must say so)."""

    def __init__(self, allowed: Iterable[str] | None):
        self.allowed = None if allowed is None else frozenset(allowed)

    @property
    def open(self) -> bool:
        return self.allowed is None

    def admits(self, teacher_id) -> bool:
        return self.allowed is None or teacher_id in self.allowed

    def __repr__(self):
        return "AllowList(open)" if self.open else f"AllowList({sorted(self.allowed)})"


class TeacherGate:
    """What a learner or env calls on every teacher message: allow-list, then (when authentication is on)
    tag and sequence. Refusals are counted in `refusals` and logged once per id, then rate-limited.

        gate = TeacherGate(AllowList(ids), load_keystore(DIR), nonce, log=node.get_logger().warning)
        if not gate.admit("feedback", fields): return"""

    def __init__(self, allow: AllowList, keys: Mapping[str, SecretKey] | None, nonce: str,
                 log: Callable[[str], None], interval_s: float = 10.0):
        self.allow = allow
        self.verifier = None if keys is None else Verifier(keys, nonce)
        self.refusals = RefusalLog(log, interval_s)

    @property
    def authenticated(self) -> bool:
        return self.verifier is not None

    def verdict(self, kind: str, fields: Mapping) -> Verdict:
        teacher_id = fields.get("teacher_id")
        if not self.allow.admits(teacher_id):
            return Verdict.NOT_ALLOWED
        return Verdict.ACCEPTED if self.verifier is None else self.verifier.check(kind, fields)

    def admit(self, kind: str, fields: Mapping) -> bool:
        verdict = self.verdict(kind, fields)
        if verdict is not Verdict.ACCEPTED:
            self.refusals.refuse(verdict, fields.get("teacher_id"), kind)
        return verdict is Verdict.ACCEPTED

    def describe(self) -> str:
        """One line for the session summary."""
        allowed = self.allow.allowed
        who = "any teacher id" if allowed is None else f"{len(allowed)} allow-listed teacher(s)"
        how = "HMAC-SHA256 tags checked" if self.authenticated else "authentication OFF (trusted network)"
        return f"{who}, {how}; {self.refusals.total()} message(s) refused"


# --- the keystore: a directory of <id>.key files, owner-only ----------------------------------------------
def _check_private(path: Path, st: os.stat_result, what: str) -> None:
    if st.st_uid != os.getuid():
        raise KeystoreError(f"{path}: {what} is owned by uid {st.st_uid}, not by this user ({os.getuid()})")
    if st.st_mode & 0o077:
        fix = "chmod 700" if what == "keystore" else "chmod 600"
        raise KeystoreError(f"{path}: {what} is accessible to others (mode {stat.S_IMODE(st.st_mode):04o}); "
                            f"{fix} it")


def key_path(directory, teacher_id: str) -> Path:
    if not TEACHER_ID.fullmatch(str(teacher_id)):
        raise KeystoreError(f"{printable(teacher_id)!r}: not a teacher id (a letter, then letters, digits, _)")
    return Path(directory) / f"{teacher_id}{KEY_SUFFIX}"


def open_keystore(directory, create: bool = False) -> Path:
    """The keystore directory, checked owner-only (0700); created so when `create`."""
    path = Path(directory)
    if create:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise KeystoreError(f"{path}: no such keystore (make one with `mtaps keys create {path} ID...`)") from None
    if not stat.S_ISDIR(st.st_mode):
        raise KeystoreError(f"{path}: not a directory")
    _check_private(path, st, "keystore")
    return path


def create_key(directory, teacher_id: str) -> SecretKey:
    """A new random key in DIRECTORY/<id>.key (0600, written exclusively: an existing key is never replaced)."""
    path = key_path(open_keystore(directory, create=True), teacher_id)
    key = SecretKey(secrets.token_bytes(KEY_BYTES))
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    except FileExistsError:
        raise KeystoreError(f"{path}: a key for {teacher_id!r} exists already (delete it to replace it)") from None
    with os.fdopen(fd, "w") as out:
        out.write(key.hex() + "\n")
    return key


def load_key(path) -> SecretKey:
    """The key in one key file, refused unless the file is this user's and owner-only."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except FileNotFoundError:
        raise KeystoreError(f"{path}: no such key file") from None
    except OSError as error:
        raise KeystoreError(f"{path}: cannot open the key file ({error.strerror})") from None
    with os.fdopen(fd) as handle:
        st = os.fstat(handle.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise KeystoreError(f"{path}: not a regular file")
        _check_private(path, st, "key file")
        text = handle.read(4 * KEY_BYTES).strip()
    try:
        key_bytes = bytes.fromhex(text)
        return SecretKey(key_bytes)
    except ValueError:
        raise KeystoreError(f"{path}: not a key file ({2 * KEY_BYTES} hex digits expected)") from None


def load_keystore(directory, teacher_ids: Iterable[str] | None = None) -> dict[str, SecretKey]:
    """{id: key} of every key in the keystore, or of `teacher_ids` (each must have one)."""
    path = open_keystore(directory)
    if teacher_ids is None:
        teacher_ids = sorted(p.name[:-len(KEY_SUFFIX)] for p in path.glob(f"*{KEY_SUFFIX}"))
    return {teacher_id: load_key(key_path(path, teacher_id)) for teacher_id in teacher_ids}

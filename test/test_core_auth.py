"""core/auth.py: keystore permissions, tags over the canonical encoding, replay refusal, the allow-list, and
keys that never show up in reprs, errors or logs. The CLI runs as the installed `mtaps keys`."""
import os
import pickle
import stat
import subprocess
import sys

import pytest

from mtaps_ros.core.auth import (REPLAY_WINDOW, AllowList, KeystoreError, SecretKey, Signer, TeacherGate,
                                 Verdict, Verifier, canonical_bytes, create_key, load_key, load_keystore,
                                 sign_fields)

MTAPS = [sys.prefix + "/bin/mtaps"]
NONCE = "session-7f3a"
FEEDBACK = {"episode": 3, "step": 5, "state": 7, "action": 1, "value": -1, "moves_late": 2, "retraction": True}


def signed(signer, message_kind="feedback", **fields):
    fields = dict(FEEDBACK, **fields) if message_kind == "feedback" else fields
    sequence, tag = signer.sign(message_kind, fields)
    return dict(fields, teacher_id=signer.teacher_id, sequence=sequence, tag=tag)


@pytest.fixture
def keys(tmp_path):
    store = tmp_path / "keys"
    return store, {"alice": create_key(store, "alice"), "bob": create_key(store, "bob")}


def test_keystore_is_owner_only_and_keys_load_back(keys):
    store, made = keys
    assert stat.S_IMODE(store.stat().st_mode) == 0o700
    assert stat.S_IMODE((store / "alice.key").stat().st_mode) == 0o600
    loaded = load_keystore(store)
    assert sorted(loaded) == ["alice", "bob"]
    assert loaded["alice"].fingerprint() == made["alice"].fingerprint() != made["bob"].fingerprint()


def test_a_key_file_readable_by_others_is_refused_in_one_line(keys):
    store, _ = keys
    (store / "alice.key").chmod(0o644)
    with pytest.raises(KeystoreError) as error:
        load_key(store / "alice.key")
    assert str(error.value) == f"{store / 'alice.key'}: key file is accessible to others (mode 0644); chmod 600 it"
    store.chmod(0o755)
    with pytest.raises(KeystoreError, match="keystore is accessible to others .* chmod 700"):
        load_keystore(store)


def test_an_existing_key_is_never_replaced_and_ids_are_checked(keys):
    store, made = keys
    with pytest.raises(KeystoreError, match="exists already"):
        create_key(store, "alice")
    assert load_key(store / "alice.key").fingerprint() == made["alice"].fingerprint()
    with pytest.raises(KeystoreError, match="not a teacher id"):
        create_key(store, "../evil")


def test_a_symlinked_key_file_is_refused(keys, tmp_path):
    store, _ = keys
    (tmp_path / "link.key").symlink_to(store / "alice.key")
    with pytest.raises(KeystoreError, match="cannot open"):
        load_key(tmp_path / "link.key")


def test_keys_never_appear_in_reprs_errors_or_pickles(keys, tmp_path):
    store, made = keys
    secret = made["alice"].hex()
    signer = Signer("alice", made["alice"], NONCE)
    texts = [repr(made["alice"]), str(made["alice"]), repr(signer), repr(Verifier(made, NONCE)),
             repr(load_keystore(store))]
    with pytest.raises(TypeError) as pickled:
        pickle.dumps(made["alice"])
    texts.append(str(pickled.value))
    (store / "alice.key").chmod(0o640)
    with pytest.raises(KeystoreError) as error:
        load_key(store / "alice.key")
    texts.append(str(error.value))
    bad = tmp_path / "bad"
    bad.mkdir(mode=0o700)
    (bad / "x.key").write_text(secret[:-2] + "zz\n")
    (bad / "x.key").chmod(0o600)
    with pytest.raises(KeystoreError) as error:
        load_key(bad / "x.key")
    texts.append(str(error.value))
    assert all(secret not in text and secret[:16] not in text for text in texts), texts


def test_canonical_encoding_is_exact():
    fields = dict(FEEDBACK, teacher_id="al", sequence=258)
    expected = (b"mtaps-auth-v1\0" + b"\0\0\0\x08feedback" + b"\0\0\0\x0csession-7f3a" + b"\0\0\0\x02al"
                + (258).to_bytes(8, "big") + (3).to_bytes(4, "big") + (5).to_bytes(4, "big")
                + (7).to_bytes(4, "big") + b"\x01" + b"\xff" + (2).to_bytes(4, "big") + b"\x01")
    assert canonical_bytes("feedback", NONCE, fields) == expected


def test_a_signed_message_verifies_once(keys):
    _, made = keys
    verifier = Verifier(made, NONCE)
    message = signed(Signer("alice", made["alice"], NONCE))
    assert verifier.check("feedback", message) is Verdict.ACCEPTED
    assert verifier.check("feedback", message) is Verdict.REPLAYED


@pytest.mark.parametrize("change, verdict", [
    ({"value": 1}, Verdict.BAD_TAG),                   # a field altered in flight
    ({"teacher_id": "bob"}, Verdict.BAD_TAG),          # alice's tag passed off as bob's
    ({"teacher_id": "mallory"}, Verdict.NO_KEY),
    ({"tag": bytes(32)}, Verdict.MISSING_TAG),         # an unsigned message: all-zero tag
    ({"tag": None}, Verdict.MISSING_TAG),
    ({"tag": b"\x01" * 31}, Verdict.BAD_TAG),
    ({"episode": -1}, Verdict.MALFORMED),
    ({"sequence": "x"}, Verdict.MALFORMED),
])
def test_wrong_or_missing_tags_are_refused(keys, change, verdict):
    _, made = keys
    message = dict(signed(Signer("alice", made["alice"], NONCE)), **change)
    assert Verifier(made, NONCE).check("feedback", message) is verdict


def test_a_tag_from_another_session_or_kind_does_not_replay(keys):
    _, made = keys
    message = signed(Signer("alice", made["alice"], "another-session"))
    assert Verifier(made, NONCE).check("feedback", message) is Verdict.BAD_TAG
    event = signed(Signer("alice", made["alice"], NONCE), "teacher_event", kind=1, episode=4, leave_episode=0,
                   description="human")
    verifier = Verifier(made, NONCE)
    assert verifier.check("teacher_event", event) is Verdict.ACCEPTED
    assert verifier.check("teacher_event", dict(event, kind=0)) is Verdict.BAD_TAG       # LEAVE made ARRIVE


def test_reordering_inside_the_window_is_accepted_and_older_refused(keys):
    _, made = keys
    signer = Signer("alice", made["alice"], NONCE, start=1000)
    messages = [signed(signer, step=i) for i in range(REPLAY_WINDOW + 2)]
    verifier = Verifier(made, NONCE)
    order = [2, 0, 1] + list(range(3, REPLAY_WINDOW + 2))
    assert [verifier.check("feedback", messages[i]) for i in order] == [Verdict.ACCEPTED] * len(order)
    assert verifier.check("feedback", messages[0]) is Verdict.OLD              # 65 behind the highest
    assert verifier.check("feedback", messages[5]) is Verdict.REPLAYED
    # kinds are separate streams: an event numbered below accepted feedback is fine
    assert verifier.check("teacher_event", signed(Signer("alice", made["alice"], NONCE, start=1), "teacher_event",
                                                  kind=0, episode=0, leave_episode=0, description="")) \
        is Verdict.ACCEPTED


def test_a_forged_message_does_not_move_the_window(keys):
    _, made = keys
    signer = Signer("alice", made["alice"], NONCE, start=10)
    verifier = Verifier(made, NONCE)
    forged = dict(signed(Signer("alice", SecretKey(os.urandom(32)), NONCE, start=10**12)))
    assert verifier.check("feedback", forged) is Verdict.BAD_TAG
    assert verifier.check("feedback", signed(signer)) is Verdict.ACCEPTED


def test_signer_sequences_increase_per_kind():
    signer = Signer("alice", SecretKey(bytes(range(32))), NONCE, start=5)
    assert [signer.sign("feedback", FEEDBACK)[0] for _ in range(3)] == [5, 6, 7]
    assert signer.sign("teacher_event", {"kind": 0, "episode": 0, "leave_episode": 0, "description": ""})[0] == 5
    assert sign_fields(SecretKey(bytes(range(32))), "feedback", NONCE, dict(FEEDBACK, teacher_id="alice",
                                                                           sequence=5)) == \
        Signer("alice", SecretKey(bytes(range(32))), NONCE, start=5).sign("feedback", FEEDBACK)[1]


def test_gate_refuses_ids_off_the_allow_list_and_logs_each_once_then_rate_limited(keys):
    _, made = keys
    lines, now = [], [0.0]
    gate = TeacherGate(AllowList(["alice"]), made, NONCE, log=lines.append)
    gate.refusals.clock = lambda: now[0]
    rogue = signed(Signer("bob", made["bob"], NONCE))
    for _ in range(100):
        assert not gate.admit("feedback", rogue)
    assert gate.refusals.counts == {(Verdict.NOT_ALLOWED, "bob"): 100}
    assert len(lines) == 1 and "refused feedback from 'bob': not allowed" in lines[0]
    now[0] = 10.0
    gate.admit("feedback", rogue)
    assert lines[-1] == "refused since the last report: 100 not allowed from 'bob'"
    assert gate.admit("feedback", signed(Signer("alice", made["alice"], NONCE)))
    assert "1 allow-listed teacher(s), HMAC-SHA256 tags checked; 101 message(s) refused" == gate.describe()


def test_a_flood_of_made_up_ids_is_counted_in_bounded_memory():
    lines = []
    gate = TeacherGate(AllowList([]), None, NONCE, log=lines.append)
    for i in range(3000):
        gate.admit("teacher_event", {"teacher_id": f"rogue{i}\x1b[2J"})
    assert len(gate.refusals.counts) == 1001 and gate.refusals.total() == 3000
    assert all("\x1b" not in line for line in lines)


def test_open_gate_without_keys_admits_everyone_and_says_so():
    gate = TeacherGate(AllowList(None), None, NONCE, log=print)
    assert gate.admit("feedback", dict(FEEDBACK, teacher_id="anyone"))
    assert gate.describe() == "any teacher id, authentication OFF (trusted network); 0 message(s) refused"


def test_core_auth_imports_no_ros_or_bags():
    probe = ("import sys, mtaps_ros.core.auth, mtaps_ros.cli.keys\n"
             "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'mcap') or "
             "m.startswith(('mtaps_ros.nodes', 'mtaps_ros.bag'))))")
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert result.stdout.strip() == "[]", result.stderr



def test_mtaps_keys_create_and_list(tmp_path):
    store = tmp_path / "ks"
    made = subprocess.run(MTAPS + ["keys", "create", str(store), "alice", "bob"], capture_output=True, text=True,
                          timeout=60)
    assert made.returncode == 0, made.stderr
    listed = subprocess.run(MTAPS + ["keys", "list", str(store)], capture_output=True, text=True, timeout=60)
    fingerprints = {line.split()[0]: line.split()[1] for line in listed.stdout.splitlines()}
    assert fingerprints == {tid: load_key(store / f"{tid}.key").fingerprint() for tid in ("alice", "bob")}
    secrets_ = [(store / f"{tid}.key").read_text().strip() for tid in ("alice", "bob")]
    assert not any(s in made.stdout + listed.stdout for s in secrets_)
    again = subprocess.run(MTAPS + ["keys", "create", str(store), "carol", "alice"], capture_output=True,
                           text=True, timeout=60)
    assert again.returncode == 2 and again.stderr.count("\n") == 1 and "exists already" in again.stderr
    assert not (store / "carol.key").exists()
    bad = subprocess.run(MTAPS + ["keys", "create", str(store), "ok", "9bad"], capture_output=True, text=True,
                         timeout=60)
    assert bad.returncode == 2 and "not a teacher id" in bad.stderr and not (store / "ok.key").exists()
    (store / "bob.key").chmod(0o604)
    refused = subprocess.run(MTAPS + ["keys", "list", str(store)], capture_output=True, text=True, timeout=60)
    assert refused.returncode == 2 and refused.stderr.strip().endswith("chmod 600 it")
    assert "Traceback" not in refused.stderr

"""Issue 8 items 1-2 over real DDS: only allow-listed teachers whose messages carry a valid tag and a new
sequence number are admitted. A rogue process (test/scripts/rogue_teacher.py) sends Feedback and LEAVE under a present
oracle's id, replays and alters its signed messages, and a made-up id sends ARRIVE and Feedback: all are refused
and counted, and the session learns exactly what the headless runner learns. Keys never reach a log or a bag;
`mtaps score --keys` tells the authentic messages in the bag from the rest."""
import json
import re
import subprocess

from conftest import ROOT, VENV, wait_for
from helpers.ros_observer import observing
from test_faults import PYTHON, assert_learner_equals_runner
from test_human_teacher import joined, start_teacher, teach, tmux  # noqa: F401  (tmux: the fixture)
from test_human_teacher import write_config as paced_config
from test_session import CONFIG, EPISODES, run_session

from mtaps_ros.core.auth import load_keystore

ROGUE = ROOT / "test" / "scripts" / "rogue_teacher.py"
MTAPS = VENV / "bin" / "mtaps"
ADMITTED = re.compile(r"teachers admitted: (.*)")
# biased_right stays to the end, so that the rogue's messages under its id, which come later than the genuine
# ones on this busy machine, still reach a learner and an env that read its messages.
AUTH_EPISODES = 12
AUTH_CONFIG = CONFIG.replace("{tables}", "").replace("leave_episode: 3}", "leave_episode: -1}").replace(
    f"episodes: {EPISODES}", f"episodes: {AUTH_EPISODES}")


def write_config(tmp_path, extra_shared=""):
    path = tmp_path / "auth.yaml"
    path.write_text(AUTH_CONFIG.replace("max_moves: 40}", f"max_moves: 40{extra_shared}}}"))
    return path


def rogue_sent(processes, rogue):
    processes.stop(rogue)
    return json.loads(rogue.log_path.read_text().strip().splitlines()[-1])


def admitted_line(path):
    """The node's last 'teachers admitted: ...' line (its summary of the gate)."""
    return ADMITTED.findall(path.read_text())[-1]


def refused_count(line, verdict, teacher_id):
    found = re.search(rf"(\d+) {verdict} from {teacher_id}\b", line)
    return int(found.group(1)) if found else 0


def test_a_rogue_under_a_present_oracles_id_and_a_made_up_id_are_refused_and_change_nothing(
        tmp_path, ros_env, processes):
    rogue = processes.start_ready(PYTHON, ROGUE, "--teacher", "biased_right", "--intruder", "intruder",
                                  "--leave-at-episode", "6", "--fake-env-info", "env_a", name="rogue_teacher")
    logs, keystore, bag = tmp_path / "logs", tmp_path / "keys", tmp_path / "bag"
    config = write_config(tmp_path)
    log, summary = run_session(config, ros_env, tmp_path / "log.json", "--logs", logs, "--keystore", keystore,
                               "--record", bag)
    sent = rogue_sent(processes, rogue)
    assert sent["unsigned feedback"] > 0 and sent["forged feedback"] > 0 and sent["replayed"] > 0
    assert sent["forged LEAVE"] == 2 and sent["replayed ARRIVE"] == 1 and sent["intruder ARRIVE"] == 2
    assert sent["fake EnvInfo"] == 1        # taken, it would stall the session: the nonce is pinned (session_nonce)

    # the session is the clean one: every step and every episode's tables equal the headless runner's
    assert_learner_equals_runner(log, config)
    events = [(e["teacher_id"], e["kind"], e["episode"]) for e in log["events"]]
    assert [e for e in events if e[1] == "LEAVE" and e[0] == "biased_right"] == \
        [("biased_right", "LEAVE", AUTH_EPISODES)]                  # its own, at the end: the forged one refused
    assert not any(e[0] == "intruder" for e in events)
    assert all("intruder" not in row["feedback_from"] for row in log["transitions"])   # the env never waited for it

    # refused and counted by the learner and the env, by verdict and id
    for node in ("learner_node", "env_node"):
        line = admitted_line(logs / f"{node}.log")
        assert "2 allow-listed teacher(s), HMAC-SHA256 tags checked" in line, line
        assert refused_count(line, "not allowed", "intruder") == 2, line
        assert refused_count(line, "missing tag", "biased_right") >= 1, line
        assert refused_count(line, "bad tag", "biased_right") >= 1, line
    learner = admitted_line(logs / "learner_node.log")
    # the learner reads biased_right's Feedback while it is present: each one sent then is refused
    assert refused_count(learner, "missing tag", "biased_right") >= 1 + 1      # feedback, and the unsigned LEAVE
    assert refused_count(learner, "replayed", "biased_right") >= 1            # its captured Feedback, sent again
    status = log["statuses"][-1]
    assert status["rejected_feedback"] > 0 and status["rejected_events"] >= 4    # 2 intruder ARRIVEs, 2 LEAVEs
    assert "HMAC-SHA256 tags and sequence numbers checked" in summary
    refused = int(re.search(r"refused teacher messages .*: (\d+)", summary).group(1))
    assert refused >= sent["forged LEAVE"] + sent["intruder ARRIVE"]

    # no key in any log, in the bag or in the summary
    keys = load_keystore(keystore)
    assert set(keys) == {"biased_right", "biased_left"}
    texts = [p.read_bytes() for p in logs.iterdir()] + [p.read_bytes() for p in bag.iterdir()] + [summary.encode()]
    for key in keys.values():
        assert not any(key.hex().encode() in text or bytes.fromhex(key.hex()) in text for text in texts)

    # the bag kept the tags: with the keystore the scorer tells authentic messages from the rogue's
    out = tmp_path / "score"
    done = subprocess.run([MTAPS, "score", bag, "--out", out, "--keys", keystore], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    report = json.loads((out / "score.json").read_text())["bags"][0]
    auth = report["authentication"]
    assert auth["checked"] and auth["other_nonces"] == ["0" * 32]         # the fake EnvInfo, told apart
    right = auth["teachers"]["biased_right"]
    assert right["feedback"]["authentic"] > 0 and right["feedback"].get("missing tag", 0) >= sent["unsigned feedback"]
    assert right["teacher_event"]["authentic"] == 2                # its ARRIVE and its LEAVE
    assert "authentic" not in auth["teachers"]["intruder"]["teacher_event"]
    assert "intruder" not in report["teachers"]
    assert report["teachers"]["biased_right"]["presence"] == [[0, AUTH_EPISODES]]
    # without the keys only signed and unsigned can be told apart, and the rogue's messages are scored
    done = subprocess.run([MTAPS, "score", bag, "--out", tmp_path / "unchecked"], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and "not checked (no --keys)" in done.stdout
    unchecked = json.loads((tmp_path / "unchecked" / "score.json").read_text())["bags"][0]
    assert "intruder" in unchecked["teachers"]


def test_with_authentication_off_the_allow_list_still_holds_and_the_summary_says_so(tmp_path, ros_env, processes):
    """The same rogue on a 'trusted network': its LEAVE under biased_right is taken (what the tags stop), the
    made-up id is still refused by the allow-list, and the summary says authentication was off."""
    config = write_config(tmp_path, ", authentication: false")
    rogue = processes.start_ready(PYTHON, ROGUE, "--teacher", "biased_right", "--intruder", "intruder",
                                  "--leave-at-episode", "6", name="rogue_teacher")
    logs = tmp_path / "logs"
    log, summary = run_session(config, ros_env, tmp_path / "log.json", "--logs", logs)
    assert rogue_sent(processes, rogue)["forged LEAVE"] == 2
    leaves = [e["episode"] for e in log["events"] if e["kind"] == "LEAVE" and e["teacher_id"] == "biased_right"]
    assert min(leaves) < AUTH_EPISODES                              # the forged LEAVE merged it early
    assert "authentication OFF (trusted network)" in summary
    assert "authentication OFF (trusted network)" in admitted_line(logs / "learner_node.log")
    for node in ("learner_node", "env_node"):
        assert refused_count(admitted_line(logs / f"{node}.log"), "not allowed", "intruder") >= 1
    assert not any(e["teacher_id"] == "intruder" for e in log["events"])
    assert all("intruder" not in row["feedback_from"] for row in log["transitions"])


def test_nodes_refuse_to_start_with_authentication_on_and_no_keystore(tmp_path, ros_env):
    for exe in ("env_node", "learner_node"):
        done = subprocess.run([VENV / "lib" / "mtaps_ros" / exe], env=ros_env, capture_output=True, text=True,
                              timeout=60)
        assert done.returncode == 2
        assert "authentication is on, and no keystore" in done.stderr and "Traceback" not in done.stderr
    loose = tmp_path / "keys"
    loose.mkdir(mode=0o755)
    done = subprocess.run([VENV / "lib" / "mtaps_ros" / "learner_node", "--ros-args", "-p", f"keystore:={loose}"],
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "accessible to others" in done.stderr, done.stderr
    done = subprocess.run([MTAPS, "session", write_config(tmp_path), "--keystore", loose], env=ros_env,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "keystore is accessible to others (mode 0755)" in done.stderr, done.stderr
    assert not any(loose.iterdir())                                  # no key written into it
    done = subprocess.run([VENV / "lib" / "mtaps_ros" / "oracle_teacher", "--ros-args", "-p",
                           f"key_file:={tmp_path / 'none.key'}"], env=ros_env, capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2 and "no such key file" in done.stderr and "Traceback" not in done.stderr


def test_a_person_with_their_key_is_admitted_by_an_authenticated_session(tmp_path, ros_env, processes, tmux):
    """`mtaps keys create`, then `mtaps teach --id alice --key FILE` against env and learner started by hand
    with the keystore: alice's ARRIVE and Feedback are signed and admitted, nothing is refused."""
    keystore = tmp_path / "keys"
    made = subprocess.run([MTAPS, "keys", "create", keystore, "alice"], capture_output=True, text=True, timeout=60)
    assert made.returncode == 0, made.stderr
    config = paced_config(tmp_path)
    with observing(ros_env) as log:
        authenticated = ("--ros-args", "--params-file", config, "-p", f"keystore:={keystore}")
        processes.node("env_node", *authenticated)
        wait_for(lambda: log.matched.get("/mtaps/transition", 0) >= 1, 30, message="the observer matched")
        learner = processes.node("learner_node", *authenticated, "-p", "wait_for_subscribers:=1")
        start_teacher(tmux, tmp_path, "alice", command=f"{MTAPS} teach --id alice --key {keystore / 'alice.key'}")
        joined(tmux, "alice", log)
        teach(tmux, "alice", log, "+-+")
        wait_for(lambda: any(t["teacher_id"] == "alice" and t["feedback_count"] > 0 for s in log.statuses
                             for t in s["teachers"]) or learner.poll() is not None, 60,
                 message="a status with alice's feedback counted")
        processes.stop(learner)
    text = learner.log_path.read_text()
    assert "teachers admitted: 1 allow-listed teacher(s), HMAC-SHA256 tags checked; 0 message(s) refused" in text
    assert re.search(r"feedback applied \(positive/negative/abstain\): alice [1-9]", text), text

"""The fault suite of issue 7 for the env and the learner: real nodes in real processes over real DDS, a
hostile participant (test/scripts/rogue.py) where a row needs one, and what must happen now. Each test is one row of
the README's reliability table."""
import json
import os
import signal
import subprocess
import time
from dataclasses import replace

import numpy as np
import pytest

from conftest import EXE_DIR, ROOT, VENV, wait_for
from helpers.ros_observer import observing
from test_session import CONFIG, EPISODES, RunnerLog, run_session, write_config

from mtaps_ros.core.config import Condition, load_config
from mtaps_ros.core.experiment import run_condition

ROGUE = ROOT / "test" / "scripts" / "rogue.py"
PYTHON = VENV / "bin" / "python"
# Nodes started by hand here are not about authentication (test_auth.py is): unsigned teachers, no keystore.
TRUSTED = ("-p", "authentication:=false")


def rogue_sent(processes, rogue):
    processes.stop(rogue)
    return json.loads(rogue.log_path.read_text().strip().splitlines()[-1])["messages"]


def on_the_map(row, grid):
    """The row is what the map gives for its state and action (done; truncation is the learner's check)."""
    s, a, ns = row["state"], row["action"], row["next_state"]
    return (max(s, ns) < grid.num_states and a < grid.num_actions and ns == grid.next_state[s, a]
            and row["done"] == bool(grid.terminal[ns]) and row["reward"] == grid.reward[s, a])


def genuine_steps(log, grid):
    """The env's Transitions (what the map gives), once per step: a rogue's and a re-request's repeats left out."""
    steps = {}
    for row in log["transitions"]:
        if on_the_map(row, grid):
            steps.setdefault((row["episode"], row["step"]), row)
    return [steps[key] for key in sorted(steps)]


def gated_config(tmp_path):
    """test_session's config, its learner also waiting for a `rogue.py --gate` (one more status subscriber): a
    rogue started before a loaded session is then heard before the session's steps have gone."""
    return write_config(tmp_path, learner=", wait_for_subscribers: 1")


def assert_learner_equals_runner(log, config_path):
    """The learner's tables at every episode end, and every step, equal the headless runner's for the config."""
    config = load_config(config_path)
    runner = RunnerLog()
    condition = Condition("session", config.learner, config.session_teachers)
    run_condition(replace(config, conditions={"session": condition}), "session", trial_ids=(config.shared.trial,),
                  observer=runner)
    steps = genuine_steps(log, config.load_grid())
    assert [(r["episode"], r["step"], r["state"], r["action"], r["reward"], r["next_state"], r["done"],
             r["truncated"], r["feedback_from"]) for r in steps] == runner.steps
    last_stamp = {}
    for row in steps:
        last_stamp[row["episode"]] = row["stamp"]
    ends = [next(s for s in log["statuses"] if s["stamp"] >= last_stamp[e]) for e in sorted(last_stamp)]
    keys = ("global_q", "global_f", "teachers", "merged_teacher_ids", "merged_weights")
    assert [{k: s[k] for k in keys} for s in ends] == [{k: s[k] for k in keys} for s in runner.statuses]


@pytest.mark.parametrize("rogue_args, refused", [
    (("transition", "--next-state", "1000000"), "rejected_transitions"),
    (("transition", "--done"), "rejected_transitions"),
    (("feedback", "--teacher", "biased_right"), "rejected_feedback"),       # episode 10**9 and past steps
], ids=["next_state_1000000", "done", "feedback_1e9_or_past"])
def test_a_bad_message_for_the_current_step_is_refused_and_changes_nothing(tmp_path, ros_env, processes,
                                                                           rogue_args, refused):
    rogue = processes.start_ready(PYTHON, ROGUE, *rogue_args, "--gate", name="rogue")
    log, _ = run_session(gated_config(tmp_path), ros_env, tmp_path / "log.json")
    assert rogue_sent(processes, rogue) > 0
    assert log["statuses"][-1][refused] > 0
    if refused == "rejected_transitions":       # the session's log believes none of them either
        grid = load_config(tmp_path / "session.yaml").load_grid()
        assert log["contradicted_transitions"] > 0
        assert all(on_the_map(row, grid) for row in log["transitions"])
    assert_learner_equals_runner(log, tmp_path / "session.yaml")


def test_fuzzed_transitions_and_feedback_at_the_live_learner_change_nothing(tmp_path, ros_env, processes):
    """Random values in every field of a Transition and a Feedback for each step the learner takes."""
    rogue = processes.start_ready(PYTHON, ROGUE, "fuzz", "--teacher", "biased_right", "--gate", name="rogue")
    logs = tmp_path / "logs"
    log, _ = run_session(gated_config(tmp_path), ros_env, tmp_path / "log.json", "--logs", logs)
    # the learner waited for the rogue: every step but perhaps the first fuzzed, each a Transition and a Feedback
    assert rogue_sent(processes, rogue) >= 2 * (len(genuine_steps(log, load_config(tmp_path / "session.yaml")
                                                                   .load_grid())) - 1)
    last = log["statuses"][-1]
    assert last["rejected_transitions"] > 0 and last["rejected_feedback"] > 0
    assert "Traceback" not in (logs / "learner_node.log").read_text()
    assert "\x1b" not in (logs / "learner_node.log").read_text() + (logs / "env_node.log").read_text()
    assert_learner_equals_runner(log, tmp_path / "session.yaml")


def config_file(tmp_path, text, name="faults.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


NO_TEACHERS = """
/**:
  ros__parameters: {map: env_a, seed: 1, trial: 0, gamma: 0.9, max_moves: 40}
env_node:
  ros__parameters: {mode: lockstep, feedback_timeout: 0.3, episodes: EPISODES}
learner_node:
  ros__parameters: {algorithm: dm_taps, theta: 0.1, reply_timeout: 0.3, env_timeout: 2.0LEARNER}
mtaps:
  ros__parameters: {episodes: EPISODES}
"""


def no_teachers(tmp_path, episodes, learner=""):
    return config_file(tmp_path, NO_TEACHERS.replace("EPISODES", str(episodes)).replace("LEARNER", learner))


def test_a_stray_action_for_the_current_step_hangs_nobody(tmp_path, ros_env, processes):
    config = no_teachers(tmp_path, 300)
    with observing(ros_env) as log:
        # the rogue first, acting from the 21st step on: started after the nodes on a loaded machine, it came
        # up after the session's end
        rogue = processes.start_ready(PYTHON, ROGUE, "action", "--limit", "100", "--skip", "20", name="rogue")
        env, _, learner = start_by_hand(processes, config, "-p", "wait_for_subscribers:=1")
        assert learner.wait(120) == 0 and env.wait(30) == 0       # the session ended: nobody waited forever
    assert rogue_sent(processes, rogue) == 100
    env_log, learner_log = env.log_path.read_text(), learner.log_path.read_text()
    # a stray that lost the race was refused by the env; one that won it was followed by the learner
    assert "refused a action message" in env_log or "following it" in learner_log
    assert "Traceback" not in env_log + learner_log
    assert max(t["episode"] for t in log.transitions) == 299


def start_by_hand(processes, config, *learner_args, teachers=()):
    """The nodes as the README's by-hand recipe starts them: one process per node, one params file."""
    ros_args = ("--ros-args", "--params-file", config)
    env = processes.node("env_node", *ros_args, *TRUSTED)
    started = {teacher: processes.node("oracle_teacher", *ros_args, "-r", f"__node:={teacher}") for teacher in teachers}
    learner = processes.node("learner_node", *ros_args, *TRUSTED, *learner_args)
    return env, started, learner


LONG = CONFIG.replace(f"episodes: {EPISODES}", "episodes: 100000").replace(
    "leave_episode: 3}", "leave_episode: -1}").replace("update_f: weighted", "update_f: weighted, reply_timeout: 0.3")


def test_a_teacher_stopped_and_continued_is_lost_then_admitted_again(tmp_path, ros_env, processes):
    config = config_file(tmp_path, LONG.replace("{tables}", "").replace("feedback_timeout: 5.0", "feedback_timeout: 0.5"))
    with observing(ros_env) as log:
        _, teachers, learner = start_by_hand(processes, config, "-p", "wait_for_teachers:=[biased_right]",
                                             "-p", "wait_for_subscribers:=1", teachers=["biased_right"])
        wait_for(lambda: len(log.transitions) > 500, 60, message="steps")
        os.kill(teachers["biased_right"].pid, signal.SIGSTOP)
        stopped = time.time()
        lost = wait_for(lambda: [e for e in log.events if e["kind"] == "LOST"], 20, message="LOST")
        time.sleep(max(0.0, 5.0 - (time.time() - stopped)))
        os.kill(teachers["biased_right"].pid, signal.SIGCONT)
        again = wait_for(lambda: [e for e in log.events if e["kind"] == "ARRIVE" and e["stamp"] > lost[0]["stamp"]],
                         20, message="ARRIVE again")
        assert again[0]["teacher_id"] == "biased_right" and "again" in again[0]["description"]
        status = wait_for(lambda: next((s for s in log.statuses if s["stamp"] >= again[0]["stamp"]), None), 10,
                          message="the learner's status after the re-admission")
        # a new arrival: a fresh F_n (its old one was merged into the global F when it was lost)
        assert [t["teacher_id"] for t in status["teachers"]] == ["biased_right"]
        assert not any(status["teachers"][0]["f"]) and "biased_right" in status["merged_teacher_ids"]
        oracle = teachers["biased_right"]

        def counted_again_or_deaf():
            """Its feedback counted again; or, in the few runs where Fast DDS's shared memory left the resumed
            process without its input (nodes/presence.py), it said so and left."""
            return (any(t["feedback_from"] == ["biased_right"] and t["stamp"] > again[0]["stamp"]
                        for t in log.transitions)
                    or "deaf" in oracle.log_path.read_text())
        wait_for(counted_again_or_deaf, 20, message="its feedback counted again, or its deafness said")
        if "deaf" in oracle.log_path.read_text():
            assert oracle.wait(10) == 1
            left = wait_for(lambda: [e for e in log.events if e["teacher_id"] == "biased_right"
                                     and e["kind"] in ("LEAVE", "LOST") and e["stamp"] > again[0]["stamp"]],
                            10, message="the deaf teacher's departure")
            count = len(log.transitions)
            # no longer waited for: the session steps at its own rate, not one step per feedback_timeout (0.5 s)
            wait_for(lambda: len([t for t in log.transitions[count:] if t["stamp"] > left[0]["stamp"]]) >= 50, 10,
                     message="steps without the deaf teacher")
    assert learner.poll() is None


def test_a_burst_of_1000_arrivals_loses_none_and_respects_the_cap(tmp_path, ros_env, processes):
    config = no_teachers(tmp_path, 100000, ", max_teachers: 100")
    with observing(ros_env) as log:
        start_by_hand(processes, config, "-p", "wait_for_subscribers:=1")
        wait_for(lambda: len(log.transitions) > 20, 60, message="steps")
        rogue = processes.start_ready(PYTHON, ROGUE, "arrive", "--count", "1000", name="rogue")
        assert rogue.wait(120) == 0

        def accounted():
            """ARRIVEs admitted (present at some status, or merged) and refused: 1000 when none was lost."""
            admitted = {t["teacher_id"] for s in log.statuses for t in s["teachers"]}
            return len(admitted | set(log.status["merged_teacher_ids"])), log.status["rejected_events"]
        wait_for(lambda: sum(accounted()) >= 1000, 120, message="every ARRIVE admitted or refused")
        admitted, refused = accounted()
        assert admitted + refused == 1000 and refused > 0
        assert max(len(s["teachers"]) for s in log.statuses) <= 100        # the cap
        # the admitted ones never had a heartbeat: lost and merged, and the session steps on
        wait_for(lambda: not log.status["teachers"], 60, message="the burst's teachers lost")
        count = len(log.transitions)
        wait_for(lambda: len(log.transitions) > count + 100, 30, message="steps after the burst")


def test_kill_9_env_is_noticed_and_the_learner_saves_and_exits(tmp_path, ros_env, processes):
    tables = tmp_path / "tables.npz"
    config = config_file(tmp_path, LONG.replace("{tables}", f", tables_file: {tables}, env_timeout: 2.0"))
    env, _, learner = start_by_hand(processes, config, "-p", "wait_for_teachers:=[biased_right]",
                                    teachers=["biased_right"])
    wait_for(lambda: tables.exists(), 60, message="a periodic save")
    time.sleep(1.0)
    os.kill(env.pid, signal.SIGKILL)
    killed = time.monotonic()
    assert learner.wait(20) == 1
    assert time.monotonic() - killed < 10
    output = learner.log_path.read_text()
    assert "env_node lost" in output and "Traceback" not in output
    saved = np.load(tables)
    assert saved["global_f"].any() and not saved["teacher_ids"].size     # biased_right merged before the save


def test_kill_9_learner_and_restart_resumes_at_the_current_episode(tmp_path, ros_env, processes):
    tables = tmp_path / "tables.npz"
    config = config_file(tmp_path, LONG.replace("episodes: 100000", "episodes: 400").replace(
        "{tables}", f", tables_file: {tables}, save_period: 0.2"))
    with observing(ros_env) as log:
        env, teachers, learner = start_by_hand(processes, config, "-p", "wait_for_teachers:=[biased_right]",
                                               "-p", "wait_for_subscribers:=1", teachers=["biased_right"])
        wait_for(lambda: log.status and log.status["episode"] >= 20, 60, message="episode 20")
        os.kill(learner.pid, signal.SIGKILL)
        learner.wait(5)
        time.sleep(0.5)
        saved = {key: value for key, value in np.load(tables).items()}
        before = len(log.statuses)
        restarted = processes.node("learner_node", "--ros-args", "--params-file", config, *TRUSTED,
                                   "-p", "wait_for_teachers:=[biased_right]", "-p", "wait_for_subscribers:=1")
        first = wait_for(lambda: log.statuses[before:] and log.statuses[before], 60, message="the restarted status")
        assert restarted.wait(120) == 0, restarted.log_path.read_text()
        assert env.wait(30) == 0 and teachers["biased_right"].wait(30) == 0
    assert "resuming the running session at episode" in restarted.log_path.read_text()
    assert first["episode"] >= 20                          # the env's episode, not 0
    assert first["global_q"] == saved["global_q"][0].ravel().tolist()
    assert first["teachers"][0]["f"] == saved["teacher_f"][0][0].ravel().tolist()   # its F_n, not a fresh one
    assert max(t["episode"] for t in log.transitions) == 399


def learner_alone(processes, config, timeout=60):
    """learner_node with an env to learn the map from; its exit code and output."""
    processes.node("env_node", "--ros-args", "--params-file", config, *TRUSTED)
    learner = processes.node("learner_node", "--ros-args", "--params-file", config, *TRUSTED)
    code = learner.wait(timeout)
    return code, learner.log_path.read_text()


def valid_tables(path, shape=(1, 15, 4)):
    np.savez(path, global_q=np.ones(shape), global_f=np.ones(shape))


@pytest.mark.parametrize("damage", ["corrupt", "truncated", "wrong shape"])
def test_a_tables_file_that_does_not_load_is_refused_and_never_overwritten(tmp_path, processes, damage):
    tables = tmp_path / "tables.npz"
    if damage == "corrupt":
        tables.write_bytes(os.urandom(2000))
    elif damage == "truncated":
        valid_tables(tables)
        tables.write_bytes(tables.read_bytes()[:300])
    else:
        valid_tables(tables, (1, 3, 3))
    before = tables.read_bytes()
    code, output = learner_alone(processes, no_teachers(tmp_path, 5, f", tables_file: {tables}"))
    assert code == 2
    assert "Traceback" not in output and "tables_file" in output and "left as it is" in output
    assert tables.read_bytes() == before


@pytest.fixture
def read_only_folder(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    valid_tables(folder / "tables.npz")
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(folder)], capture_output=True)
    if done.returncode != 0:
        pytest.skip("cannot mount a read-only file system here")
    yield folder
    subprocess.run(["umount", str(folder)], check=True)


def test_a_tables_file_that_is_a_directory_or_read_only_is_one_line(tmp_path, ros_env, read_only_folder):
    directory = tmp_path / "dir.npz"
    directory.mkdir()
    for path, reason in ((directory, "is a directory"), (read_only_folder / "tables.npz", "read-only")):
        done = subprocess.run([EXE_DIR / "learner_node", "--ros-args", "-p", f"tables_file:={path}"], env=ros_env,
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 2, done.stderr
        assert reason in done.stderr and "Traceback" not in done.stderr + done.stdout
        assert len(done.stderr.strip().splitlines()) == 1


def test_saves_are_atomic_and_periodic(tmp_path, processes):
    """A learner killed at any moment leaves a whole tables file, saved while it learned (not only at merges)."""
    tables = tmp_path / "tables.npz"
    config = no_teachers(tmp_path, 100000, f", tables_file: {tables}, save_period: 0.05")
    processes.node("env_node", "--ros-args", "--params-file", config, *TRUSTED)
    for _ in range(5):
        learner = processes.node("learner_node", "--ros-args", "--params-file", config, *TRUSTED)
        wait_for(lambda: tables.exists(), 60, message="a periodic save")
        first = tables.stat().st_mtime_ns
        wait_for(lambda: tables.stat().st_mtime_ns != first, 10, message="another periodic save")
        time.sleep(np.random.uniform(0, 0.2))
        os.kill(learner.pid, signal.SIGKILL)
        learner.wait(5)
        with np.load(tables) as data:                   # whole, whatever moment the kill came
            assert data["global_q"].shape == (1, 15, 4)
        # a kill during a save leaves its temporary file, which the next start removes: they never pile up
        assert len(list(tmp_path.glob("*.partial"))) <= 1


@pytest.mark.parametrize("way_out", ["SIGINT", "SIGTERM", "end of session"])
def test_every_way_out_merges_the_present_teachers_before_the_final_save(tmp_path, ros_env, processes, way_out):
    tables = tmp_path / "tables.npz"
    episodes = 6 if way_out == "end of session" else 100000
    config = config_file(tmp_path, LONG.replace("episodes: 100000", f"episodes: {episodes}").replace(
        "update_f: weighted", "update_f: identity").replace("{tables}", f", tables_file: {tables}, save_period: 0"))
    with observing(ros_env) as log:
        _, _, learner = start_by_hand(processes, config, "-p", "wait_for_teachers:=[biased_right]",
                                      "-p", "wait_for_subscribers:=1", teachers=["biased_right"])
        if way_out != "end of session":
            wait_for(lambda: log.status and log.status["episode"] >= 3, 60, message="episode 3")
            assert not tables.exists()          # save_period 0 and no merge yet: nothing saved so far
            os.kill(learner.pid, getattr(signal, way_out))
        assert learner.wait(60) == 0
    saved = np.load(tables)
    # update_f identity: the merge makes F_g the teacher's F_n, which its feedback filled
    assert saved["global_f"].any(), "the present teacher's F_n was not merged before the final save"
    assert not saved["teacher_ids"].size and "biased_right" in log.status["merged_teacher_ids"]


def test_a_late_subscriber_learns_the_current_step_and_everybody_the_end(tmp_path, ros_env, processes):
    config = no_teachers(tmp_path, 300)
    with observing(ros_env) as log:
        env, _, learner = start_by_hand(processes, config, "-p", "wait_for_subscribers:=1")
        # the watcher's process is up first and subscribes late: a process started late under load could
        # come up after the session's end, but a subscription made late is what this is about
        watcher = processes.start(PYTHON, "-c", WATCH_STATE, name="watch", stdin=subprocess.PIPE)
        wait_for(lambda: "up" in watcher.log_path.read_text().split(), 60, message="the watcher's process")
        wait_for(lambda: len(log.transitions) > 100, 60, message="steps")
        watcher.stdin.write(b"subscribe\n")
        watcher.stdin.flush()
        assert watcher.wait(120) == 0
        assert learner.wait(60) == 0 and env.wait(30) == 0           # FINISHED: both end on their own
    first, last = (json.loads(line) for line in watcher.log_path.read_text().strip().splitlines()[-2:])
    assert first["phase"] == 0 and first["episode"] > 0              # RUNNING, mid-session
    assert last["phase"] == 2 and last["episode"] == 299             # FINISHED after the last episode


WATCH_STATE = """
import json, rclpy
from mtaps_ros.nodes import dds_profile, qos
from mtaps_interfaces.msg import EnvState
import sys
dds_profile.apply()
rclpy.init()
node = rclpy.create_node("watch")
print("up", flush=True)
sys.stdin.readline()                # the test says when: mid-session
seen = []
qos.subscription(node, EnvState, "env_state", seen.append)
while not seen or seen[-1].phase != EnvState.FINISHED:
    rclpy.spin_once(node, timeout_sec=0.1)
for state in (seen[0], seen[-1]):
    print(json.dumps({"phase": state.phase, "episode": state.episode, "step": state.step}))
"""


FLOODED = LONG.replace("episodes: 100000", "episodes: 600").replace(
    "join_episode: 3,", "join_episode: 0,").replace("update_f: weighted", "update_f: weighted, "
    "wait_for_teachers: [biased_right, biased_left]")


def test_a_feedback_flood_from_rogue_ids_loses_no_real_feedback_and_loses_no_teacher(tmp_path, processes):
    """The step rate under the flood is a benchmark (bench/flood.py); here: nothing real is lost."""
    config = config_file(tmp_path, FLOODED.replace("{tables}", ""))
    env, teachers, learner = start_by_hand(processes, config, teachers=["biased_right", "biased_left"])
    rogue = processes.start_ready(PYTHON, ROGUE, "flood", "--ids", "10", "--rate", "100", "--full", "1",
                                  "--seconds", "8", name="rogue")
    assert learner.wait(180) == 0 and env.wait(30) == 0
    assert all(teacher.wait(30) == 0 for teacher in teachers.values())
    assert rogue.wait(30) == 0 and json.loads(rogue.log_path.read_text().splitlines()[-1])["messages"] > 1000
    output = learner.log_path.read_text()
    assert " lost (" not in output
    loaded = load_config(config)
    counts = {}

    class Counts(RunnerLog):
        def feedback(self, trial, teacher_id, episode, step, state, action, value):
            counts.setdefault(teacher_id, [0, 0, 0])[{1: 0, -1: 1, 0: 2}[int(value)]] += 1
    run_condition(replace(loaded, conditions={"s": Condition("s", loaded.learner, loaded.session_teachers)}), "s",
                  trial_ids=(loaded.shared.trial,), observer=Counts())
    want = ", ".join(f"{t} {'/'.join(map(str, c))}" for t, c in sorted(counts.items()))
    assert f"feedback applied (positive/negative/abstain): {want}" in output


def test_the_readme_by_hand_recipe_equals_mtaps_session(tmp_path, ros_env, processes):
    """One process per node, exactly as the README shows, with the demo config alone: the same rewards and
    feedback as `mtaps session`, and every node exits 0 on its own at the end (issue 11)."""
    demo = ROOT / "config" / "sessions" / "demo.yaml"
    readme = (ROOT / "README.md").read_text()
    recipe = [line.strip() for line in readme.splitlines() if line.strip().startswith(".venv/lib/mtaps_ros/")]
    assert len(recipe) == 4, recipe
    by_hand = [processes.start(*line.split(), cwd=ROOT, name=line.split()[0].rsplit("/", 1)[1]) for line in recipe]
    assert [proc.wait(120) for proc in by_hand] == [0, 0, 0, 0], [p.log_path.read_text()[-2000:] for p in by_hand]
    learner = next(p for p in by_hand if "learner_node" in p.args[0]).log_path.read_text()
    session, _ = run_session(demo, ros_env, tmp_path / "session.json")
    assert f"reward per episode: {' '.join(f'{r:.1f}' for r in session['rewards'])}" in learner
    counts = ", ".join(f"{t} {c['positive']}/{c['negative']}/{c['abstain']}"
                       for t, c in sorted(session["feedback_counts"].items()))
    assert f"feedback applied (positive/negative/abstain): {counts}" in learner
    assert "session over after 20 episodes" in learner

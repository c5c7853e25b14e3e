"""The human teacher in a real terminal (tmux): the screen explains itself, keys reach the learner credited to
the move judged (scripted participants with reaction delays), undo cancels exactly, the session's end, q,
Ctrl-C, SIGTERM and a closed window (SIGHUP) all send LEAVE and restore the terminal, duplicate and empty
ids are refused, two people teach at once, and every key is in the bag's study log."""
import os
import re
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import EXE_DIR, ROOT, wait_for
from helpers.ros_observer import observing
from helpers.tmux_participant import Tmux, participant, shown_move, wait_screen

CONFIG = """
/**:
  ros__parameters: {{map: env_a, seed: 0, trial: 0, gamma: 0.9, max_moves: 40}}
env_node:
  ros__parameters: {{mode: paced, rate: {rate}, episodes: {episodes}, start: {start}, step_when: {step_when},
                     feedback_timeout: {timeout}}}
learner_node:
  ros__parameters: {{algorithm: dm_taps, tau: 0.1, theta: 0.1, f_init: fresh, update_f: identity}}
"""
KEYS_TOPIC = "/mtaps/teachers/{}/keys"
EXIT = re.compile(r"EXIT=(\d+)")


def write_config(tmp_path, rate=4.0, episodes=100000, start="now", step_when="tick", timeout=2.0):
    config = tmp_path / f"paced_{rate}_{episodes}_{start}_{step_when}.yaml"
    config.write_text(CONFIG.format(rate=rate, episodes=episodes, start=start, step_when=step_when, timeout=timeout))
    return config


def start_session(processes, config, log, observers=1):
    """env_node, then learner_node once the test's observer is matched with the env's Transition publisher: a
    Transition is volatile, so an observer not matched yet when the first step goes out would miss it (the
    learner's own start gate only knows that its status reaches the observer)."""
    processes.node("env_node", "--ros-args", "--params-file", config, "-p", "authentication:=false")
    wait_for(lambda: log.matched.get("/mtaps/transition", 0) >= 1, 30,
             message="the observer matched with the env's Transition publisher")
    return processes.node("learner_node", "--ros-args", "--params-file", config, "-p", "authentication:=false",
                          "-p", f"wait_for_subscribers:={observers}")


def feedback_table(rows, shape):
    table = np.zeros(shape)
    for row in rows:
        table[row["state"], row["action"]] += row["value"]
    return table


def run_in_blank_pane(tmux, command, target):
    """Type `command` into the pane once tmux blanked it: what an earlier command left on the screen (its
    EXIT=, its last screen) would otherwise answer the waits for this one until the shell gets to run it."""
    tmux.run("send-keys", "-R", "-t", target)
    tmux.run("clear-history", "-t", target)
    tmux.type(command, "Enter", target=target)


def start_teacher(tmux, tmp_path, teacher_id, target="0", command=None):
    """Start the teacher in the pane between two snapshots of the terminal settings, and its exit code after."""
    before, after = tmp_path / f"{teacher_id}{target}.before", tmp_path / f"{teacher_id}{target}.after"
    command = command or f"{EXE_DIR / 'human_teacher'} --ros-args -p teacher_id:={teacher_id}"
    run_in_blank_pane(tmux, f"stty -g > {before}; {command}; echo EXIT=$?; stty -g > {after}", target)
    wait_screen(tmux, lambda s: "teaching the robot as" in s or EXIT.search(s), 30, f"{teacher_id}'s screen", target)
    return before, after


def joined(tmux, teacher_id, log, target="0"):
    """Wait until the teacher shows a move and has joined (its keys reach the learner from now on), and the
    test's observer has its ARRIVE (so it also gets its feedback); returns the ARRIVE."""
    wait_screen(tmux, lambda s: shown_move(s) and "teaching now: you" in s, 30, f"{teacher_id} joined", target)
    return wait_for(lambda: next((e for e in log.events if e["teacher_id"] == teacher_id and e["kind"] == "ARRIVE"),
                                 None), 10, message=f"{teacher_id}'s ARRIVE")


def teach(tmux, teacher_id, log, keys, target="0"):
    """Type `keys` one at a time, each once the previous one's Feedback came; returns the screen after."""
    for key in keys:
        sent = sum(1 for f in log.feedback if f["teacher_id"] == teacher_id)
        tmux.type_literally(key, target)
        wait_for(lambda: sum(1 for f in log.feedback if f["teacher_id"] == teacher_id) > sent, 10,
                 message=f"the feedback of key {key!r}; the screen:\n{tmux.screen(target)}")
    return tmux.screen(target)


def exited(before, after):
    """(settings before, settings after, exit code) once the teacher in the pane exited."""
    wait_for(lambda: after.exists() and after.read_text(), 15, message="the teacher to exit")
    return before.read_text(), after.read_text()


def exit_code(tmux, target="0"):
    return int(wait_screen(tmux, EXIT.search, 15, "the exit code", target)[1])


def teacher_pid(tmux, target="0"):
    """The human teacher running in the pane: the pane shell's child process."""
    shell = tmux.pane_pid(target)
    children = Path(f"/proc/{shell}/task/{shell}/children").read_text().split()
    assert len(children) == 1, children
    return int(children[0])


def events_of(log, teacher_id, kind):
    return [e for e in log.events if e["teacher_id"] == teacher_id and e["kind"] == kind]


@pytest.fixture
def tmux(tmp_path, ros_env):
    session = Tmux(tmp_path / "tmux.sock", ros_env, height=32)
    yield session
    session.close()


def test_keys_reach_the_learner_and_terminal_is_restored(tmp_path, ros_env, processes, tmux):
    config = write_config(tmp_path)
    with observing(ros_env) as log:
        # The teacher first: it waits for the env's state and for the learner to hear it before it joins.
        settings = start_teacher(tmux, tmp_path, "alice")
        assert "Task:" in tmux.screen() and "Legend: S start   G goal" in tmux.screen()
        start_session(processes, config, log)
        joined(tmux, "alice", log)
        screen = teach(tmux, "alice", log, ["+", "-", "="])
        tmux.type("q")
        before, after = exited(*settings)
        assert exit_code(tmux) == 0
        assert "@" in screen and ("G . H . G" in screen or "H H H" in screen)
        assert "+ or = good move   - bad move   u undo your last key   r ready   q leave" in screen
        assert "your feedback: 2 positive, 1 negative, 0 undone" in screen
        assert "sent for episode" in screen and "next move in" in screen
        assert after == before, "q left the terminal in cbreak mode"

        alice = [f for f in log.feedback if f["teacher_id"] == "alice"]
        assert [f["value"] for f in alice] == [1, -1, 1]
        steps = {(t["episode"], t["step"], t["state"], t["action"]) for t in log.transitions}
        credited = [(f["episode"], f["step"], f["state"], f["action"]) for f in alice]
        assert all(step in steps for step in credited), (credited, sorted(steps)[-20:])
        wait_for(lambda: events_of(log, "alice", "LEAVE"), 10, message="alice's LEAVE")
        assert len(events_of(log, "alice", "LEAVE")) == 1
        # update_f identity: after alice's LEAVE the global F is her F, exactly the keys she typed.
        merged = wait_for(lambda: next((s for s in log.statuses if "alice" in s["merged_teacher_ids"]), None),
                          10, message="the merge of alice's tables")
        shape = (merged["num_states"], merged["num_actions"])
        np.testing.assert_array_equal(np.reshape(merged["global_f"], shape), feedback_table(alice, shape))

        settings = start_teacher(tmux, tmp_path, "bob")
        joined(tmux, "bob", log)
        teach(tmux, "bob", log, ["-"])
        tmux.type("C-c")
        before, after = exited(*settings)
        assert after == before, "Ctrl-C left the terminal in cbreak mode"
        wait_for(lambda: events_of(log, "bob", "LEAVE"), 10, message="bob's LEAVE after Ctrl-C")

        settings = start_teacher(tmux, tmp_path, "carol")
        joined(tmux, "carol", log)
        os.kill(teacher_pid(tmux), signal.SIGTERM)
        before, after = exited(*settings)
        assert after == before, "SIGTERM left the terminal in cbreak mode"
        wait_for(lambda: events_of(log, "carol", "LEAVE"), 10, message="carol's LEAVE after SIGTERM")


def test_a_first_press_right_after_the_first_screen_reaches_the_learner(tmp_path, ros_env, processes, tmux):
    """The teacher joins only once the learner hears it: a key pressed as soon as it shows a move is not lost.
    What the learner got is read from its merged F: the test's own observer is no party to the teacher's
    wait, and may match alice's Feedback publisher after that press."""
    config = write_config(tmp_path)
    with observing(ros_env) as log:
        start_session(processes, config, log)
        start_teacher(tmux, tmp_path, "alice")
        wait_screen(tmux, lambda s: shown_move(s) and "teaching now: you" in s, 30, "alice joined")
        tmux.type_literally("+")
        wait_screen(tmux, lambda s: "your feedback: 1 positive" in s, 10, "the first press sent")
        tmux.type("q")
        merged = wait_for(lambda: next((s for s in log.statuses if "alice" in s["merged_teacher_ids"]), None),
                          10, message="the merge of alice's tables")
        assert np.count_nonzero(merged["global_f"]) == 1


def test_scripted_participant_presses_are_credited_to_the_move_judged(tmp_path, ros_env, processes, tmux):
    """At 1 move/s, presses 0.6-1.15 s after a move appeared (so half of them come after the next move is on
    screen) name the judged move; the move on screen at the press was the one credited 0 or 1 moves later.
    Measured here: 4 of 4 (bench/human_credit.py gives the figures at 2 and 0.5 Hz); the old rule, the move on
    screen, gets the two presses after 1 s wrong."""
    config = write_config(tmp_path, rate=1.0)
    bag = tmp_path / "bag"
    processes.node("recorder", "--ros-args", "-p", f"output:={bag}")
    with observing(ros_env) as log:
        start_session(processes, config, log, observers=2)
        start_teacher(tmux, tmp_path, "alice")
        joined(tmux, "alice", log)
        judged = participant(tmux, delays=[0.6, 1.1, 0.8, 1.15], presses=4)
        wait_for(lambda: len([f for f in log.feedback if f["teacher_id"] == "alice"]) == 4, 10,
                 message="the four presses")
        tmux.type("q")
        wait_for(lambda: events_of(log, "alice", "LEAVE"), 10, message="alice's LEAVE")
    feedback = [f for f in log.feedback if f["teacher_id"] == "alice"]
    credited = [(f["episode"], f["step"]) for f in feedback]
    hits = sum(move == got for (move, _, _), got in zip(judged, credited))
    assert hits >= 3, list(zip(judged, credited))
    processes.stop(processes.children[0])
    from mtaps_ros.bag.session import load_session
    late = [m.moves_late for m in load_session(bag).feedback if m.teacher_id == "alice"]
    assert len(late) == 4 and all(n in (0, 1) for n in late) and any(n == 1 for n in late), late


def test_undo_cancels_exactly_and_the_study_log_records_every_key(tmp_path, ros_env, processes, tmux):
    config = write_config(tmp_path)
    bag = tmp_path / "bag"
    recorder = processes.node("recorder", "--ros-args", "-p", f"output:={bag}")
    with observing(ros_env) as log:
        learner = start_session(processes, config, log, observers=2)
        start_teacher(tmux, tmp_path, "alice")
        joined(tmux, "alice", log)
        teach(tmux, "alice", log, ["+", "u", "-"])
        tmux.type_literally("x")        # not a key: ignored, and logged as such
        tmux.type_literally("u")
        wait_for(lambda: len([f for f in log.feedback if f["teacher_id"] == "alice"]) == 4, 10,
                 message="the second undo")
        screen = tmux.screen()
        tmux.type_literally("u")        # nothing left to undo
        wait_screen(tmux, lambda s: "nothing to undo" in s, 10, "nothing to undo")
        tmux.type("q")
        merged = wait_for(lambda: next((s for s in log.statuses if "alice" in s["merged_teacher_ids"]), None),
                          10, message="the merge of alice's tables")
    assert "your feedback: 0 positive, 0 negative, 2 undone" in screen
    assert np.count_nonzero(merged["global_f"]) == 0, "an undo must cancel its press exactly in F"
    # an undo is not one more feedback of the opposite sign: the learner, the session summary and the score
    # count the two presses as undone, and none as standing
    processes.stop(learner)
    assert "alice 0/0/0 (2 undone, not counted)" in learner.log_path.read_text()
    from mtaps_ros.cli.session import SessionLog
    counted = SessionLog(episodes=10 ** 6, feedback=[f for f in log.feedback if f["teacher_id"] == "alice"])
    assert counted.feedback_counts() == {"alice": {"positive": 0, "negative": 0, "abstain": 0, "undone": 2}}
    processes.stop(recorder)
    from mtaps_ros.bag.reader import BagReader
    from mtaps_ros.bag.session import load_session
    sent = [m for m in load_session(bag).feedback if m.teacher_id == "alice"]
    assert [(m.value, m.retraction) for m in sent] == [(1, False), (-1, True), (-1, False), (1, True)]
    assert (sent[1].episode, sent[1].step, sent[1].state) == (sent[0].episode, sent[0].step, sent[0].state)
    keys = [m.message for m in BagReader(bag).messages(topics=[KEYS_TOPIC.format("alice")])]
    from mtaps_interfaces.msg import KeyPress
    assert [(k.key, k.outcome) for k in keys] == [
        ("+", KeyPress.FEEDBACK), ("u", KeyPress.UNDO), ("-", KeyPress.FEEDBACK), ("x", KeyPress.IGNORED),
        ("u", KeyPress.UNDO), ("u", KeyPress.IGNORED), ("q", KeyPress.LEAVE)]
    assert keys[5].reason == "nothing to undo" and all(k.shown for k in keys)
    assert all((k.episode, k.step, k.value) == (m.episode, m.step, m.value)
               for k, m in zip([k for k in keys if k.outcome != KeyPress.IGNORED], sent))
    from mtaps_ros.bag.score import score_session
    scored = score_session(load_session(bag))["teachers"]["alice"]
    assert (scored["feedback_count"], scored["positive"], scored["negative"], scored["undone"]) == (0, 0, 0, 2)


def pace(processes, command):
    """`mtaps pace COMMAND`: its exit code and output once the env showed it."""
    done = processes.start(ROOT / ".venv" / "bin" / "mtaps", "pace", command, name=f"pace_{command}")
    code = done.wait(30)
    return code, done.log_path.read_text()


def test_a_ready_start_then_pause_and_resume(tmp_path, ros_env, processes, tmux):
    """start: ready keeps the env PAUSED at the first step until the one person teaching presses r; then
    `mtaps pace pause` stops the moves (the person's keys still count) and `mtaps pace resume` goes on."""
    config = write_config(tmp_path, start="ready")
    with observing(ros_env) as log:
        watch = processes.start(ROOT / ".venv" / "bin" / "mtaps", "watch", "--period", "1", name="watch")
        start_session(processes, config, log)
        start_teacher(tmux, tmp_path, "alice")
        wait_screen(tmux, lambda s: "teaching now: you" in s and "Press r when you are ready" in s, 30,
                    "alice joined a session waiting to start")
        waiting_screen = tmux.screen()
        events_of(log, "alice", "ARRIVE") or wait_for(lambda: events_of(log, "alice", "ARRIVE"), 10,
                                                       message="alice's ARRIVE")
        assert not log.transitions, "the env stepped before anybody was ready"
        tmux.type_literally("+")                    # no move on screen yet: nothing is sent
        wait_screen(tmux, lambda s: "ignored, no move on screen yet" in s, 10, "the early + ignored")
        assert not log.transitions
        tmux.type_literally("r")
        wait_for(lambda: log.transitions, 15, message="the first move after alice said ready")
        wait_screen(tmux, lambda s: shown_move(s) and "next move in" in s, 15, "moves and a countdown")
        ready_screen = tmux.screen()

        code, out = pace(processes, "pause")
        assert code == 0 and "the session is paused at episode" in out, out
        wait_screen(tmux, lambda s: "PAUSED by the experimenter" in s, 10, "PAUSED on alice's screen")
        paused_screen = tmux.screen()
        teach(tmux, "alice", log, ["+"])            # a press while paused still counts, for the move shown
        moves = len(log.transitions)
        teach(tmux, "alice", log, ["-"])
        assert len(log.transitions) == moves, "the env stepped while paused"

        code, out = pace(processes, "resume")
        assert code == 0 and "the session is running at episode" in out, out
        wait_for(lambda: len(log.transitions) > moves, 15, message="a move after the resume")
        wait_screen(tmux, lambda s: "next move in" in s and "PAUSED" not in s, 10, "the countdown back")
        tmux.type("q")
        wait_for(lambda: events_of(log, "alice", "LEAVE"), 10, message="alice's LEAVE")
        # the experimenter's view told the waiting, the start, the pause and the resume as they happened
        wait_for(lambda: "alice left" in watch.log_path.read_text(), 10, message="mtaps watch to see alice leave")
        processes.stop(watch)
    seen = watch.log_path.read_text()
    told = [line.split("] ", 1)[1] for line in seen.splitlines() if "the session is" in line]
    assert [t.split(" at ")[0] for t in told] == ["the session is paused: `mtaps pace start` (or every person "
                                                  "pressing r) starts it, `mtaps pace resume` resumes it",
                                                  "the session is running", "the session is paused",
                                                  "the session is running"], seen
    assert "alice (human) joined at episode 0" in seen and "alice (human) +1 -1 undone 0" in seen
    print("\n".join(["mtaps watch:", seen,"screen waiting to start:", waiting_screen, "screen when started:", ready_screen,
                     "screen when paused:", paused_screen]))


def test_step_when_judged_waits_for_the_persons_judgement_or_the_timeout(tmp_path, ros_env, processes, tmux):
    """step_when: judged at 4 moves/s with a 3 s timeout: a move stays until the person judged it, so presses
    1.2 s after each move each land on the move judged, and the next move comes only after the press (never
    at the 0.25 s tick); with no press, the move stays the whole timeout."""
    timeout = 3.0
    config = write_config(tmp_path, step_when="judged", timeout=timeout)
    with observing(ros_env) as log:
        start_session(processes, config, log)
        start_teacher(tmux, tmp_path, "alice")
        joined(tmux, "alice", log)
        judged = participant(tmux, delays=[1.2], presses=4)
        wait_for(lambda: len([f for f in log.feedback if f["teacher_id"] == "alice"]) == 4, 10,
                 message="the four presses")
        alice = [f for f in log.feedback if f["teacher_id"] == "alice"]
        assert [(f["episode"], f["step"]) for f in alice] == [move for move, _, _ in judged]
        # after each judged move the next one came only once the press was in (1.2 s), never at the 0.25 s tick
        stamps = {(t["episode"], t["step"]): t["stamp"] for t in log.transitions}
        order = sorted(stamps)
        for move, _, _ in judged[:-1]:
            following = order[order.index(move) + 1]
            assert stamps[following] - stamps[move] >= 1.1, (move, following, stamps[following] - stamps[move])
        # no press: the move on screen stays the whole timeout (then the env moves on without a judgement)
        last = max(stamps)
        wait_for(lambda: len(log.transitions) >= len(stamps) + 2, 3 * timeout + 10, message="two unjudged moves")
        stamps = {(t["episode"], t["step"]): t["stamp"] for t in log.transitions}
        order = sorted(stamps)
        after = order[order.index(last) + 1:order.index(last) + 3]
        assert stamps[after[1]] - stamps[after[0]] >= timeout - 0.3, stamps
        tmux.type("q")
        wait_for(lambda: events_of(log, "alice", "LEAVE"), 10, message="alice's LEAVE")


def test_session_end_reaches_the_person_who_leaves_and_is_merged(tmp_path, ros_env, processes, tmux):
    config = write_config(tmp_path, rate=8.0, episodes=3)
    with observing(ros_env) as log:
        settings = start_teacher(tmux, tmp_path, "alice")
        start_session(processes, config, log)
        joined(tmux, "alice", log)
        teach(tmux, "alice", log, ["+"])
        before, after = exited(*settings)
        screen = tmux.screen()
        assert exit_code(tmux) == 0 and after == before
        assert "THE SESSION IS OVER" in screen and "the session is over: 1 positive, 0 negative" in screen
        leave = wait_for(lambda: events_of(log, "alice", "LEAVE"), 10, message="alice's LEAVE")
        assert leave[0]["episode"] == 3     # present to the end: the first episode that never starts
        wait_for(lambda: any("alice" in s["merged_teacher_ids"] for s in log.statuses), 10,
                 message="the merge of alice's tables")


def test_closing_the_window_sends_leave_not_lost(tmp_path, ros_env, processes, tmux):
    config = write_config(tmp_path)
    with observing(ros_env) as log:
        start_session(processes, config, log)
        window = tmux.new_window()
        start_teacher(tmux, tmp_path, "alice", target=window)
        joined(tmux, "alice", log, target=window)
        pid = teacher_pid(tmux, window)
        tmux.run("kill-window", "-t", window)       # the terminal goes away: SIGHUP
        wait_for(lambda: events_of(log, "alice", "LEAVE"), 10, message="alice's LEAVE after SIGHUP")
        wait_for(lambda: not Path(f"/proc/{pid}").exists(), 10, message="the teacher to exit")
        wait_for(lambda: any("alice" in s["merged_teacher_ids"] for s in log.statuses), 10,
                 message="the merge of alice's tables")
        assert not events_of(log, "alice", "LOST")


def env_episodes_at(log, stamp):
    """The episodes the env may have been in at `stamp`, from the Transitions on either side of it: the last one
    before (or the next episode, when that one ended it) and the first one after, which this waits for. A
    teacher reads the episode from EnvState, which can lag the last Transition by a step."""
    wait_for(lambda: any(t["stamp"] > stamp for t in log.transitions), 10, message="a Transition after the stamp")
    before = [t for t in log.transitions if t["stamp"] <= stamp]
    after = next(t for t in log.transitions if t["stamp"] > stamp)
    episodes = {after["episode"]}
    if before:
        episodes |= {before[-1]["episode"], before[-1]["episode"] + int(before[-1]["done"] or before[-1]["truncated"])}
    return episodes


def test_two_people_at_once_see_each_other_and_a_late_one_joins_at_the_current_episode(
        tmp_path, ros_env, processes, tmux):
    config = write_config(tmp_path, rate=8.0)
    with observing(ros_env) as log:
        start_session(processes, config, log)
        start_teacher(tmux, tmp_path, "alice")
        joined(tmux, "alice", log)
        wait_for(lambda: log.transitions and log.transitions[-1]["episode"] >= 1, 30, message="episode 1")
        window = tmux.new_window()
        start_teacher(tmux, tmp_path, "bob", target=window)
        arrive = joined(tmux, "bob", log, target=window)
        assert arrive["episode"] >= 1 and arrive["episode"] in env_episodes_at(log, arrive["stamp"]), arrive
        wait_screen(tmux, lambda s: "teaching now: you, bob" in s, 10, "bob on alice's screen")
        wait_screen(tmux, lambda s: "teaching now: you, alice" in s, 10, "alice on bob's screen", window)
        teach(tmux, "alice", log, ["+"])
        teach(tmux, "bob", log, ["-"], target=window)
        assert {f["teacher_id"] for f in log.feedback} == {"alice", "bob"}


def test_a_duplicate_or_empty_id_is_refused(tmp_path, ros_env, processes, tmux):
    config = write_config(tmp_path)
    with observing(ros_env) as log:
        start_session(processes, config, log)
        start_teacher(tmux, tmp_path, "alice")
        joined(tmux, "alice", log)
        window = tmux.new_window()
        start_teacher(tmux, tmp_path, "alice2", target=window,
                      command=f"{EXE_DIR / 'human_teacher'} --ros-args -p teacher_id:=alice")
        assert exit_code(tmux, window) == 2
        assert "teacher id 'alice' is already teaching in this session" in tmux.screen(window)
        # refused before its ARRIVE, or (when it had not discovered the first one yet) on the first one's ARRIVE
        # coming after its own: either way no LEAVE, which would have merged the first alice
        assert len(events_of(log, "alice", "ARRIVE")) in (1, 2) and not events_of(log, "alice", "LEAVE")
        first = teacher_pid(tmux)
        tmux.run("kill-session")      # every terminal gone at once (the read end reports EOF or EIO)
        wait_for(lambda: events_of(log, "alice", "LEAVE"), 10, message="alice's LEAVE")
        wait_for(lambda: not Path(f"/proc/{first}").exists(), 10, message="the teacher to exit")
    tmux = Tmux(tmp_path / "tmux2.sock", ros_env, height=32)
    window = "0"
    try:
        for command in (f"{ROOT / '.venv/bin/mtaps'} teach --id ''", str(EXE_DIR / "human_teacher")):
            run_in_blank_pane(tmux, f"{command}; echo EXIT=$?", window)
            assert exit_code(tmux, window) == 2
            assert "the teacher id is empty" in tmux.screen(window) and "Traceback" not in tmux.screen(window)
    finally:
        tmux.close()


def test_not_a_terminal_is_a_clear_error(ros_env):
    done = subprocess.run([EXE_DIR / "human_teacher", "--ros-args", "-p", "teacher_id:=alice"], env=ros_env,
                          stdin=subprocess.PIPE, capture_output=True, text=True, timeout=30)
    assert done.returncode == 2
    assert "stdin is not a terminal" in done.stderr and "Traceback" not in done.stderr


def test_message_strings_cannot_write_escape_sequences():
    from mtaps_ros.nodes.terminal import View, render_view
    hostile_map = "..S\x1b[2J..\n.H\x9b31m...\nG\x07...G"
    move = {"episode": 1, "step": 2, "state": 2, "action": 1, "reward": -0.5, "next_state": 3}
    view = View(teacher_id="eve\x1b]0;owned\x07", map_text=hostile_map, cols=5, agent=3, move=move,
                others=("mal\x1b[31mlory",), last_key="\x1b[31mred", status="\x9bbad")
    screen = "\n".join(render_view(view, "keys"))
    assert not any(ch in screen for ch in "\x1b\x07\x9b")
    assert "'eve?]0;owned?'" in screen and ". H ? 3 1 m" in screen and "?[31mred" in screen
    assert "mal?[31mlory" in screen and "?bad" in screen

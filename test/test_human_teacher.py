"""The human teacher in a real terminal (tmux): the grid on screen, '+'/'-' reach the learner exactly as
typed and name the step that was shown, 'q' and Ctrl-C send LEAVE and restore the terminal; a clear error
when stdin is not a terminal."""
import os
import signal
import subprocess
from pathlib import Path

import numpy as np

from conftest import EXE_DIR, wait_for
from ros_observer import observing

CONFIG = """
/**:
  ros__parameters: {map: env_a, seed: 0, trial: 0, gamma: 0.9, max_moves: 40}
env_node:
  ros__parameters: {mode: paced, rate: 4.0, episodes: 100000}
learner_node:
  ros__parameters: {algorithm: dm_taps, tau: 0.1, theta: 0.1, f_init: fresh, update_f: identity}
"""


class Tmux:
    """One tmux server of our own (a private socket), running a shell in a 100x30 pane."""

    def __init__(self, tmp_path, env):
        self.socket, self.env = str(tmp_path / "tmux.sock"), env
        self.run("new-session", "-d", "-x", "100", "-y", "30", "bash --norc --noprofile")

    def run(self, *args):
        return subprocess.run(["tmux", "-S", self.socket, *args], env=self.env, capture_output=True, text=True,
                              check=True, timeout=10).stdout

    def type(self, *keys):
        self.run("send-keys", "-t", "0", *keys)

    def type_literally(self, text):
        self.run("send-keys", "-t", "0", "-l", text)

    def screen(self):
        return self.run("capture-pane", "-p", "-t", "0")

    def close(self):
        subprocess.run(["tmux", "-S", self.socket, "kill-server"], env=self.env, capture_output=True, timeout=10)


def feedback_table(rows, shape):
    table = np.zeros(shape)
    for row in rows:
        table[row["state"], row["action"]] += row["value"]
    return table


def start_teacher(tmux, tmp_path, teacher_id):
    """Start the teacher in the pane, between two snapshots of the terminal settings."""
    before, after = tmp_path / f"{teacher_id}.before", tmp_path / f"{teacher_id}.after"
    tmux.type(f"clear; stty -g > {before}; {EXE_DIR / 'human_teacher'} --ros-args -p teacher_id:={teacher_id}; "
              f"stty -g > {after}", "Enter")
    wait_for(lambda: f"teacher '{teacher_id}'" in tmux.screen(), 30, message=f"{teacher_id}'s screen")
    return before, after


def teach(tmux, teacher_id, log, keys):
    """Type `keys` one at a time once the grid shows, each once the previous one's Feedback came; returns
    the screen after the last."""
    wait_for(lambda: "@" in tmux.screen() and "episode" in tmux.screen(), 30, message="the grid with the agent")
    # The ARRIVE is transient_local: once the test's observer has it, it has discovered this teacher and
    # will get its feedback (a message sent before that would be lost to the observer, not to the learner).
    wait_for(lambda: any(e["teacher_id"] == teacher_id and e["kind"] == "ARRIVE" for e in log.events), 10,
             message=f"{teacher_id}'s ARRIVE")
    for key in keys:
        tmux.type_literally(key)
        sent = sum(1 for f in log.feedback if f["teacher_id"] == teacher_id)
        wait_for(lambda: sum(1 for f in log.feedback if f["teacher_id"] == teacher_id) > sent, 10,
                 message=f"the feedback of key {key!r}; {len(log.transitions)} steps; the screen:\n{tmux.screen()}")
    return tmux.screen()


def settings_after_exit(before, after):
    """The terminal settings (stty -g) from before the teacher started and after it exited."""
    wait_for(lambda: after.exists() and after.read_text(), 15, message="the teacher to exit")
    return before.read_text(), after.read_text()


def teacher_pid(tmux):
    """The human teacher running in the pane: the pane shell's child process."""
    shell = int(tmux.run("list-panes", "-t", "0", "-F", "#{pane_pid}").split()[0])
    children = Path(f"/proc/{shell}/task/{shell}/children").read_text().split()
    assert len(children) == 1, children
    return int(children[0])


def test_keys_reach_the_learner_and_terminal_is_restored(tmp_path, ros_env, processes):
    config = tmp_path / "paced.yaml"
    config.write_text(CONFIG)
    tmux = Tmux(tmp_path, ros_env)
    try:
        with observing(ros_env) as log:
            # The subscribers first: the env and learner then discover them while starting up.
            settings = start_teacher(tmux, tmp_path, "alice")
            processes.node("env_node", "--ros-args", "--params-file", config)
            processes.node("learner_node", "--ros-args", "--params-file", config, "-p", "wait_for_subscribers:=1")
            screen = teach(tmux, "alice", log, ["+", "-", "="])
            tmux.type("q")
            before, after = settings_after_exit(*settings)
            # env_a's rows as drawn (the agent, '@', covers one cell of one row at most)
            assert "@" in screen and (". H H H ." in screen or "G . H . G" in screen)
            assert "'+' or '=' good move" in screen and "'-' bad move" in screen and "'q' leave" in screen
            assert "2 positive, 1 negative" in screen
            assert after == before, "q left the terminal in cbreak mode"

            alice = [f for f in log.feedback if f["teacher_id"] == "alice"]
            assert [f["value"] for f in alice] == [1, -1, 1]
            steps = {(t["episode"], t["step"], t["state"], t["action"]) for t in log.transitions}
            shown = [(f["episode"], f["step"], f["state"], f["action"]) for f in alice]
            assert all(step in steps for step in shown), (shown, sorted(steps)[-20:])
            leave = wait_for(lambda: [e for e in log.events if e["teacher_id"] == "alice" and e["kind"] == "LEAVE"],
                             10, message="alice's LEAVE")
            assert len(leave) == 1
            # update_f identity: after alice's LEAVE the global F is her F, exactly the keys she typed.
            merged = wait_for(lambda: next((s for s in log.statuses if "alice" in s["merged_teacher_ids"]), None),
                              10, message="the merge of alice's tables")
            shape = (merged["num_states"], merged["num_actions"])
            np.testing.assert_array_equal(np.reshape(merged["global_f"], shape), feedback_table(alice, shape))

            settings = start_teacher(tmux, tmp_path, "bob")
            teach(tmux, "bob", log, ["-"])
            tmux.type("C-c")
            before, after = settings_after_exit(*settings)
            assert after == before, "Ctrl-C left the terminal in cbreak mode"
            wait_for(lambda: any(e["teacher_id"] == "bob" and e["kind"] == "LEAVE" for e in log.events), 10,
                     message="bob's LEAVE after Ctrl-C")

            settings = start_teacher(tmux, tmp_path, "carol")
            teach(tmux, "carol", log, [])
            os.kill(teacher_pid(tmux), signal.SIGTERM)
            before, after = settings_after_exit(*settings)
            assert after == before, "SIGTERM left the terminal in cbreak mode"
            wait_for(lambda: any(e["teacher_id"] == "carol" and e["kind"] == "LEAVE" for e in log.events), 10,
                     message="carol's LEAVE after SIGTERM")
    finally:
        tmux.close()


def test_not_a_terminal_is_a_clear_error(ros_env):
    done = subprocess.run([EXE_DIR / "human_teacher", "--ros-args", "-p", "teacher_id:=alice"], env=ros_env,
                          stdin=subprocess.PIPE, capture_output=True, text=True, timeout=30)
    assert done.returncode == 2
    assert "stdin is not a terminal" in done.stderr and "Traceback" not in done.stderr


def test_message_strings_cannot_write_escape_sequences():
    from mtaps_ros.nodes.terminal import render_view
    hostile_map = "..S\x1b[2J..\n.H\x9b31m...\nG\x07...G"
    shown = {"episode": 1, "step": 2, "state": 2, "action": 1, "reward": -0.5, "next_state": 3}
    screen = render_view("eve\x1b]0;owned\x07", (hostile_map, 5, 2), shown, -0.5, {1: 0, -1: 0}, "keys",
                         note="\x1b[31mred")
    assert not any(ch in screen for ch in "\x1b\x07\x9b")
    assert "'eve?]0;owned?'" in screen and ". H ? 3 1 m" in screen and "?[31mred" in screen

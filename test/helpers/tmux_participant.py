"""A scripted study participant in a real terminal: a private tmux server whose panes run human teachers,
and a participant that watches a pane, judges each move as it appears and presses a key a human reaction
delay later. Shared by the tests (test/test_human_teacher.py) and the credit benchmark
(bench/human_credit.py), so both measure the same participant."""
import re
import subprocess
import time

# The move on screen: the first line that starts with "episode E  step S".
MOVE_LINE = re.compile(r"^episode (\d+)  step (\d+)", re.MULTILINE)
POLL_S = 0.02


class Tmux:
    """One tmux server of our own (a private socket); window 0 runs a shell in a `width` x `height` pane,
    `new_window()` adds more."""

    def __init__(self, socket, env, width=100, height=40):
        self.socket, self.env = str(socket), env
        self.run("new-session", "-d", "-x", str(width), "-y", str(height), "bash --norc --noprofile")

    def run(self, *args):
        return subprocess.run(["tmux", "-S", self.socket, *args], env=self.env, capture_output=True, text=True,
                              check=True, timeout=10).stdout

    def new_window(self):
        """A new window with a shell; returns its target (its index)."""
        return self.run("new-window", "-d", "-P", "-F", "#{window_index}", "bash --norc --noprofile").strip()

    def type(self, *keys, target="0"):
        self.run("send-keys", "-t", target, *keys)

    def type_literally(self, text, target="0"):
        self.run("send-keys", "-t", target, "-l", text)

    def screen(self, target="0"):
        return self.run("capture-pane", "-p", "-t", target)

    def pane_pid(self, target="0"):
        return int(self.run("list-panes", "-t", target, "-F", "#{pane_pid}").split()[0])

    def close(self):
        subprocess.run(["tmux", "-S", self.socket, "kill-server"], env=self.env, capture_output=True, timeout=10)


def shown_move(screen):
    """(episode, step) of the move on screen, or None."""
    match = MOVE_LINE.search(screen)
    return (int(match[1]), int(match[2])) if match else None


def wait_screen(tmux, predicate, timeout, what, target="0"):
    """Poll the pane until `predicate(screen)` is truthy; returns that value. TimeoutError names `what`."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate(tmux.screen(target))
        if value:
            return value
        time.sleep(POLL_S)
    raise TimeoutError(f"timed out after {timeout} s waiting for {what}; the screen:\n{tmux.screen(target)}")


def participant(tmux, delays, presses, keys="+-", target="0"):
    """Judge the next new move as soon as the pane shows it, press a key `delay` later (delays and keys in
    turn), then judge the next move that appears; returns [(judged (episode, step), delay, key)]."""
    judged = []
    last_seen = wait_screen(tmux, shown_move, 60, "a move on screen", target)
    while len(judged) < presses:
        seen = wait_screen(tmux, lambda s: (lambda m: m if m and m != last_seen else None)(shown_move(s)), 30,
                           "a new move", target)
        seen_at = time.monotonic()
        delay, key = delays[len(judged) % len(delays)], keys[len(judged) % len(keys)]
        time.sleep(max(0.0, seen_at + delay - time.monotonic()))
        tmux.type_literally(key, target)
        judged.append((seen, delay, key))
        last_seen = shown_move(tmux.screen(target))
    return judged

"""The human teacher's terminal: cbreak mode that is always restored, key reading over ssh (plain stdin,
no X, no keyboard hooks, no curses), and a pure text view of the grid. Message strings come from the
network, so every one is stripped of control characters before it reaches the screen."""
import contextlib
import os
import re
import select
import sys
import termios
import tty

# Everything that can start or continue a terminal escape sequence: C0 controls (but newline), DEL, C1.
_CONTROL = re.compile(r"[\x00-\x09\x0b-\x1f\x7f-\x9f]")
ARROWS = {0: "^", 1: ">", 2: "v", 3: "<"}
ACTION_NAMES = {0: "up", 1: "right", 2: "down", 3: "left"}
CLEAR = "\x1b[H\x1b[2J"   # our own constant, never built from message text


def sanitise(text, keep_newlines=False):
    """`text` with every control character replaced by '?', so a message cannot drive the terminal."""
    cleaned = _CONTROL.sub("?", str(text))
    return cleaned if keep_newlines else cleaned.replace("\n", "?")


NOT_A_TERMINAL = ("stdin is not a terminal: run the human teacher in an interactive terminal (ssh -t works), "
                  "not with stdin piped or redirected")


class NotATerminal(RuntimeError):
    pass


@contextlib.contextmanager
def cbreak(stream=None):
    """Single keys without Enter and no echo, restored on every way out of the `with` block: a normal end
    (q, or Ctrl-C and SIGTERM, which the caller turns into a normal end) and any exception."""
    stream = stream or sys.stdin
    if not stream.isatty():
        raise NotATerminal(NOT_A_TERMINAL)
    fd = stream.fileno()
    saved = termios.tcgetattr(fd)
    try:
        tty.setcbreak(fd)
        yield fd
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)


def read_key(fd, timeout):
    """One key from `fd`, or None when no key came within `timeout` seconds."""
    ready, _, _ = select.select([fd], [], [], timeout)
    if not ready:
        return None
    data = os.read(fd, 1)
    return data.decode("latin-1") if data else "q"     # end of input leaves like 'q'


def render_grid(map_text, cols, agent_state):
    """The map rows with the agent drawn as '@' on its cell."""
    rows = [list(row) for row in sanitise(map_text, keep_newlines=True).splitlines()]
    row, col = divmod(agent_state, cols)
    if 0 <= row < len(rows) and 0 <= col < len(rows[row]):
        rows[row][col] = "@"
    return "\n".join(" ".join(cells) for cells in rows)


def render_view(teacher_id, info, shown, episode_reward, feedback_counts, keys, note=""):
    """The whole screen as text. `info`: (map_text, cols, start_state) or None; `shown`: the Transition
    being judged, as a dict, or None; `feedback_counts`: {+1: n, -1: m} given by this teacher."""
    lines = [f"mtaps human teacher '{sanitise(teacher_id)}'", ""]
    if info is None:
        lines.append("waiting for /mtaps/env/info ...")
    else:
        map_text, cols, start_state = info
        agent = shown["next_state"] if shown else start_state
        lines.append(render_grid(map_text, cols, agent))
        lines.append("")
        if shown:
            lines.append(f"episode {shown['episode']}  step {shown['step']}  "
                         f"last move: {ARROWS[shown['action']]} {ACTION_NAMES[shown['action']]} "
                         f"from state {shown['state']}  reward {shown['reward']:+.1f}  "
                         f"episode reward {episode_reward:+.1f}")
        else:
            lines.append("waiting for the first step ...")
    lines.append(f"your feedback: {feedback_counts[1]} positive, {feedback_counts[-1]} negative")
    lines.append("")
    lines.append(keys)
    if note:
        lines.append(sanitise(note))
    return "\n".join(lines)

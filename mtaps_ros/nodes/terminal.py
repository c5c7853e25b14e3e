"""The human teacher's terminal: cbreak mode that is always restored, key reading over ssh (plain stdin,
no X, no keyboard hooks), and a pure text view of the session. Colour and screen control come from the
terminal's own terminfo entry (curses from the standard library, without taking the screen over), so what
works in ssh and tmux keeps working, and a terminal without them gets plain text. Message strings come from
the network, so every one is stripped of control characters before it reaches the screen."""
import contextlib
import curses
import os
import re
import select
import sys
import termios
import tty
from dataclasses import dataclass, field

# Everything that can start or continue a terminal escape sequence: C0 controls (but newline), DEL, C1.
_CONTROL = re.compile(r"[\x00-\x09\x0b-\x1f\x7f-\x9f]")
ARROWS = {0: "^", 1: ">", 2: "v", 3: "<"}
ACTION_NAMES = {0: "up", 1: "right", 2: "down", 3: "left"}
TRAIL = "*"
AGENT = "@"
TASK = ["Task: the robot @ learns to walk from S to a goal G without falling into a hole H.",
        "      Judge each move it makes as good (+) or bad (-): your judgements shape what it learns."]
LEGEND = ["Legend: S start   G goal (+1, ends the episode)   H hole (-1, ends it)   . free (-0.5 a move)",
          f"        {AGENT} the robot   {TRAIL} where it went this episode"]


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
    (q, or Ctrl-C, SIGTERM and SIGHUP, which the caller turns into a normal end) and any exception. A
    terminal that is gone (its window closed) cannot be restored, and needs not be."""
    stream = stream or sys.stdin
    if not stream.isatty():
        raise NotATerminal(NOT_A_TERMINAL)
    fd = stream.fileno()
    saved = termios.tcgetattr(fd)
    try:
        tty.setcbreak(fd)
        yield fd
    finally:
        with contextlib.suppress(termios.error, OSError):
            termios.tcsetattr(fd, termios.TCSADRAIN, saved)


def read_key(fd, timeout):
    """One key from `fd`, or None when no key came within `timeout` seconds. End of input, or a terminal
    that went away, reads as 'q' (leave)."""
    ready, _, _ = select.select([fd], [], [], timeout)
    if not ready:
        return None
    try:
        data = os.read(fd, 1)
    except OSError:
        return "q"
    return data.decode("latin-1") if data else "q"


class Style:
    """Colour and screen control from terminfo (`curses.setupterm`), or nothing: plain text. Only these
    constant sequences are ever written besides sanitised text."""
    COLOURS = {"goal": curses.COLOR_GREEN, "hole": curses.COLOR_RED, "agent": curses.COLOR_YELLOW,
               "trail": curses.COLOR_CYAN, "good": curses.COLOR_GREEN, "bad": curses.COLOR_RED,
               "note": curses.COLOR_MAGENTA}

    def __init__(self, fd=None):
        self.codes, self.home, self.clear, self.line_end, self.screen_end = {}, "", "", "", ""
        if fd is None:
            return
        try:
            curses.setupterm(fd=fd)
        except curses.error:
            return
        capability = lambda name: (curses.tigetstr(name) or b"").decode("latin-1")
        self.home, self.clear = capability("home"), capability("clear")
        self.line_end, self.screen_end = capability("el"), capability("ed")
        setaf, reset, bold = curses.tigetstr("setaf"), capability("sgr0"), capability("bold")
        if setaf and reset and curses.tigetnum("colors") >= 8:
            self.codes = {name: curses.tparm(setaf, colour).decode("latin-1") for name, colour in self.COLOURS.items()}
            self.codes["title"] = bold
            self.reset = reset

    def paint(self, text, name):
        """`text` (already sanitised) in the colour called `name`, when the terminal has colours."""
        code = self.codes.get(name)
        return f"{code}{text}{self.reset}" if code else text

    def frame(self, lines, first):
        """What to write to show `lines`: the whole screen cleared the first time, then overwritten in
        place (less flicker in ssh and tmux); with no screen control, the lines after a blank one."""
        if not self.home:
            return "\n" + "\n".join(lines) + "\n"
        start = self.clear if first else self.home
        return start + "".join(line + self.line_end + "\n" for line in lines) + self.screen_end


PLAIN = Style()


def cell_text(row, col):
    return f"row {row} col {col}"


@dataclass
class View:
    """Everything the screen shows, as plain values; `move`: the Transition on screen as a dict (None: none
    yet), `trail`: states visited this episode before the move, `others`: the other teachers present."""
    teacher_id: str
    map_text: str = None
    cols: int = 1
    agent: int = None
    move: dict = None
    trail: tuple = ()
    episode: int = None
    episodes: int = None
    episode_reward: float = 0.0
    countdown: float = None
    step_period: float = 0.0
    pace_note: str = ""           # the session is paused: why, and what to do
    outcome: str = ""
    others: tuple = ()
    counts: dict = field(default_factory=lambda: {1: 0, -1: 0, "undone": 0})
    last_key: str = ""
    status: str = ""
    joined: bool = False


def render_grid(map_text, cols, agent_state, trail=(), style=PLAIN):
    """The map rows, the robot as '@' on its cell and '*' on the free cells it went through."""
    rows = [list(row) for row in sanitise(map_text, keep_newlines=True).splitlines()]
    names = {"G": "goal", "H": "hole"}
    painted = [[style.paint(c, names[c]) if c in names else c for c in row] for row in rows]
    for state in trail:
        row, col = divmod(state, cols)
        if 0 <= row < len(rows) and 0 <= col < len(rows[row]) and rows[row][col] == ".":
            painted[row][col] = style.paint(TRAIL, "trail")
    if agent_state is not None:
        row, col = divmod(agent_state, cols)
        if 0 <= row < len(rows) and 0 <= col < len(rows[row]):
            painted[row][col] = style.paint(AGENT, "agent")
    return ["    " + " ".join(cells) for cells in painted]


def describe_move(move, cols):
    """'> right, from row 0 col 2 to row 0 col 3', with a bump into the edge said as such."""
    action = min(int(move["action"]), 3)
    before, after = divmod(move["state"], cols), divmod(move["next_state"], cols)
    text = f"{ARROWS[action]} {ACTION_NAMES[action]}, from {cell_text(*before)}"
    if move["state"] == move["next_state"]:
        return text + ": bumped into the edge and stayed"
    return text + f" to {cell_text(*after)}"


def render_view(view, keys, style=PLAIN):
    """The whole screen as lines of text."""
    who = style.paint(f"mtaps: teaching the robot as '{sanitise(view.teacher_id)}'", "title")
    lines = [who, *TASK, *LEGEND, keys, ""]
    if view.map_text is None:
        lines.append("waiting for the session's map on /mtaps/env/info ...")
    else:
        lines += render_grid(view.map_text, view.cols, view.agent, view.trail, style)
        lines.append("")
        move = view.move
        if move:
            lines.append(f"episode {move['episode']}  step {move['step']}  move: "
                         f"{describe_move(move, view.cols)}   reward {move['reward']:+.1f}")
        else:
            lines.append("no move yet: waiting for the robot's first move ...")
    if view.episode is not None:
        of = f" of {view.episodes}" if view.episodes else ""
        lines.append(f"now: episode {view.episode}{of}, reward so far {view.episode_reward:+.1f} "
                     "(the env's: the same for every teacher)")
        lines.append(f"next move in {max(view.countdown, 0.0):.1f} s (a move every {view.step_period:.1f} s)"
                     if view.countdown is not None else style.paint(view.pace_note, "note") if view.pace_note else "")
    lines.append(style.paint(sanitise(view.outcome), "note") if view.outcome else "")
    others = ", ".join(sanitise(t) for t in view.others)
    you = "you" if view.joined else "(not you yet: connecting)"
    lines.append(f"teaching now: {you}{', ' + others if others else ''}")
    counts = view.counts
    lines.append(f"your feedback: {style.paint(str(counts[1]) + ' positive', 'good')}, "
                 f"{style.paint(str(counts[-1]) + ' negative', 'bad')}, {counts['undone']} undone")
    lines.append(sanitise(view.last_key))
    if view.status:
        lines.append(style.paint(sanitise(view.status), "note"))
    return lines

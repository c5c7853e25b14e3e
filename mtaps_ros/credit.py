"""Credit assignment for people (after TAMER, Knox & Stone 2009): a key is pressed a reaction delay after the
move it judges was drawn, by which time a paced session may show a later move. A press is credited to one
of the moves already drawn on the person's screen, by this rule (times on one monotonic clock):

1. delay of move k = press time - the time move k was first drawn. The candidates are the moves whose delay
   lies in the credit window [earliest, latest] (seconds; default 0.2-1.5 s, a human reaction range).
2. Of the candidates, the one whose delay is closest to the middle of the window wins (ties: the earlier
   move). One move is credited, not a share, because feedback is binary. A move the person already judged
   (a press credited to it stands) is passed over when another candidate is left: a person judges each move
   once, so a new press is for a move not judged yet. It matters where a move stays until it is judged
   (env_node `step_when: judged`): there the move before, replaced just after its press, is often nearer
   the middle of the window than the one on screen.
3. No candidate (a move shown for longer than the window, or a press sooner than `earliest` after the
   move on screen appeared): the move whose display interval, [drawn, next move drawn), overlaps the
   window [press - latest, press - earliest] the most (ties: the later move); when no interval overlaps
   it (the press came before any move was on screen for `earliest`), the move on screen.

A move that was never drawn (replaced on screen before the screen was redrawn) is never a candidate, and
neither is one drawn after the press. Plain Python, no rclpy: the human teacher and its tests share it,
and the bag readers share `standing` (an undo is not one more feedback: it takes a press back)."""
from dataclasses import dataclass
from typing import Collection, Sequence


@dataclass(frozen=True)
class CreditWindow:
    earliest: float = 0.2     # s after a move was drawn: a press sooner cannot be a judgement of it
    latest: float = 1.5       # s after a move was drawn: a press later is not a reaction to its appearing

    def __post_init__(self):
        if not 0.0 <= self.earliest < self.latest:
            raise ValueError(f"credit window [{self.earliest}, {self.latest}]: need 0 <= earliest < latest")

    @property
    def middle(self) -> float:
        return (self.earliest + self.latest) / 2


def credited_index(drawn_at: Sequence[float], pressed_at: float, window: CreditWindow,
                   judged: Collection[int] = ()) -> int | None:
    """The index in `drawn_at` (the times the moves were first drawn, in drawing order) of the move a press
    at `pressed_at` is credited to, by the rule of this module; None when no move was drawn before it.
    `judged`: the indices of moves this person's standing presses are credited to."""
    shown = [i for i, t in enumerate(drawn_at) if t <= pressed_at]
    if not shown:
        return None
    delays = {i: pressed_at - drawn_at[i] for i in shown}
    candidates = [i for i in shown if window.earliest <= delays[i] <= window.latest]
    candidates = [i for i in candidates if i not in judged] or candidates
    if candidates:
        return min(candidates, key=lambda i: (abs(delays[i] - window.middle), i))
    start, end = pressed_at - window.latest, pressed_at - window.earliest

    def overlap(i):
        until = drawn_at[i + 1] if i + 1 < len(drawn_at) and drawn_at[i + 1] <= pressed_at else pressed_at
        return max(0.0, min(until, end) - max(drawn_at[i], start))
    best = max(shown, key=lambda i: (overlap(i), i))
    return best if overlap(best) > 0 else shown[-1]


def standing(feedback: Sequence) -> tuple[list, int]:
    """The presses that stand: each retraction (an undo) removes itself and the latest earlier press it takes
    back, the same (episode, step, state, action) with the opposite value. Returns (standing, undone count)."""
    kept, undone = [], 0
    for message in feedback:
        if not getattr(message, "retraction", False):
            kept.append(message)
            continue
        key = (message.episode, message.step, message.state, message.action, -message.value)
        match = next((i for i in range(len(kept) - 1, -1, -1)
                      if (kept[i].episode, kept[i].step, kept[i].state, kept[i].action, kept[i].value) == key), None)
        if match is not None:
            del kept[match]
            undone += 1
    return kept, undone

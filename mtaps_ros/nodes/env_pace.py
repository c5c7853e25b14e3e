"""The pace of a paced env_node (issue 13): pause and resume, a start once the people teaching are ready, and
moves that wait for the people's judgement. Kept apart from env_node's stepping, which calls it at a few
points: the phase it publishes, whether a tick may apply the pending Action, each move, each teacher event,
and each Feedback (a judgement of the move just published)."""
import time

from mtaps_ros import protocol
from mtaps_ros.nodes import qos
from mtaps_interfaces.msg import PaceControl, TeacherEvent


class Pace:
    """A paced env's pause (EnvState PAUSED: no move is applied, the pending Action waits) from
    /mtaps/env/control: PAUSE and RESUME from anyone (`mtaps pace`), and with `start: ready` the session
    waits PAUSED at its first step until START, or until every person teaching (ARRIVE description "human")
    said READY. A lockstep env steps on its teachers' answers and is never paused: the commands are refused.
    With `step_when: judged` a move stays until every person teaching sent a Feedback on it (the Transition
    just published), for at least one tick (1/rate s) and at most feedback_timeout s; EnvState.step_period
    then says the longest a move stays."""

    def __init__(self, env):
        self.env = env
        self.paced = env.p["mode"] == "paced"
        self.paused = self.paced and env.p["start"] == "ready"
        self.waiting_ready = self.paused
        self.people, self.ready = set(), set()
        self.when_judged = self.paced and env.p["step_when"] == "judged"
        self.judged, self.moved_at = set(), time.monotonic()     # who judged the last move, and when it came
        qos.subscription(env, PaceControl, "pace", self.on_control)

    def phase(self):
        return protocol.PAUSED if self.paused else protocol.RUNNING

    def step_period(self):
        period = 1.0 / self.env.p["rate"]
        return max(period, self.env.p["feedback_timeout"]) if self.when_judged else period

    def may_step(self):
        """The next move may be applied at this tick: not paused, and (step_when: judged) the last move was
        judged by every person teaching, or has stayed feedback_timeout s."""
        return not self.paused and (not self.when_judged or self.people <= self.judged
                                    or time.monotonic() - self.moved_at >= self.env.p["feedback_timeout"])

    def on_move(self):
        self.judged, self.moved_at = set(), time.monotonic()

    def took_judgement(self, msg):
        """A person's Feedback on the move just published (step_when: judged): counted here, not refused as
        feedback on a step the env is no longer at."""
        last = self.env.last
        if not (self.when_judged and msg.teacher_id in self.people and last is not None) or (
                msg.episode, msg.step, msg.state, msg.action) != (last.episode, last.step, last.state, last.action):
            return False
        self.judged.add(msg.teacher_id)
        return True

    def on_teacher_event(self, msg):
        if msg.kind == TeacherEvent.ARRIVE and msg.description == "human":
            self.people.add(msg.teacher_id)
        elif msg.kind != TeacherEvent.ARRIVE:
            self.people.discard(msg.teacher_id)
            self.ready.discard(msg.teacher_id)
        self.start_if_ready()

    def on_control(self, msg):
        sender = protocol.clean_text(msg.sender)
        if not self.paced or self.env.finished_at is not None:
            why = "a lockstep env does not pause" if not self.paced else "the session is over"
            self.env.refusals.refuse("pace", f"command {msg.command} from {sender}: {why}")
        elif msg.command == PaceControl.READY:
            self.ready.add(msg.sender)
            self.start_if_ready()
        elif msg.command == PaceControl.PAUSE and not self.paused:
            self.set_paused(True, f"paused by {sender}")
        elif msg.command in (PaceControl.RESUME, PaceControl.START) and self.paused:
            self.set_paused(False, f"{'started' if self.waiting_ready else 'resumed'} by {sender}")
        elif msg.command not in (PaceControl.PAUSE, PaceControl.RESUME, PaceControl.START):
            self.env.refusals.refuse("pace", f"command {msg.command} from {sender}: not a PaceControl command")

    def start_if_ready(self):
        if self.waiting_ready and self.people and self.people <= self.ready:
            self.set_paused(False, f"started: every person teaching is ready ({', '.join(sorted(self.people))})")

    def set_paused(self, paused, why):
        self.paused, self.waiting_ready = paused, self.waiting_ready and paused
        if not paused:
            self.env.tick.reset()           # the move on screen gets a whole step period after a resume
        self.env.get_logger().info(why)
        self.env.publish_state(self.phase())

"""A recorded session as the scorer, the comparer and the teacher fitter see it: the decoded messages of
one bag, grouped by topic. Shared so that the three read a bag, and judge a bad one, the same way."""
import contextlib
import gc
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mtaps_ros import topics
from mtaps_ros.bag.decode import FastDecoderFactory
from mtaps_ros.bag.reader import BagReader, BagReadError

TOPIC_ENV_INFO = topics.ENV_INFO.name
TOPIC_FEEDBACK = topics.FEEDBACK.name
TOPIC_TRANSITION = topics.TRANSITION.name
TOPIC_STATUS = topics.STATUS.name
TOPIC_EVENTS = topics.TEACHER_EVENTS.name
TOPIC_ACTION = topics.ACTION.name
# What scoring reads; /mtaps/action adds nothing a Transition does not say, so it is never decoded.
SCORED_TOPICS = (TOPIC_ENV_INFO, TOPIC_FEEDBACK, TOPIC_TRANSITION, TOPIC_STATUS, TOPIC_EVENTS)

ARRIVE, LEAVE, LOST = 0, 1, 2
ABSTAIN = 0


class BagError(Exception):
    """A bag that cannot be scored; the message names the file and what is wrong with it."""


@dataclass
class Session:
    """The decoded messages of one bag. `cut` says where a truncated bag ends (None when it is whole)."""
    path: str
    env_info: object
    feedback: list = field(default_factory=list)
    transitions: list = field(default_factory=list)
    statuses: list = field(default_factory=list)
    events: list = field(default_factory=list)
    cut: str | None = None
    malformed: dict = field(default_factory=dict)   # topic -> messages left out (out-of-range fields)
    env_infos: list = field(default_factory=list)   # every EnvInfo, env_info first: a fake env's are here too

    @property
    def name(self):
        return Path(self.path).name.removesuffix(".mcap")

    @property
    def true_q(self):
        info = self.env_info
        return np.asarray(info.true_q, dtype=float).reshape(info.rows * info.cols, info.num_actions)


def well_formed_checks(info):
    """Per topic, whether a message fits the session's grid: states, actions, values and table sizes in
    range, episodes within the params table's limit, rewards finite. What fails is left out and counted,
    never a crash (a NaN reward once made the total reward NaN)."""
    from mtaps_ros.core.params import group

    states, actions = info.rows * info.cols, info.num_actions
    max_episode = group("mtaps")["episodes"].max
    cells = states * actions

    def step(m):
        return m.episode <= max_episode and m.state < states and m.action < actions

    def tables(m):
        return (m.episode <= max_episode and (m.num_states, m.num_actions) == (states, actions)
                and len(m.global_q) == cells and all(len(t.q) == cells for t in m.teachers))
    return {TOPIC_TRANSITION: lambda m: step(m) and m.next_state < states and math.isfinite(m.reward),
            TOPIC_FEEDBACK: lambda m: step(m) and m.value in (-1, 0, 1),
            TOPIC_STATUS: tables,
            TOPIC_EVENTS: lambda m: m.episode <= max_episode}


def session_from_messages(path, messages, cut=None):
    """Group `(topic, decoded message)` pairs into a Session; refuses a bag without a usable EnvInfo and
    leaves out (and counts) messages that do not fit its grid."""
    by_topic = {topic: [] for topic in SCORED_TOPICS}
    for topic, message in messages:
        if topic in by_topic:
            by_topic[topic].append(message)
    if not by_topic[TOPIC_ENV_INFO]:
        where = f" (truncated: {cut})" if cut else ""
        raise BagError(f"{path}: no EnvInfo on {TOPIC_ENV_INFO}{where}; cannot score a bag without the true Q")
    info = by_topic[TOPIC_ENV_INFO][0]
    if len(info.true_q) != info.rows * info.cols * info.num_actions or info.rows * info.cols * info.num_actions == 0:
        raise BagError(f"{path}: EnvInfo.true_q has {len(info.true_q)} values, not rows x cols x num_actions = "
                       f"{info.rows} x {info.cols} x {info.num_actions}")
    kept, malformed = {}, {}
    for topic, check in well_formed_checks(info).items():
        kept[topic] = [m for m in by_topic[topic] if check(m)]
        if len(kept[topic]) < len(by_topic[topic]):
            malformed[topic] = len(by_topic[topic]) - len(kept[topic])
    transitions, asked_again = first_of_each_step(kept[TOPIC_TRANSITION])
    return Session(path=str(path), env_info=info, feedback=without_answers_again(kept[TOPIC_FEEDBACK], asked_again),
                   transitions=transitions, statuses=kept[TOPIC_STATUS],
                   events=kept[TOPIC_EVENTS], cut=cut, malformed=malformed, env_infos=by_topic[TOPIC_ENV_INFO])


def first_of_each_step(transitions):
    """(the first Transition of every step, the steps that came more than once). A learner that had no reply
    asks for its step again and the env answers with the same Transition: one step, learned once."""
    first, again = {}, set()
    for transition in transitions:
        step = (transition.episode, transition.step)
        if step in first:
            again.add(step)
        else:
            first[step] = transition
    return list(first.values()), again


def without_answers_again(feedback, asked_again):
    """The Feedback without a teacher's identical answer to a step asked again: the learner applies it once."""
    seen, kept = set(), []
    for message in feedback:
        judgement = (message.teacher_id, message.episode, message.step, message.value)
        if (message.episode, message.step) in asked_again and judgement in seen:
            continue
        seen.add(judgement)
        kept.append(message)
    return kept


@contextlib.contextmanager
def collector_paused():
    """Python's cyclic garbage collector off while a bag is decoded: decoded messages are tuples, lists and
    strings without cycles, and the collector's passes over the growing list took a third of decoding a
    long bag (bench/bag_io.py)."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


def load_session(path):
    """Read a bag (a directory or a bare .mcap) into a Session. A file cut short is read up to the cut and
    says so in `cut`; anything unreadable is a BagError naming the file."""
    try:
        reader = BagReader(path, FastDecoderFactory())
        with collector_paused():
            messages = [(m.topic, m.message) for m in reader.messages(SCORED_TOPICS)]
    except BagReadError as error:
        raise BagError(str(error)) from None
    except Exception as error:  # a decoder meeting garbage raises whatever struct or the codec raises
        raise BagError(f"{path}: cannot decode the bag ({type(error).__name__}: {error})") from None
    cut = None
    if reader.cut is not None:
        cut = (f"truncated at byte {reader.cut.offset} of {reader.cut.file_size} "
               f"({reader.cut.lost_bytes} bytes lost: {reader.cut.reason}); scored up to the cut")
    return session_from_messages(path, messages, cut)


def is_bag(path):
    path = Path(path)
    return path.suffix == ".mcap" and path.is_file() or path.is_dir() and (
        (path / "metadata.yaml").is_file() or any(path.glob("*.mcap")))


def find_bags(path):
    """The bags at or below `path`, sorted. A file named on its own is taken as a bag (the reader then
    says whether it is one). A path the system refuses (a name too long, no permission) is a BagError."""
    try:
        return _find_bags(Path(path))
    except OSError as error:
        raise BagError(f"{path}: {error.strerror or error}") from None


def _find_bags(path):
    if path.is_file() or is_bag(path):
        return [path]
    if not path.is_dir():
        raise BagError(f"{path}: no such bag or directory")
    children = [child for child in sorted(path.iterdir()) if child.is_dir() or child.suffix == ".mcap"]
    return [bag for child in children for bag in _find_bags(child)]


def presence(events):
    """Each teacher's presence as `{teacher_id: [(first_episode, end_episode or None), ...]}`, in arrival order.
    A LEAVE or LOST ends the interval; so does an ARRIVE's announced leave_episode (0 means unannounced)."""
    intervals = {}
    for event in sorted(events, key=lambda e: e.episode):
        spans = intervals.setdefault(event.teacher_id, [])
        if event.kind == ARRIVE:
            spans.append([event.episode, event.leave_episode or None])
        elif spans and (spans[-1][1] is None or spans[-1][1] > event.episode):
            spans[-1][1] = event.episode
    return {teacher: [tuple(span) for span in spans] for teacher, spans in intervals.items()}


def present_during(spans, episode):
    return any(first <= episode and (end is None or episode < end) for first, end in spans)

"""`mtaps play` over real DDS to a real subscriber process: the exact recorded CDR bytes arrive, in order,
only of the topics asked for, with the recorded QoS (transient_local and reliable subscribers match) and
with the recorded timing scaled by --rate."""
import hashlib
import sys
from pathlib import Path
from types import SimpleNamespace

from conftest import wait_for
from test_recover import MTAPS

from mtaps_ros.bag import qos
from mtaps_ros.bag.play import is_learner_output, play_topics, reply_steps, schedule
from mtaps_ros.bag.reader import BagMessage, BagReader
from mtaps_ros.bag.writer import BagWriter, TopicRecord

LISTENER = Path(__file__).parent / "scripts" / "bag_listener.py"
GAP_NS = 50_000_000
STEPS = 20


def write_timed_bag(bag):
    """EnvInfo, then STEPS transitions GAP_NS apart, plus actions that are not to be played."""
    with BagWriter(bag) as writer:
        writer.add_topic("/mtaps/env/info", "mtaps_interfaces/msg/EnvInfo",
                         [qos.profile(durability="transient_local", depth=1)])
        writer.add_topic("/mtaps/transition", "mtaps_interfaces/msg/Transition", [qos.profile(depth=100)])
        writer.add_topic("/mtaps/action", "mtaps_interfaces/msg/Action", [qos.profile(depth=100)])
        t0 = 10**18
        writer.write_message("/mtaps/env/info", {"map_name": "env_a", "true_q": [0.25] * 16}, t0)
        for step in range(STEPS):
            writer.write_message("/mtaps/action", {"step": step}, t0 + step * GAP_NS + 1)
            writer.write_message("/mtaps/transition", {"step": step, "reward": -0.5}, t0 + step * GAP_NS + 2)


def received(listener):
    return [line.split()[1:] for line in listener.log_path.read_text().splitlines() if line.startswith("GOT ")]


def test_play_delivers_the_recorded_bytes_of_chosen_topics_with_scaled_timing(processes, tmp_path):
    bag = tmp_path / "timed"
    write_timed_bag(bag)
    listener = processes.start(sys.executable, LISTENER, "env_info=mtaps_interfaces/msg/EnvInfo",
                               "transition=mtaps_interfaces/msg/Transition", "action=mtaps_interfaces/msg/Action",
                               name="listener")
    wait_for(lambda: "READY" in listener.log_path.read_text(), 30, message="listener")
    player = processes.start(MTAPS, "play", bag, "--rate", "2", "--wait", "20",
                             "--topics", "/mtaps/env/info", "/mtaps/transition", name="play")
    assert player.wait(60) == 0, player.log_path.read_text()
    assert "played 21 messages" in player.log_path.read_text()
    wanted = [(m.topic, hashlib.sha256(m.message).hexdigest())
              for m in BagReader(bag).messages(["/mtaps/env/info", "/mtaps/transition"], raw=True)]
    wait_for(lambda: len(received(listener)) >= len(wanted), 10, message="every played message")
    got = received(listener)
    assert [(topic, digest) for topic, digest, _ in got] == wanted
    transition_times = [int(at) for topic, _, at in got if topic == "/mtaps/transition"]
    span_s = (transition_times[-1] - transition_times[0]) / 1e9
    recorded_span_s = (STEPS - 1) * GAP_NS / 1e9
    assert 0.8 * recorded_span_s / 2 < span_s < 1.8 * recorded_span_s / 2      # rate 1 would take 2x


def test_play_refuses_unknown_topics_and_bad_rates(processes, tmp_path):
    bag = tmp_path / "timed"
    write_timed_bag(bag)
    for args, complaint in ((["--topics", "/mtaps/nope"], "no topic /mtaps/nope"),
                            (["--rate", "0"], "--rate must be > 0")):
        player = processes.start(MTAPS, "play", bag, *args, name="play")
        assert player.wait(60) == 2
        assert complaint in player.log_path.read_text()


def test_play_keeps_recorded_qos_and_scales_time():
    offers = [qos.profile(durability="transient_local", depth=0, history="unknown")]   # as the graph reports
    recorded = {"/mtaps/env/info": TopicRecord("/mtaps/env/info", "mtaps_interfaces/msg/EnvInfo",
                                               qos.dump_profiles(offers), "")}
    profile = play_topics(recorded)["/mtaps/env/info"].profile
    assert (profile["reliability"], profile["durability"], profile["history"], profile["depth"]) == \
        ("reliable", "transient_local", "keep_last", 100)
    in_file_order = [BagMessage("/a", 5 * 10**9, b"1"), BagMessage("/a", 8 * 10**9, b"3"),
                     BagMessage("/b", 6 * 10**9, b"2"), BagMessage("/b", 8 * 10**9, b"4")]
    assert schedule(in_file_order, 4) == [(0.0, "/a", b"1"), (0.25, "/b", b"2"), (0.75, "/a", b"3"),
                                          (0.75, "/b", b"4")]


def test_a_replay_following_the_learner_holds_each_reply_for_its_step():
    def step(episode, number):
        return SimpleNamespace(episode=episode, step=number)
    in_file_order = [BagMessage("/mtaps/feedback", 3, step(0, 1)), BagMessage("/mtaps/transition", 2, step(0, 1)),
                     BagMessage("/mtaps/env/state", 1, step(9, 9)), BagMessage("/mtaps/transition", 4, step(1, 0))]
    assert reply_steps(in_file_order) == [(0, 1), (0, 1), (1, 0)]      # in play order; no EnvState
    assert [is_learner_output(t) for t in ("/mtaps/action", "/mtaps/learner/status", "/mtaps/feedback")] == \
        [True, True, False]

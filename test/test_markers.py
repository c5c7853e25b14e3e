"""What RViz and Foxglove draw: the pure marker builder (mtaps_ros/markers.py) in process, and a live session's
/mtaps/markers recorded and read back from the bag by our reader and by Foxglove's indexed reader."""
import json
import subprocess

import numpy as np
import pytest
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from conftest import ROOT
from test_readers import MTAPS, NODE_READER, foxglove_reader  # noqa: F401  (the fixture)

from mtaps_ros import markers
from mtaps_ros.bag import schema
from mtaps_ros.bag.reader import BagReader, resolve_mcap
from mtaps_ros.core.gridworld import load_map

ENV_A = ROOT / "config" / "maps" / "env_a.yaml"
RIGHT, LEFT = 1, 3


def by_ns(described):
    return {(m["ns"], m["id"]): m for m in described}


def test_markers_show_the_grid_the_robot_the_greedy_action_and_each_teachers_feedback():
    grid = load_map(ENV_A)              # ..S.. / .HHH. / G.H.G, 5 columns
    q = np.zeros((grid.num_states, 4))
    q[2, RIGHT] = 0.5                   # the start cell prefers right; every other cell cannot tell
    alice = np.zeros_like(q)
    alice[2, RIGHT], alice[2, LEFT] = 2.0, -1.0
    described = markers.session_markers(grid, 7, q, {"alice": alice, "bob": np.zeros_like(q)},
                                        np.zeros_like(q), episode=3, step=4)
    assert described[0]["action"] == markers.DELETEALL
    shown = by_ns(described)
    tiles = shown["grid", 0]
    assert len(tiles["points"]) == grid.num_states == 15
    goal = 10                                       # row 2, col 0
    assert tiles["points"][goal] == {"x": 0.0, "y": -2.0, "z": 0.0}
    assert tiles["colors"][goal]["g"] > 0.5 > tiles["colors"][goal]["r"]
    assert sorted(m["text"] for (ns, _), m in shown.items() if ns == "labels") == ["G", "G", "H", "H", "H", "H", "S"]
    assert shown["agent", 0]["pose"]["position"] == {"x": 2.0, "y": -1.0, "z": 0.25}      # state 7: row 1, col 2
    arrows = {marker_id: m for (ns, marker_id), m in shown.items() if ns == "greedy"}
    assert list(arrows) == [2]                      # only where Q tells the actions apart
    start, end = arrows[2]["points"]
    assert end["x"] > start["x"] and end["y"] == start["y"]        # to the right
    heat = shown["feedback/alice", 0]
    assert len(heat["points"]) == 2
    ordered = sorted(zip(heat["points"], heat["colors"]), key=lambda pc: pc[0]["x"])
    (left_point, left_colour), (right_point, right_colour) = ordered
    assert left_point["x"] < 2.0 < right_point["x"]
    assert right_colour["g"] > right_colour["r"] and right_colour["a"] == 1.0       # +2: the largest, opaque
    assert left_colour["r"] > left_colour["g"] and 0.25 < left_colour["a"] < 1.0   # -1: half as strong
    assert shown["feedback/bob", 0]["points"] == [] and shown["feedback/merged", 0]["points"] == []
    assert shown["status", 0]["text"] == "episode 3  step 4"


def test_the_markers_encode_as_a_marker_array_and_decode_back():
    grid = load_map(ENV_A)
    q = np.arange(grid.num_states * 4, dtype=float).reshape(-1, 4)
    described = markers.session_markers(grid, 2, q, {"alice": np.eye(grid.num_states, 4)}, np.zeros_like(q), 0, 0)
    type_name = "visualization_msgs/msg/MarkerArray"
    cdr = schema.encoder(type_name)({"markers": described})
    decoder = DecoderFactory().decoder_for("cdr", Schema(id=1, name=type_name, encoding="ros2msg",
                                                        data=schema.msgdef_text(type_name).encode()))
    decoded = decoder(cdr).markers
    assert len(decoded) == len(described)
    for got, want in zip(decoded, described):
        assert (got.ns, got.id, got.type, got.action) == (want["ns"], want["id"], want.get("type", 0), want["action"])
        assert len(got.points) == len(want.get("points", []))


def test_a_live_session_records_markers_that_foxglove_reads_back(processes, tmp_path, foxglove_reader):  # noqa: F811
    session = processes.start(MTAPS, "session", ROOT / "config" / "sessions" / "demo.yaml", "--record",
                              tmp_path / "live", name="session")
    assert session.wait(180) == 0, session.log_path.read_text()
    reader = BagReader(tmp_path / "live")
    recorded = reader.topics()[markers.TOPIC]
    assert recorded.type_name == "visualization_msgs/msg/MarkerArray" and recorded.message_count > 0
    assert recorded.type_hash == schema.type_hash("visualization_msgs/msg/MarkerArray")
    pictures = [m.message for m in BagReader(tmp_path / "live", DecoderFactory()).messages([markers.TOPIC])]
    assert len(pictures) == recorded.message_count
    namespaces = set().union(*({marker.ns for marker in p.markers} for p in pictures))
    assert {"grid", "agent", "greedy", "status", "feedback/merged"} <= namespaces
    assert all(m.header.frame_id == markers.FRAME for p in pictures for m in p.markers)
    # every picture shows the robot where the learner was at the step it names (the Transition of that step)
    moves = {(m.message.episode, m.message.step): m.message for m in reader.messages(["/mtaps/transition"])}
    for n, picture in enumerate(pictures, 1):
        shown = {marker.ns: marker for marker in picture.markers}
        episode, step = map(int, shown["status"].text.split()[1::2])
        cell = int(-shown["agent"].pose.position.y) * 5 + int(shown["agent"].pose.position.x)
        move = moves[episode, step]
        # the last picture, after the session's end: the env's last state may already be the final move's end
        assert cell in ((move.state, move.next_state) if n == len(pictures) else (move.state,)), (n, episode, step)
    # the last picture comes after the merge: the merged F's heat map is exactly the final status's global F
    final_f = np.array(next(reversed(list(reader.messages(["/mtaps/learner/status"])))).message.global_f).reshape(-1, 4)
    merged = {m.ns: m for m in pictures[-1].markers}["feedback/merged"]
    assert len(merged.points) == np.count_nonzero(final_f) > 0
    shown_signs = sorted(((round(p.x, 3), round(p.y, 3)), c.g > c.r) for p, c in zip(merged.points, merged.colors))
    expected = sorted(((round(col + markers.HEAT_OFFSET * markers.DIRECTIONS[a][0], 3),
                        round(-row + markers.HEAT_OFFSET * markers.DIRECTIONS[a][1], 3)), bool(final_f[s, a] > 0))
                      for s, a in zip(*np.nonzero(final_f)) for row, col in [divmod(int(s), 5)])
    assert shown_signs == expected
    if foxglove_reader:
        pytest.skip(f"Foxglove's reader is not here: {foxglove_reader}")
    done = subprocess.run(["node", NODE_READER, resolve_mcap(tmp_path / "live")], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    read = [row for row in json.loads(done.stdout)["messages"] if row[0] == markers.TOPIC]
    assert len(read) == recorded.message_count and all(fields == 1 for *_, fields in read)   # {markers: [...]}


def test_the_foxglove_layout_shows_the_markers_topic_in_their_frame():
    """The layout can only be checked as data here (Foxglove itself does not run): valid JSON whose panels
    name topics the session publishes and the markers' frame, and a layout tree of exactly its panels."""
    from mtaps_ros import topics
    layout = json.loads((ROOT / "config" / "foxglove" / "mtaps_session.json").read_text())
    panels = layout["configById"]
    scene = panels["3D!mtaps_grid"]
    assert scene["followTf"] == markers.FRAME and scene["topics"][markers.TOPIC]["visible"]
    named = {panel["topicPath"] for panel in panels.values() if "topicPath" in panel}
    named |= {path["value"].split(".")[0] for panel in panels.values() for path in panel.get("paths", [])}
    published = {t.name for t in topics.BY_KEY.values()} | {t.name for t in topics.BESIDE.values()}
    assert named and named <= published

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(layout["layout"])) == sorted(panels)

"""What RViz or Foxglove draw of a session (visualization_msgs/MarkerArray on /mtaps/markers), as plain
dicts with the fields of visualization_msgs/msg/Marker, without rclpy: the same dicts are a ROS message
through nodes/markers_ros.py and CDR through bag/schema.encoder, so one function decides the picture.

The picture, seen from above in the frame FRAME (x to the right along the columns, y up, one metre a cell,
row 0 at the top as on the teacher's screen):
- ns "grid": one flat tile per cell (free grey, start blue, goal green, hole red); ns "labels": S, G and H;
- ns "agent": the robot, a yellow sphere on its cell;
- ns "greedy": an arrow per cell, the action the learner's acting Q prefers (none where Q cannot tell:
  terminal cells, and cells whose actions are all equal, such as untried ones);
- ns "feedback/<teacher id>" (and "feedback/merged", the global F): the teacher's feedback table as a heat
  map, one small tile per judged (state, action), placed towards the action's side of the cell, green for
  a net positive F, red for a net negative one, more opaque the larger |F| is against that table's largest;
- ns "status": the episode and step, above the grid.
The first marker of every array is DELETEALL, so a teacher who left loses its heat map at the next array."""
from typing import Mapping, Sequence

import numpy as np

from mtaps_ros.core.gridworld import GridMap

FRAME = "mtaps_grid"
TOPIC = "/mtaps/markers"
# visualization_msgs/msg/Marker constants
ARROW, CUBE, SPHERE, CUBE_LIST, TEXT_VIEW_FACING = 0, 1, 2, 6, 9
ADD, DELETEALL = 0, 3
# Where each action (0 up, 1 right, 2 down, 3 left) points in the frame.
DIRECTIONS = {0: (0.0, 1.0), 1: (1.0, 0.0), 2: (0.0, -1.0), 3: (-1.0, 0.0)}
TILE_COLOURS = {".": (0.55, 0.55, 0.55), "S": (0.2, 0.4, 0.9), "G": (0.1, 0.75, 0.2), "H": (0.85, 0.1, 0.1)}
POSITIVE_COLOUR, NEGATIVE_COLOUR = (0.0, 0.9, 0.2), (0.95, 0.1, 0.1)
MERGED = "merged"
HEAT_OFFSET = 0.3         # m from the cell centre towards the judged action's side
HEAT_TILE = 0.22
HEAT_MIN_ALPHA = 0.25     # a single press still shows


def cell_point(state: int, cols: int, z: float = 0.0) -> dict:
    row, col = divmod(int(state), cols)
    return {"x": float(col), "y": float(-row), "z": z}


def colour(rgb: Sequence[float], alpha: float = 1.0) -> dict:
    return {"r": float(rgb[0]), "g": float(rgb[1]), "b": float(rgb[2]), "a": float(alpha)}


def marker(ns: str, marker_id: int, kind: int, position: dict, scale: Sequence[float], rgba: dict, **fields) -> dict:
    """A Marker dict; orientation is the identity, frame and stamp are the node's (markers_ros.py)."""
    return {"ns": ns, "id": marker_id, "type": kind, "action": ADD,
            "pose": {"position": position, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
            "scale": {"x": float(scale[0]), "y": float(scale[1]), "z": float(scale[2])}, "color": rgba, **fields}


def grid_markers(map_rows: Sequence[str]) -> list[dict]:
    """The tiles of every cell and the letters of the start, goals and holes."""
    cols = len(map_rows[0])
    cells = [(row * cols + col, char) for row, line in enumerate(map_rows) for col, char in enumerate(line)]
    tiles = marker("grid", 0, CUBE_LIST, {"x": 0.0, "y": 0.0, "z": 0.0}, (0.95, 0.95, 0.02), colour((1, 1, 1)),
                   points=[cell_point(state, cols) for state, _ in cells],
                   colors=[colour(TILE_COLOURS.get(char, TILE_COLOURS["."])) for _, char in cells])
    labels = [marker("labels", state, TEXT_VIEW_FACING, cell_point(state, cols, 0.3), (0.0, 0.0, 0.4),
                     colour((1, 1, 1)), text=char) for state, char in cells if char in "SGH"]
    return [tiles, *labels]


def greedy_markers(q: np.ndarray, terminal: Sequence[bool], cols: int) -> list[dict]:
    """An arrow per non-terminal cell along argmax Q (the first best action), where the actions differ."""
    arrows = []
    for state, values in enumerate(np.asarray(q)):
        if terminal[state] or np.all(values == values[0]):
            continue
        dx, dy = DIRECTIONS[int(np.argmax(values))]
        start = cell_point(state, cols, 0.1)
        end = {"x": start["x"] + 0.4 * dx, "y": start["y"] + 0.4 * dy, "z": 0.1}
        arrows.append(marker("greedy", state, ARROW, {"x": 0.0, "y": 0.0, "z": 0.0}, (0.06, 0.14, 0.12),
                             colour((1.0, 1.0, 1.0)), points=[start, end]))
    return arrows


def heat_map(ns: str, f: np.ndarray, cols: int, z: float) -> dict:
    """One teacher's F as tiles per judged (state, action); an empty CUBE_LIST when nothing was judged."""
    f = np.asarray(f, dtype=float)
    largest = float(np.abs(f).max()) if f.size else 0.0
    points, colours = [], []
    for state, action in zip(*np.nonzero(f)):
        centre = cell_point(state, cols, z)
        dx, dy = DIRECTIONS[int(action)]
        points.append({"x": centre["x"] + HEAT_OFFSET * dx, "y": centre["y"] + HEAT_OFFSET * dy, "z": z})
        value = f[state, action]
        alpha = HEAT_MIN_ALPHA + (1 - HEAT_MIN_ALPHA) * abs(value) / largest
        colours.append(colour(POSITIVE_COLOUR if value > 0 else NEGATIVE_COLOUR, alpha))
    return marker(ns, 0, CUBE_LIST, {"x": 0.0, "y": 0.0, "z": 0.0}, (HEAT_TILE, HEAT_TILE, 0.02),
                  colour((1, 1, 1)), points=points, colors=colours)


def session_markers(grid: GridMap, agent_state: int, q: np.ndarray, feedback: Mapping[str, np.ndarray],
                    merged_f: np.ndarray, episode: int, step: int) -> list[dict]:
    """Every marker of one picture of the session, DELETEALL first. `q` and each table of `feedback`
    (teacher id -> F_n, in arrival order) are (states, actions); `merged_f` is the global F."""
    rows, cols = ["".join(line) for line in grid.cells], grid.cols
    tables = {**{f"feedback/{teacher}": table for teacher, table in feedback.items()}, f"feedback/{MERGED}": merged_f}
    heat = [heat_map(ns, table, cols, 0.03 + 0.01 * k) for k, (ns, table) in enumerate(tables.items())]
    top = {"x": (cols - 1) / 2, "y": 0.9, "z": 0.3}
    return [{"ns": "", "id": 0, "action": DELETEALL}, *grid_markers(rows),
            marker("agent", 0, SPHERE, cell_point(agent_state, cols, 0.25), (0.5, 0.5, 0.5), colour((1.0, 0.85, 0.0))),
            *greedy_markers(q, grid.terminal, cols), *heat,
            marker("status", 0, TEXT_VIEW_FACING, top, (0.0, 0.0, 0.35), colour((1, 1, 1)),
                   text=f"episode {episode}  step {step}")]

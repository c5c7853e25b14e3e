"""The one table of every parameter: nodes declare ROS parameters from it, the config loader validates
files against it. Each entry has what a ParameterDescriptor needs: a type, a description, and either a
numeric range (min, max; step 0) or a list of choices. `live` marks the few a person would tune while a
session runs (`ros2 param set`), which the node applies from its next step; every other one is read-only
once the node started, so a set is refused with a reason instead of reporting a change that never happens."""
from dataclasses import dataclass
from typing import Optional

# type names as rclpy's Parameter.Type spells them, lower-cased
BOOL, INTEGER, DOUBLE, STRING = "bool", "integer", "double", "string"
INTEGER_ARRAY, STRING_ARRAY, MAPPING = "integer_array", "string_array", "mapping"
TYPE_WORDS = {BOOL: "a bool", INTEGER: "an integer", DOUBLE: "a double", STRING: "a string",
              INTEGER_ARRAY: "a list of integers", STRING_ARRAY: "a list of strings", MAPPING: "a mapping"}


@dataclass(frozen=True)
class Param:
    name: str
    type: str
    default: object
    description: str
    min: Optional[float] = None
    max: Optional[float] = None
    choices: Optional[tuple] = None
    live: bool = False

    def allowed(self):
        """The allowed values in words, for error messages."""
        if self.choices is not None:
            return "one of " + ", ".join(map(str, self.choices))
        if self.min is not None:
            return f"{TYPE_WORDS[self.type]} in [{self.min}, {self.max}]"
        return TYPE_WORDS[self.type]


SHARED = (
    Param("map", STRING, "env_a", "a map name in config/maps/ or a path to a map YAML"),
    Param("seed", INTEGER, 0, "seed of every random stream", 0, 2**31 - 1),
    Param("trial", INTEGER, 0, "which trial's random streams a live session draws", 0, 1_000_000),
    Param("gamma", DOUBLE, 0.9, "discount of Q-learning and of the true Q (the paper is silent)", 0.0, 1.0),
    Param("max_moves", INTEGER, 40, "moves before an episode is truncated", 1, 10_000),
)

ENV_NODE = (
    Param("mode", STRING, "lockstep", "lockstep: step after the teachers' feedback; paced: one action a tick",
          choices=("lockstep", "paced")),
    Param("feedback_timeout", DOUBLE, 2.0, "seconds a lockstep env waits for present teachers", 0.0, 3600.0,
          live=True),
    Param("rate", DOUBLE, 2.0, "paced mode: actions applied per second", 0.01, 1000.0, live=True),
    Param("episodes", INTEGER, 40, "episodes a session runs", 1, 1_000_000),
    Param("start", STRING, "now", "paced mode: now, or ready: PAUSED at the first step until the experimenter "
          "starts (mtaps pace start) or every person teaching pressed r", choices=("now", "ready")),
    Param("step_when", STRING, "tick", "paced mode: tick (a move every 1/rate s), or judged: a move stays until "
          "every person teaching judged it, at least 1/rate and at most feedback_timeout s",
          choices=("tick", "judged")),
)

LEARNER_NODE = (
    Param("algorithm", STRING, "dm_taps", "dm_taps, or plain Policy Shaping (the naive and single conditions)",
          choices=("dm_taps", "plain")),
    Param("learning_rate", DOUBLE, 0.7, "Q-learning step size (paper: 0.7)", 0.0, 1.0),
    Param("tau", DOUBLE, 0.1, "Boltzmann temperature of pi_R (the paper is silent)", 1e-6, 1e6, live=True),
    Param("theta", DOUBLE, 0.01, "constant exploration rate: a uniform action with this probability", 0.0, 1.0,
          live=True),
    Param("confidence", DOUBLE, 1.0, "C, the confidence in the teachers' feedback (paper: 1)", 0.0, 1.0,
          live=True),
    Param("q_init", STRING, "shared", "a teacher's Q_n: the global Q itself (Figure 2) or a copy of it",
          choices=("shared", "copy")),
    Param("f_init", STRING, "fresh", "a teacher's F_n on arrival: zero, or a copy of the global F",
          choices=("fresh", "global")),
    Param("update_q", STRING, "identity", "UPDATEQ on departure: Q_g = Q_n, or Alg. 2's min/max merge",
          choices=("identity", "minmax")),
    Param("update_f", STRING, "weighted", "UPDATEF on departure: F_g = F_n, or Alg. 3's F_g += max(w_n,0) F_n",
          choices=("identity", "weighted")),
    Param("weight", STRING, "experienced", "w_n of a departing teacher: experienced (its feedback against the "
          "values of the transitions the learner tried; untried actions ignored) or advantage (sign of "
          "Q_n - mean_a Q_n over all actions, which untried actions at Q = 0 bias against good teachers)",
          choices=("experienced", "advantage")),
    Param("first_merge", STRING, "weighted", "the first departing teacher: merged like any other (weighted), "
          "or its tables copied in, Q_g = Q_n and F_g = F_n, as Alg. 1 is written (copy)",
          choices=("weighted", "copy")),
    Param("tables_file", STRING, "", "npz of the global tables, loaded at start and saved on exit ('' = none)"),
    Param("present_weight", STRING, "off", "beyond the paper: off (a present teacher always shapes the policy) or "
          "gate (at each episode start a present teacher whose running w_n, by `weight`, is below 0 stops "
          "shaping it until w_n recovers; where no present teacher is trusted, F_g shapes it)",
          choices=("off", "gate")),
)

# The live learner's own: a session config's learner_node section may carry them (`mtaps session` sets
# wait_for_teachers itself, and adds its own subscribers to wait_for_subscribers).
LEARNER_LIVE = (
    Param("wait_for_teachers", STRING_ARRAY, None,
          "teacher ids whose ARRIVE the learner waits for before it acts (the session sets it)"),
    Param("wait_for_subscribers", INTEGER, 0, "subscribers of /mtaps/learner/status (e.g. a monitor) the learner "
          "waits for before it acts, so that they miss no step; `mtaps session` adds its observer and recorder",
          0, 1000),
    Param("reply_timeout", DOUBLE, 0.5, "seconds (beyond a paced env's tick) without the Transition or Feedback of "
          "a step before the learner asks again (publishes its Action again) or, after 3 tries, skips the feedback",
          0.01, 3600.0),
    Param("max_teachers", INTEGER, 100, "teachers present at once at most: a further ARRIVE is refused and counted",
          1, 100_000),
    Param("save_period", DOUBLE, 5.0, "seconds between saves of tables_file while learning (0: only on merges "
          "and at the end)", 0.0, 86400.0),
    Param("max_feedback_rate", DOUBLE, 10.0, "per teacher: feedback messages a second (and in a burst) on steps "
          "already learned, e.g. a person's keys; more are refused and counted", 0.1, 1e6),
    Param("env_timeout", DOUBLE, 10.0, "seconds the learner waits for a lost env_node to come back before it "
          "merges, saves and exits 1", 0.1, 86400.0),
    Param("marker_period", DOUBLE, 0.5, "seconds between pictures on /mtaps/markers (grid, robot, greedy action, "
          "feedback heat maps), each published only when it changed (0: no markers)", 0.0, 3600.0),
)

HUMAN_TEACHER = (
    Param("teacher_id", STRING, "", "this teacher's id ('' = the node name)"),
    Param("credit_earliest", DOUBLE, 0.2, "credit window: a press is credited to a move drawn at least this "
          "many seconds before it (mtaps_ros/credit.py)", 0.0, 60.0),
    Param("credit_latest", DOUBLE, 1.5, "credit window: ... and at most this many seconds before it", 0.01, 60.0),
)

RECORDER = (
    Param("output", STRING, "", "the bag directory to create, bags/NAME (default bags/mtaps_<date>_<time>)"),
    Param("topic_prefix", STRING, "/mtaps", "record every topic under this namespace"),
    Param("poll_period", DOUBLE, 0.25, "seconds between looks at the ROS graph for new topics", 0.01, 10.0),
    Param("flush_period", DOUBLE, 0.5, "seconds a received message may wait before it is on disk: what a kill -9 "
          "can lose (half of it is the reorder window that puts the bag in receive-time order)", 0.02, 2.0),
    Param("compression", STRING, "none", "chunk compression, as rosbag2's MCAP presets offer",
          choices=("none", "zstd", "lz4")),
)

TEACHER = (
    Param("model", STRING, "perfect", "Section 4 preset", choices=("perfect", "biased", "random", "adversarial")),
    Param("prefer", STRING, "right", "biased: the side of the goals it prefers (of the start column)",
          choices=("left", "right")),
    Param("rows", INTEGER_ARRAY, None, "biased: rows where the bias applies, perfect elsewhere (absent: all)",
          0, 10_000),
    Param("likelihood", DOUBLE, 0.9, "L: probability of giving feedback on a step", 0.0, 1.0, live=True),
    Param("accuracy", DOUBLE, 1.0, "A: probability that a feedback agrees with the teacher's evaluation",
          0.0, 1.0, live=True),
    Param("threshold", STRING, "hard", "T(s): hard at max_a AE - margin, or soft (sigmoid)",
          choices=("hard", "soft")),
    Param("margin", DOUBLE, 0.0, "T(s) = max_a AE(s, a) - margin", 0.0, 1e6),
    Param("temperature", DOUBLE, 0.1, "soft threshold: P(good) = sigmoid((AE - T) / temperature)", 1e-6, 1e6),
    Param("decay", DOUBLE, 1.0, "diminishing returns: p = likelihood * decay ** episode", 0.0, 1.0),
    Param("join_episode", INTEGER, 0, "first episode with this teacher", 0, 1_000_000),
    Param("leave_episode", INTEGER, -1, "first episode without this teacher (-1: never leaves)", -1, 1_000_000),
)

MTAPS = (
    Param("episodes", INTEGER, 40, "episodes of a session or of each experiment trial", 1, 1_000_000),
    Param("trials", INTEGER, 40, "experiment: independent trials per condition", 1, 100_000),
    Param("teachers", STRING_ARRAY, None, "session: the oracle sections to start"),
    Param("conditions", MAPPING, None, "experiment: name -> {teachers: [...], learner overrides}"),
    Param("move_cost_on_terminal", BOOL, False, "experiment: the -0.5 move cost also on the move into a goal "
          "or hole (+0.5 / -1.5 instead of +1 / -1); the live nodes do not read it"),
    Param("people", STRING_ARRAY, None, "session: the ids of the people who may teach (mtaps teach --id ID --key "
          "FILE); with mtaps.teachers, the allow-list"),
)

# Who may teach (docs/security.md): read by env_node and learner_node, the two that admit teacher messages.
AUTH = (
    Param("authentication", BOOL, True, "admit a teacher message only with a valid HMAC-SHA256 tag and a new "
          "sequence number (docs/security.md); false only on a trusted network"),
    Param("keystore", STRING, "", "the directory of the teachers' keys (mtaps keys create); needed while "
          "authentication is on"),
    Param("allowed_teachers", STRING_ARRAY, None, "the teacher ids that may take part; others are refused and "
          "counted (absent: every id with a key in keystore, or any id when authentication is off)"),
)

# The session's nonce, which every tag covers: env_node publishes it in EnvInfo; the learner and the teachers,
# given it, take no EnvInfo with another one (a fake env's).
NONCE = (
    Param("session_nonce", STRING, "", "env_node: the nonce it publishes in EnvInfo ('' = 32 random hex digits); "
          "the others: take only an EnvInfo with it ('' = the first EnvInfo's); mtaps session sets it"),
)

# A teacher's own key: oracle_teacher and human_teacher sign with it.
TEACHER_AUTH = (
    Param("key_file", STRING, "", "this teacher's key file (mtaps keys create); '' = unsigned messages, which "
          "only a session with authentication off admits"),
)

GROUPS = {"shared": SHARED, "env_node": ENV_NODE, "learner_node": LEARNER_NODE, "learner_live": LEARNER_LIVE,
          "teacher": TEACHER, "human_teacher": HUMAN_TEACHER, "recorder": RECORDER, "mtaps": MTAPS,
          "auth": AUTH, "teacher_auth": TEACHER_AUTH, "nonce": NONCE}


def group(name):
    """The parameters of one group by name: {param name: Param}."""
    return {param.name: param for param in GROUPS[name]}


def defaults(name):
    return {param.name: param.default for param in GROUPS[name]}

"""The base of a Python teacher (docs/teacher-protocol.md): subclass TeacherNode and write one method,
`respond(state, action)`, returning +1, -1 or 0 (abstain), or None for no reply at all.

It handles the protocol: the map from /mtaps/env/info (`self.grid`, `self.gamma`, `self.max_moves`, then
`on_map()` and ARRIVE at `join_episode`), the liveliness heartbeat, replying to each Action that names this
teacher with a Feedback naming the same (episode, step, state, action), LEAVE at `leave_episode`, on Ctrl-C
or SIGTERM, and when /mtaps/env/state says FINISHED ("session over", LEAVE, exit 0). While respond() runs,
`self.episode` and `self.step` are those of the Action being judged."""
from rclpy.node import Node

from mtaps_interfaces.msg import Action, EnvInfo, EnvState, Feedback
from mtaps_ros.core.gridworld import MapError, parse_map
from mtaps_ros.nodes import qos, runtime
from mtaps_ros.nodes.admission import MessageSigner
from mtaps_ros.nodes.presence import Presence


class TeacherNode(Node):
    """A teacher whose id is its node name (`-r __node:=ID`). `join_episode` and `leave_episode` (-1: never)
    announce its stay in its ARRIVE, as the learner schedules it."""

    def __init__(self, node_name, join_episode=0, leave_episode=-1):
        super().__init__(node_name)
        self.teacher_id = self.get_name()
        if not qos.is_teacher_id(self.teacher_id):
            raise runtime.BadInput(f"teacher id {runtime.shown(self.teacher_id)!r}: use a letter, then letters, "
                                   "digits and '_'")
        self.join_episode, self.leave_episode = join_episode, leave_episode
        self.grid = self.gamma = self.max_moves = None      # from the first EnvInfo
        self.episode, self.step = join_episode, 0
        self.finished = False
        self.presence = Presence(self, self.teacher_id)
        self.presence.on_deaf = self.leave_deaf
        self.exit_code = 0
        self.use_key("", "")
        self.feedback = qos.publisher(self, Feedback, "feedback")
        qos.subscription(self, EnvInfo, "env_info", self.on_env_info)
        qos.subscription(self, Action, "action", self.on_action)
        qos.subscription(self, EnvState, "env_state", self.on_env_state)

    def use_key(self, key_file, session_nonce):
        """Sign this teacher's Feedback, ARRIVE and LEAVE with the key in `key_file` ('' = unsigned), and take only
        an EnvInfo with `session_nonce` ('' = the first); a subclass calls it with its parameters once declared."""
        self.signer = self.presence.signer = MessageSigner(self.teacher_id, key_file, session_nonce)

    def respond(self, state, action):
        """The feedback on taking `action` in `state`: +1, -1, 0 (abstain) or None (no reply)."""
        raise NotImplementedError

    def on_map(self):
        """Called once the map is known, before the ARRIVE: build what respond() needs from self.grid."""

    def on_env_info(self, msg):
        if self.grid is not None:
            return
        if not self.signer.takes(msg):
            self.get_logger().warning("ignored an EnvInfo with another session nonce: not this session's env")
            return
        try:
            self.grid = parse_map(msg.map_text, name=msg.map_name, source="/mtaps/env/info")
        except MapError as error:
            raise runtime.BadInput(str(error)) from None
        self.gamma, self.max_moves = msg.gamma, msg.max_moves
        self.signer.start(msg)
        self.on_map()
        self.presence.arrive(self.join_episode, self.leave_episode, self.describe())

    def describe(self):
        """The ARRIVE's description: what this teacher is (YAML for the oracles)."""
        return type(self).__name__

    def on_action(self, msg):
        self.presence.heard()
        if self.grid is None or self.finished:
            return
        self.episode = max(self.episode, msg.episode)
        if 0 <= self.leave_episode <= msg.episode:
            self.presence.leave(self.leave_episode, delivered_first=(self.feedback,))
            self.finished = True
            return
        if self.teacher_id not in msg.present_teachers:
            return
        self.step = msg.step
        value = self.respond(msg.state, msg.action)
        if value is None:
            return
        reply = Feedback(teacher_id=self.teacher_id, episode=msg.episode, step=msg.step, state=msg.state,
                         action=msg.action, value=int(value))
        reply.header.stamp = self.get_clock().now().to_msg()
        self.feedback.publish(self.signer.sign("feedback", reply))

    def on_env_state(self, msg):
        self.presence.heard()
        if msg.phase == EnvState.FINISHED and not self.finished:
            self.get_logger().info(f"session over after {msg.episodes} episodes: leaving")
            # the episode that never starts: present to the very end
            self.presence.leave(msg.episodes, delivered_first=(self.feedback,))
            self.finished = True

    def leave_deaf(self):
        """Deaf after a stall (nodes/presence.py): LEAVE (on close) and exit 1, rather than stay unheard."""
        self.finished, self.exit_code = True, 1

    def close(self):
        """Stopped before its leave episode (Ctrl-C, SIGTERM, the session ending): say LEAVE now."""
        self.presence.leave(self.episode, delivered_first=(self.feedback,))

"""oracle_teacher: a simulated teacher (perfect, biased, random, adversarial, or the general Section 4 model)
that judges every Action naming it, from its own seeded random stream, as the headless runner's teacher does.

The teacher id is the node name: `oracle_teacher --ros-args -r __node:=biased_right --params-file FILE`
reads the `biased_right` section of FILE. It announces ARRIVE (with join_episode and leave_episode) once it
has the map from /mtaps/env/info, and sends LEAVE and exits when the session reaches leave_episode, or when
the env says the session is over (EnvState FINISHED)."""
import sys

from rclpy.node import Node

from mtaps_ros import protocol
from mtaps_ros.core import params as table
from mtaps_ros.core.gridworld import MapError, parse_map
from mtaps_ros.core.teachers import TeacherModel, teacher_params
from mtaps_ros.nodes import qos, runtime
from mtaps_ros.nodes.presence import Presence
from mtaps_ros.nodes.streams import StepStream
from mtaps_interfaces.msg import Action, EnvInfo, EnvState, Feedback

PARAMS = table.SHARED + table.TEACHER


class OracleTeacher(Node):
    def __init__(self, source):
        super().__init__("oracle_teacher")
        self.teacher_id = self.get_name()
        if not qos.is_teacher_id(self.teacher_id):
            raise runtime.BadInput(f"teacher id {self.teacher_id!r}: use letters, digits and '_'")
        self.p = runtime.declare(self, PARAMS, source)
        self.teacher = teacher_params(self.p)
        self.model = None               # built from the first EnvInfo
        self.stream = None              # this teacher's random stream, once max_moves is known
        self.episode = self.teacher.join_episode
        self.finished = False
        self.presence = Presence(self, self.teacher_id)
        self.feedback = qos.publisher(self, Feedback, "feedback")
        qos.subscription(self, EnvInfo, "env_info", self.on_env_info)
        qos.subscription(self, Action, "action", self.on_action)
        qos.subscription(self, EnvState, "env_state", self.on_env_state)

    def on_env_info(self, msg):
        if self.model is not None:
            return
        try:
            grid = parse_map(msg.map_text, name=msg.map_name, source="/mtaps/env/info")
        except MapError as error:
            raise runtime.BadInput(str(error)) from None
        self.model = TeacherModel(self.teacher, grid, msg.gamma)
        self.stream = StepStream(self.p["seed"], self.p["trial"], self.teacher_id, msg.max_moves)
        self.presence.arrive(self.teacher.join_episode, self.teacher.leave_episode, self.model.describe())

    def on_env_state(self, msg):
        """Follow the env's episode; at FINISHED the session is over: LEAVE (after its last episode) and exit."""
        if msg.phase == protocol.FINISHED:
            self.episode = max(self.episode, msg.episodes)
            self.get_logger().info("session over: leaving")
            self.finished = True
        else:
            self.episode = max(self.episode, msg.episode)

    def leaves_at(self, episode):
        return 0 <= self.teacher.leave_episode <= episode

    def on_action(self, msg):
        if self.model is None or self.finished:
            return
        self.episode = max(self.episode, msg.episode)
        if self.leaves_at(msg.episode):
            self.presence.leave(self.teacher.leave_episode)
            self.finished = True
            return
        if self.teacher_id not in msg.present_teachers:
            return
        value = int(self.model.respond([msg.state], [msg.action], msg.episode,
                                       self.stream.row(msg.episode, msg.step)[None])[0])
        reply = Feedback(teacher_id=self.teacher_id, episode=msg.episode, step=msg.step, state=msg.state,
                         action=msg.action, value=value)
        reply.header.stamp = self.get_clock().now().to_msg()
        self.feedback.publish(reply)

    def close(self):
        """Stopped before its leave episode (Ctrl-C, SIGTERM, the session ending): say LEAVE now."""
        self.presence.leave(self.episode)


def main(argv=None):
    return runtime.run("oracle_teacher", __doc__, PARAMS, lambda options, source: OracleTeacher(source), argv)


if __name__ == "__main__":
    sys.exit(main())

"""oracle_teacher: a simulated teacher (perfect, biased, random, adversarial, or the general Section 4 model)
that judges every Action naming it, from its own seeded random stream, as the headless runner's teacher does.

The teacher id is the node name: `oracle_teacher --ros-args -r __node:=biased_right --params-file FILE`
reads the `biased_right` section of FILE. It announces ARRIVE (with join_episode and leave_episode) once it
has the map from /mtaps/env/info, and sends LEAVE and exits when the session reaches leave_episode or ends.
likelihood and accuracy can be set while it runs (`ros2 param set`). With `key_file` it signs its Feedback,
ARRIVE and LEAVE (docs/security.md); `mtaps session` gives it one."""
import sys
from dataclasses import replace

from mtaps_ros import protocol
from mtaps_ros.core import params as table
from mtaps_ros.core.teachers import TeacherModel, teacher_params
from mtaps_ros.nodes import runtime
from mtaps_ros.nodes.streams import StepStream
from mtaps_ros.nodes.teacher import TeacherNode

PARAMS = table.SHARED + table.TEACHER + table.TEACHER_AUTH + table.NONCE


class OracleTeacher(TeacherNode):
    def __init__(self, source):
        super().__init__("oracle_teacher")
        self.p = runtime.declare(self, PARAMS, source, self.on_parameters_set)
        self.use_key(self.p["key_file"], self.p["session_nonce"])
        self.teacher = teacher_params(self.p)
        self.join_episode, self.leave_episode = self.teacher.join_episode, self.teacher.leave_episode
        self.episode = self.join_episode
        self.model = None               # built once the map is known
        self.stream = None              # this teacher's random stream, once max_moves is known

    def on_map(self):
        self.model = TeacherModel(self.teacher, self.grid, self.gamma)
        self.stream = StepStream(self.p["seed"], self.p["trial"], self.teacher_id, self.max_moves)

    def describe(self):
        return self.model.describe()

    def respond(self, state, action):
        uniforms = self.stream.row(self.episode, self.step)[None]
        return self.model.respond([state], [action], self.episode, uniforms)[0]

    def on_parameters_set(self, changed):
        """likelihood and accuracy set at run time: the model answers the next Action with them."""
        self.teacher = replace(self.teacher, **changed)
        if self.model is not None:
            self.model = TeacherModel(self.teacher, self.grid, self.gamma)


def main(argv=None):
    return runtime.run("oracle_teacher", __doc__, PARAMS, lambda options, source: OracleTeacher(source), argv)


if __name__ == "__main__":
    sys.exit(main())

"""A teacher written as docs/teacher-protocol.md tells teacher authors to: one respond() method."""
import sys

from mtaps_ros.nodes import runtime
from mtaps_ros.nodes.teacher import TeacherNode


class Cheering(TeacherNode):
    def respond(self, state, action):
        return 1 if action == 1 else 0       # likes moving right, says nothing otherwise


if __name__ == "__main__":
    sys.exit(runtime.run("cheering", __doc__, (), lambda options, source: Cheering("cheering")))

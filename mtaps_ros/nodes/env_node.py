"""env_node: the grid world as a ROS node. It publishes the map (EnvInfo), applies the learner's actions and
publishes each Transition, resetting episodes at a goal, a hole or max_moves. After `episodes` episodes it
stops stepping.

Modes: lockstep steps once the present teachers' Feedback on the action came (or feedback_timeout passed),
so that a seeded session is deterministic; paced applies one action a tick at `rate` Hz, a pace a person
can follow, with whatever feedback came by then."""
import sys
import time

from rclpy.node import Node

from mtaps_ros.core import params as table
from mtaps_ros.core.config import resolve_map
from mtaps_ros.core.gridworld import MapError, load_map, true_q
from mtaps_ros.nodes import qos, runtime
from mtaps_interfaces.msg import Action, EnvInfo, EnvState, Feedback, Transition

PARAMS = table.SHARED + table.ENV_NODE
TIMEOUT_CHECK_PERIOD_S = 0.01


class EnvNode(Node):
    def __init__(self, source):
        super().__init__("env_node")
        self.p = runtime.declare(self, PARAMS, source, self.on_parameters_set)
        relative_to = source if source.endswith((".yaml", ".yml")) else None
        try:
            self.grid = load_map(resolve_map(self.p["map"], relative_to))
        except MapError as error:
            raise runtime.BadInput(f"{source}: map: {error}") from None
        self.episode, self.step, self.state = 0, 0, self.grid.start
        self.pending = None           # the Action waiting to be applied
        self.deadline = None          # lockstep: when to stop waiting for feedback
        self.feedback_seen = {}       # (episode, step) -> set of teacher ids that answered
        self.finished = False         # the node keeps serving; `finished` would end its spin loop
        self.stepping_done = False
        self.episode_reward = 0.0
        self.transitions = qos.publisher(self, Transition, "transition")
        self.info = qos.publisher(self, EnvInfo, "env_info")
        self.env_state = qos.publisher(self, EnvState, "env_state")
        qos.subscription(self, Action, "action", self.on_action)
        qos.subscription(self, Feedback, "feedback", self.on_feedback)
        lockstep = self.p["mode"] == "lockstep"
        self.tick = self.create_timer(TIMEOUT_CHECK_PERIOD_S if lockstep else 1.0 / self.p["rate"],
                                      self.on_timeout_check if lockstep else self.on_tick)
        self.publish_info()
        self.publish_state()

    def on_parameters_set(self, changed):
        """rate and feedback_timeout set at run time (runtime.LiveParameters): the next tick, the next wait."""
        self.p.update(changed)
        if "rate" in changed and self.p["mode"] == "paced":
            self.tick.timer_period_ns = round(1e9 / self.p["rate"])

    def publish_info(self):
        grid, gamma = self.grid, self.p["gamma"]
        msg = EnvInfo(map_name=grid.name, map_text=grid.text, rows=grid.rows, cols=grid.cols,
                      num_actions=grid.num_actions, start_state=grid.start, max_moves=self.p["max_moves"],
                      gamma=gamma, true_q=true_q(grid, gamma).ravel().tolist())
        msg.header.stamp = self.get_clock().now().to_msg()
        self.info.publish(msg)

    def on_action(self, msg):
        expected = (self.episode, self.step, self.state)
        if self.stepping_done or (msg.episode, msg.step, msg.state) != expected or msg.action >= self.grid.num_actions:
            self.get_logger().warn(f"ignored action {msg.action} for (episode, step, state) = "
                                   f"{(msg.episode, msg.step, msg.state)}; expected {expected}"
                                   + (" (all episodes done)" if self.stepping_done else ""))
            return
        self.pending = msg
        self.deadline = time.monotonic() + self.p["feedback_timeout"]
        if self.p["mode"] == "lockstep":
            self.step_if_answered()

    def on_feedback(self, msg):
        self.feedback_seen.setdefault((msg.episode, msg.step), set()).add(msg.teacher_id)
        if self.p["mode"] == "lockstep":
            self.step_if_answered()

    def answered(self):
        """The present teachers, in the learner's order, whose feedback on the pending action came."""
        seen = self.feedback_seen.get((self.episode, self.step), set())
        return [teacher for teacher in self.pending.present_teachers if teacher in seen]

    def step_if_answered(self):
        if self.pending is not None and len(self.answered()) == len(self.pending.present_teachers):
            self.apply_pending()

    def on_timeout_check(self):
        if self.pending is not None and time.monotonic() >= self.deadline:
            missing = sorted(set(self.pending.present_teachers) - set(self.answered()))
            self.get_logger().warn(f"no feedback from {missing} within {self.p['feedback_timeout']} s: stepping")
            self.apply_pending()

    def on_tick(self):
        if self.pending is not None:
            self.apply_pending()

    def apply_pending(self):
        action, grid = self.pending.action, self.grid
        next_state = int(grid.next_state[self.state, action])
        done = bool(grid.terminal[next_state])
        truncated = not done and self.step + 1 >= self.p["max_moves"]
        msg = Transition(episode=self.episode, step=self.step, state=self.state, action=action,
                         reward=float(grid.reward[self.state, action]), next_state=next_state, done=done,
                         truncated=truncated, feedback_from=self.answered())
        msg.header.stamp = self.get_clock().now().to_msg()
        self.feedback_seen.pop((self.episode, self.step), None)
        self.pending = None
        self.episode_reward += msg.reward
        if done or truncated:
            self.stepping_done = self.episode + 1 >= self.p["episodes"]
            if not self.stepping_done:
                self.episode, self.step, self.state, self.episode_reward = self.episode + 1, 0, grid.start, 0.0
            self.feedback_seen = {key: ids for key, ids in self.feedback_seen.items() if key[0] >= self.episode}
        else:
            self.step, self.state = self.step + 1, next_state
        self.transitions.publish(msg)
        self.publish_state()
        if self.stepping_done:
            self.get_logger().info(f"all {self.p['episodes']} episodes done: no more steps")

    def publish_state(self):
        """EnvState: where the session is, for late joiners; FINISHED (with the last episode) at its end."""
        msg = EnvState(phase=EnvState.FINISHED if self.stepping_done else EnvState.RUNNING, episode=self.episode,
                       step=self.step, state=self.state, episodes=self.p["episodes"],
                       episode_reward=self.episode_reward,
                       step_period=0.0 if self.p["mode"] == "lockstep" else 1.0 / self.p["rate"])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.env_state.publish(msg)

    def close(self):
        """Nothing to save: the env holds no learned state."""


def main(argv=None):
    return runtime.run("env_node", __doc__, PARAMS, lambda options, source: EnvNode(source), argv)


if __name__ == "__main__":
    sys.exit(main())

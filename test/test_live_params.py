"""`ros2 param` against running nodes, through the same parameter services it calls (test/scripts/param_client.py):
a start-only parameter is refused with a reason, a live one is checked like a config value, takes effect from
the next step, and is recorded in the session's bag on /mtaps/parameter_changes."""
import json
import signal
import statistics
import subprocess

from conftest import EXE_DIR, ROOT, VENV, wait_for
from mtaps_ros.bag.reader import BagReader
from mtaps_ros.core.experiment import LEARNER_STREAM
from mtaps_ros.nodes.streams import StepStream
from helpers.ros_observer import observing

CLIENT = ROOT / "test" / "scripts" / "param_client.py"


def param_calls(ros_env, *calls):
    """The results of `calls` ([operation, node, name, value text]), made as `ros2 param` makes them."""
    done = subprocess.run([VENV / "bin" / "python", CLIENT, json.dumps(calls)], env=ros_env, capture_output=True,
                          text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert done.returncode == 0, done.stdout + done.stderr
    return json.loads(done.stdout.splitlines()[-1])


def test_start_only_parameters_refuse_a_set_and_live_ones_check_it(ros_env, processes):
    processes.node("env_node", "--ros-args", "-p", "mode:=paced", "-p", "rate:=2.0", "-p", "authentication:=false")
    mode, low, text, good, got, rate_described, mode_described = param_calls(
        ros_env, ["set", "env_node", "mode", "lockstep"], ["set", "env_node", "rate", "0.0"],
        ["set", "env_node", "rate", "fast"], ["set", "env_node", "rate", "5"], ["get", "env_node", "rate"],
        ["describe", "env_node", "rate"], ["describe", "env_node", "mode"])
    assert not mode["successful"] and "read-only" in mode["reason"]
    assert not low["successful"] and "rate" in low["reason"]
    assert not text["successful"] and "fast" in text["reason"] and "[0.01, 1000.0]" in text["reason"]
    assert good["successful"] and got["value"] == 5
    assert not rate_described["read_only"] and mode_described["read_only"]
    (mode_after,) = param_calls(ros_env, ["get", "env_node", "mode"])
    assert mode_after["value"] == "paced"


def test_live_changes_take_effect_from_the_next_step_and_are_recorded(tmp_path, ros_env):
    config = tmp_path / "live.yaml"
    config.write_text("""
/**:
  ros__parameters: {map: env_a, seed: 3, trial: 0, gamma: 0.9, max_moves: 40}
env_node:
  ros__parameters: {mode: paced, rate: 100.0}
learner_node:
  ros__parameters: {theta: 0.0, tau: 0.1}
judge:
  ros__parameters: {model: perfect, likelihood: 1.0, accuracy: 1.0}
mtaps:
  ros__parameters: {episodes: 100000, teachers: [judge]}
""")
    bag = tmp_path / "bag"
    session = subprocess.Popen([VENV / "bin" / "mtaps", "session", config, "--record", bag], env=ros_env,
                               stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        with observing(ros_env, tmp_path) as seen:
            wait_for(lambda: len(seen.transitions) >= 20, 60, message="20 steps at the start rate")
            refused, theta, likelihood = param_calls(
                ros_env, ["set", "learner_node", "algorithm", "plain"], ["set", "learner_node", "theta", "1.0"],
                ["set", "judge", "likelihood", "0.0"])
            assert not refused["successful"] and "read-only" in refused["reason"]
            assert theta["successful"] and likelihood["successful"]
            count = len(seen.transitions)
            wait_for(lambda: len(seen.transitions) >= count + 30, 60, message="30 steps with the new values")
            (rate,) = param_calls(ros_env, ["set", "env_node", "rate", "4.0"])
            assert rate["successful"]
            count = len(seen.transitions)
            wait_for(lambda: len(seen.transitions) >= count + 5, 60, message="5 steps at 4 Hz")
        session.send_signal(signal.SIGINT)
        session.communicate(timeout=60)
    finally:
        if session.poll() is None:
            session.kill()
            session.wait()

    messages = list(BagReader(bag).messages())
    changes = [m.message for m in messages if m.topic == "/mtaps/parameter_changes"]
    changed = {(c.node, p.name): (p.value.double_value, c.stamp.sec + c.stamp.nanosec * 1e-9)
               for c in changes for p in c.changed_parameters}
    assert set(changed) == {("/learner_node", "theta"), ("/judge", "likelihood"), ("/env_node", "rate")}
    assert [changed[key][0] for key in sorted(changed)] == [4.0, 0.0, 1.0]  # env rate, judge, learner theta

    def stamp(message):
        return message.header.stamp.sec + message.header.stamp.nanosec * 1e-9

    transitions = [m.message for m in messages if m.topic == "/mtaps/transition"]
    feedback = [m.message for m in messages if m.topic == "/mtaps/feedback"]
    stream = StepStream(3, 0, LEARNER_STREAM, 40)

    def uniform_pick(t):
        return min(int(stream.row(t.episode, t.step)[1] * 4), 3)

    # theta 1.0: every action is the uniform pick of the step's random numbers, from the step after the set
    # on (the step in flight was chosen before it); before it, with theta 0, the learner did not pick so.
    theta_at = changed[("/learner_node", "theta")][1]
    before = [t for t in transitions if stamp(t) < theta_at]
    after = [t for t in transitions if stamp(t) >= theta_at][1:]
    assert len(after) >= 20 and all(t.action == uniform_pick(t) for t in after)
    assert any(t.action != uniform_pick(t) for t in before)
    # likelihood 0: the judge still answers every Action, always abstaining; before, it always judged.
    likelihood_at = changed[("/judge", "likelihood")][1]
    assert feedback and all(f.value != 0 for f in feedback if stamp(f) < likelihood_at)
    late = [f for f in feedback if stamp(f) >= likelihood_at]
    assert len(late) >= 20 and all(f.value == 0 for f in late)
    # rate 4 Hz after 100 Hz: the ticks after the change keep a 1/4 s schedule. One late tick makes the gap
    # after it shorter, so the mean gap is what a timer cannot beat.
    rate_at = changed[("/env_node", "rate")][1]
    fast = [stamp(t) for t in transitions if stamp(t) < rate_at]
    slow = [stamp(t) for t in transitions if stamp(t) >= rate_at][1:]
    assert statistics.median(b - a for a, b in zip(fast, fast[1:])) < 0.1
    assert len(slow) >= 3 and (slow[-1] - slow[0]) / (len(slow) - 1) >= 0.2

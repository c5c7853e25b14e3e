"""The experimenter's view: mtaps_ros/cli/watch.py's Progress from messages (in process), `mtaps session`
showing it for a paced session (real processes), and the session summary crediting people."""
import subprocess
import sys

from conftest import VENV
from mtaps_ros.cli.watch import Progress
from mtaps_ros.cli.session import SessionLog

PACED = """
/**:
  ros__parameters: {map: env_a, seed: 0, trial: 0, gamma: 0.9, max_moves: 40}
env_node:
  ros__parameters: {mode: paced, rate: 8.0}
learner_node:
  ros__parameters: {algorithm: dm_taps, tau: 0.1, theta: 0.1}
perfect:
  ros__parameters: {model: perfect, likelihood: 1.0}
mtaps:
  ros__parameters: {episodes: 6, teachers: [perfect]}
"""


def state(episode, step, phase=0):
    return {"phase": phase, "episode": episode, "step": step, "episodes": 10, "episode_reward": -1.0,
            "step_period": 0.5}


def test_progress_counts_undo_and_late_presses_and_warns():
    progress = Progress(started=0.0)
    progress.on_event({"teacher_id": "alice", "kind": 0, "episode": 2, "description": "human"}, 1.0)
    for t, step in ((1.0, 0), (1.5, 1), (2.0, 2)):
        progress.on_state(state(2, step), t)
    progress.on_feedback({"teacher_id": "alice", "value": 1, "moves_late": 1}, 2.1)
    progress.on_feedback({"teacher_id": "alice", "value": -1, "moves_late": 0}, 2.2)
    progress.on_feedback({"teacher_id": "alice", "value": -1, "moves_late": 1, "retraction": True}, 2.3)
    progress.on_status((1, 0, 0), 2.4)
    lines = progress.take_lines(2.5)
    assert lines[0] == "[    1.0 s] alice (human) joined at episode 2"
    assert "warning: the learner rejected input: feedback 1" in lines[1]
    assert lines[-1] == ("[    2.5 s] episode 2/10 step 2 running, 2.0 steps/s, episode reward -1.0 | "
                         "alice (human) +0 -1 undone 1, 1 late | rejected 1")
    assert "warning: no step for 2.5 s" in progress.take_lines(4.5)[0]      # 4 periods of 0.5 s
    progress.on_event({"teacher_id": "alice", "kind": 2, "episode": 3, "description": ""}, 5.0)
    progress.on_state(state(9, 3, phase=2), 5.0)
    lines = progress.take_lines(5.0)
    assert "alice was LOST" in lines[0] and "warning: alice was lost" in lines[1]
    assert "the session is over" in lines[2] and "| no teacher |" in lines[-1]


def test_progress_tells_a_session_waiting_to_start_paused_and_resumed_and_a_pause_is_no_stall():
    progress = Progress(started=0.0)
    progress.on_state(state(0, 0, phase=1), 1.0)
    assert "the session is paused: `mtaps pace start`" in progress.take_lines(1.0)[0]
    progress.on_state(state(0, 0), 2.0)
    progress.on_state(state(0, 1), 2.5)
    progress.on_state(state(0, 1, phase=1), 3.0)
    lines = progress.take_lines(9.0)            # paused 6 s: 12 step periods, and no stall warning
    assert lines[:2] == ["[    2.0 s] the session is running at episode 0 step 0",
                         "[    3.0 s] the session is paused at episode 0 step 1"]
    assert len(lines) == 3 and " paused, " in lines[-1]
    progress.on_state(state(0, 1), 9.0)         # resumed at the same step: not a stall either
    lines = progress.take_lines(9.5)
    assert lines[0] == "[    9.0 s] the session is running at episode 0 step 1" and len(lines) == 2
    assert "warning: no step for 2.5 s" in progress.take_lines(11.5)[0]


def test_summary_credits_people_in_the_teachers_column():
    log = SessionLog(episodes=2)
    for episode in (0, 1):
        log.add_transition({"episode": episode, "step": 0, "state": 2, "action": 1, "reward": 1.0,
                            "next_state": 3, "done": True, "truncated": False, "feedback_from": []}, episode)
    log.feedback.append({"teacher_id": "alice", "episode": 1, "step": 0, "state": 2, "action": 1, "value": -1})
    rows = log.summary(1.0).splitlines()
    assert rows[3].split() == ["0", "1", "1.0", "-"] and rows[4].split() == ["1", "1", "1.0", "alice"]


def test_a_paced_session_shows_its_progress(tmp_path, ros_env):
    config = tmp_path / "paced.yaml"
    config.write_text(PACED)
    done = subprocess.run([VENV / "bin" / "mtaps", "session", config, "--timeout", "120"], env=ros_env,
                          capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stdout + done.stderr
    progress = [line for line in done.stderr.splitlines() if " steps/s, episode reward " in line]
    assert progress and any("perfect (oracle) +" in line for line in progress), done.stderr
    assert "perfect (oracle) joined at episode 0" in done.stderr


def test_mtaps_pace_says_why_it_could_not(ros_env, processes, tmp_path):
    """No env on the domain: exit 1 after --wait, one line; a lockstep session does not pause; bad input: 2."""
    def pace(*args):
        done = subprocess.run([VENV / "bin" / "mtaps", "pace", *args], env=ros_env, capture_output=True,
                              text=True, timeout=60)
        return done.returncode, done.stderr.strip()
    code, said = pace("pause", "--wait", "1")
    assert code == 1 and said == "mtaps pace: no env_node on this ROS_DOMAIN_ID heard pause within 1 s"
    assert pace("pause", "--wait", "0")[0] == 2 and pace("stop")[0] == 2
    config = tmp_path / "lockstep.yaml"
    config.write_text(PACED.replace("mode: paced, rate: 8.0", "mode: lockstep"))
    processes.node("env_node", "--ros-args", "--params-file", config, "-p", "authentication:=false")
    code, said = pace("pause", "--wait", "20")
    assert code == 1 and "the session is lockstep" in said and "Traceback" not in said

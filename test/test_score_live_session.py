"""One scorer serves both: a live lockstep session (`mtaps session --record`, real nodes over real DDS)
scores exactly as its headless twin (the same config, trial and seed through the runner's --record)."""
import yaml

from helpers.headless_bags import MTAPS, ROOT, record
from mtaps_ros.bag.score import score_bags

DEMO = ROOT / "config" / "sessions" / "demo.yaml"


def headless_twin(path):
    """The demo session as an experiment config: one condition with the session's learner and teachers."""
    document = yaml.safe_load(DEMO.read_text())
    session = document["mtaps"]["ros__parameters"]
    algorithm = document["learner_node"]["ros__parameters"]["algorithm"]
    session.update(trials=1, conditions={"live": {"algorithm": algorithm, "teachers": session["teachers"]}})
    path.write_text(yaml.safe_dump(document))
    return path


def test_a_live_session_scores_as_its_headless_twin(processes, tmp_path):
    live_bag = tmp_path / "live"
    session = processes.start(MTAPS, "session", DEMO, "--record", live_bag, name="session")
    assert session.wait(180) == 0, session.log_path.read_text()
    record(headless_twin(tmp_path / "twin.yaml"), tmp_path / "twin")
    live, twin = (score_bags([path])["bags"][0] for path in (live_bag, tmp_path / "twin" / "live" / "trial_000"))
    assert not live["truncated"] and live["episodes"] == twin["episodes"] > 0
    for key in ("episode_reward", "episode_steps", "q_difference", "switches"):
        assert live[key] == twin[key], key
    assert set(live["teachers"]) == set(twin["teachers"])
    for teacher, stats in twin["teachers"].items():
        for key in ("feedback_count", "positive", "negative", "steps_present", "rate", "agreement"):
            assert live["teachers"][teacher][key] == stats[key], (teacher, key)
    # the first teacher left during the run in both; the live session also merges the last one when it ends
    first = next(iter(twin["teachers"]))
    assert live["teachers"][first]["w_n"] == twin["teachers"][first]["w_n"] is not None

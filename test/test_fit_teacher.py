"""`mtaps fit-teacher`: bags made by known oracles (headless runner), fitted, give back the oracles'
parameters within sampling error (the fit's own standard errors), and the YAML it writes is a params file
that oracle_teacher runs as it is (over real DDS, checked through the recorder's bag)."""

import numpy as np
import pytest
import yaml

from conftest import wait_for
from helpers.headless_bags import MTAPS, mtaps, record
from mtaps_ros.bag.reader import BagReader
from mtaps_ros.bag.writer import BagWriter
from mtaps_ros.bag.fit_teacher import fit_session
from mtaps_ros.bag.score import grid_of
from mtaps_ros.bag.session import load_session
from mtaps_ros.core.config import validate_section
from mtaps_ros.core.teachers import MODEL_KEYS, TeacherModel, teacher_params

# Known oracles, each alone with a learner that explores (theta .3) so that every kind of action is judged.
ORACLES = {
    "biased": {"map": "env_b", "episodes": 120,
               "teacher": {"model": "biased", "prefer": "right", "rows": [0, 1], "likelihood": 0.7, "accuracy": 0.85}},
    "decaying": {"map": "env_a", "episodes": 200,
                 "teacher": {"model": "perfect", "likelihood": 0.9, "accuracy": 0.9, "decay": 0.98}},
    "adversary": {"map": "env_b", "episodes": 40,
                  "teacher": {"model": "adversarial", "likelihood": 0.5, "accuracy": 0.8}},
    "random": {"map": "env_a", "episodes": 100, "teacher": {"model": "random", "likelihood": 0.6}},
    "soft": {"map": "env_b", "episodes": 100,
             "teacher": {"model": "perfect", "likelihood": 0.8, "accuracy": 1.0, "threshold": "soft", "margin": 0.2,
                         "temperature": 0.1}},
}


def oracle_config(path, name, spec):
    """An experiment config with one condition: the oracle `name` teaching a plain learner from episode 0."""
    path.write_text(yaml.safe_dump({
        "/**": {"ros__parameters": {"map": spec["map"], "seed": 11, "gamma": 0.9, "max_moves": 40}},
        "learner_node": {"ros__parameters": {"algorithm": "plain", "tau": 0.5, "theta": 0.3}},
        name: {"ros__parameters": spec["teacher"]},
        "mtaps": {"ros__parameters": {"episodes": spec["episodes"], "trials": 1,
                                      "conditions": {"taught": {"algorithm": "plain", "teachers": [name]}}}},
    }))
    return path


@pytest.fixture(scope="module")
def oracle_bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("oracles")
    for name, spec in ORACLES.items():
        record(oracle_config(root / f"{name}.yaml", name, spec), root / name)
    return {name: root / name / "taught" / "trial_000" for name in ORACLES}


def within_sampling_error(fitted, known, counts):
    """Each group's fitted probability is within 3 binomial standard errors (+0.02 of grid) of the known one."""
    for f, p, n in zip(fitted, known, counts):
        assert abs(f - p) <= 3 * np.sqrt(p * (1 - p) / n) + 0.02, (f, p, n)


@pytest.mark.parametrize("name", list(ORACLES))
def test_a_known_oracle_is_recovered_within_sampling_error(oracle_bags, name):
    truth = teacher_params(ORACLES[name]["teacher"])
    session = load_session(oracle_bags[name])
    params, report = fit_session(session, name)
    assert (params.model, params.threshold) == (truth.model, truth.threshold)
    if params.model == "biased":
        assert (params.prefer, params.rows) == (truth.prefer, truth.rows)
    assert report["judged"] > 100 and report["steps_present"] > report["judged"]
    errors = report["standard_errors"]
    assert (errors["decay"] is None) == (truth.decay == 1.0)
    if truth.decay == 1.0 and truth.threshold == "hard":   # the textbook binomial case: the parameters themselves
        for key in ("likelihood",) if truth.model == "random" else ("likelihood", "accuracy"):  # A: moot
            assert abs(getattr(params, key) - getattr(truth, key)) <= 3 * errors[key] + 1e-4, key
    # Where parameters trade off (likelihood with decay, margin with temperature), what must come back is
    # the behaviour: the chance of feedback per stretch of episodes...
    grid, gamma = grid_of(session), session.env_info.gamma
    fitted_model, known_model = TeacherModel(params, grid, gamma), TeacherModel(truth, grid, gamma)
    episodes = np.array([t.episode for t in session.transitions])
    stretches = np.array_split(np.unique(episodes), 5)
    counts = [np.isin(episodes, stretch).sum() for stretch in stretches]
    within_sampling_error(*([np.average([model.feedback_probability(e) for e in episodes[np.isin(episodes, stretch)]])
                             for stretch in stretches] for model in (fitted_model, known_model)), counts)
    # ... and P(+1 | s, a), over the judged steps grouped by the known oracle's P(+1)
    judged = [(f.state, f.action) for f in session.feedback if f.teacher_id == name and f.value != 0]
    states, actions = np.array(judged).T
    known = known_model.positive_probability[states, actions]
    fitted = fitted_model.positive_probability[states, actions]
    groups = [np.isclose(known, value, atol=0.005) for value in np.unique(known.round(2))]
    groups = [group for group in groups if group.sum() >= 30]
    assert groups
    within_sampling_error([fitted[g].mean() for g in groups], [known[g].mean() for g in groups],
                          [g.sum() for g in groups])


def test_cli_writes_a_teacher_params_file(oracle_bags, tmp_path):
    out = tmp_path / "clone.yaml"
    done = mtaps("fit-teacher", oracle_bags["biased"], "--teacher", "biased", "--out", out, "--name", "clone")
    text = out.read_text()
    assert text.startswith("# Fitted by `mtaps fit-teacher`") and "p(AE) curve" in text
    document = yaml.safe_load(text)
    assert list(document) == ["clone"]
    values = validate_section("teacher", document["clone"]["ros__parameters"], str(out))   # the nodes' rules
    params = teacher_params(values)
    assert (params.model, params.prefer, params.rows) == ("biased", "right", (0, 1))
    assert all(value not in (None, []) for value in document["clone"]["ros__parameters"].values())
    assert f"wrote {out}" in done.stdout


def test_unknown_teacher_is_a_clear_error(oracle_bags, tmp_path):
    done = mtaps("fit-teacher", oracle_bags["soft"], "--teacher", "nobody", "--out", tmp_path / "x.yaml", check=False)
    assert done.returncode == 2
    assert "nobody" in done.stderr and "soft" in done.stderr and "Traceback" not in done.stderr


def test_oracle_teacher_runs_the_fitted_file_as_it_is(oracle_bags, processes, tmp_path):
    """The clone over real DDS: oracle_teacher started with the fitted file, given the recorded EnvInfo by
    `mtaps play`, announces itself (ARRIVE, recorded by the recorder) with exactly the fitted model."""
    clone = tmp_path / "clone.yaml"
    mtaps("fit-teacher", oracle_bags["biased"], "--teacher", "biased", "--out", clone, "--name", "clone")
    fitted = yaml.safe_load(clone.read_text())["clone"]["ros__parameters"]
    bag = tmp_path / "live"
    recorder = processes.node("recorder", "--ros-args", "-p", f"output:={bag}", "-p", "poll_period:=0.1")
    teacher = processes.node("oracle_teacher", "--ros-args", "-r", "__node:=clone", "--params-file", clone)
    wait_for(lambda: "recording /mtaps/teachers/clone/alive" in recorder.log_path.read_text(), 30,
             message="the recorder to see the clone's heartbeat")
    # slowed down so that the player, and with it its transient_local EnvInfo, outlives discovery
    processes.start(MTAPS, "play", oracle_bags["biased"], "--topics", "/mtaps/env/info", "/mtaps/learner/status",
                    "--rate", "0.005", name="play")

    def arrivals():
        if not (bag / f"{bag.name}_0.mcap").exists():
            return []
        return [m.message for m in BagReader(bag).messages(["/mtaps/teacher_events"])
                if m.message.teacher_id == "clone" and m.message.kind == 0]
    (arrive,) = wait_for(arrivals, 30, message="the clone's ARRIVE in the recorded bag")
    assert teacher.poll() is None, teacher.log_path.read_text()
    described = yaml.safe_load(arrive.description)
    assert {key: described[key] for key in fitted if key in MODEL_KEYS} == \
        {key: value for key, value in fitted.items() if key in MODEL_KEYS}
    assert arrive.episode == fitted["join_episode"]


def test_a_bag_with_feedback_but_no_steps_is_a_clear_error(oracle_bags, tmp_path):
    """Only the EnvInfo and the Feedback of a recorded teacher: no steps to measure its likelihood against."""
    cut = tmp_path / "feedback_only"
    source = BagReader(oracle_bags["soft"])
    with BagWriter(cut) as bag:
        for topic, record in source.topics().items():
            bag.add_topic(topic, record.type_name)
        for message in source.messages(["/mtaps/env/info", "/mtaps/feedback"], raw=True):
            bag.write(message.topic, message.message, message.log_time_ns)
    done = mtaps("fit-teacher", cut, "--teacher", "soft", "--out", tmp_path / "x.yaml", check=False)
    assert done.returncode == 2 and str(cut) in done.stderr and "no Transition" in done.stderr
    assert "Traceback" not in done.stderr

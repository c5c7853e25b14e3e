"""`mtaps compare`: a run of `mtaps experiment --record`, compared, gives the numbers of its summary.json;
single bags and directories of bags become lines of a sessions panel."""
import json

import pytest
import yaml

from helpers.headless_bags import SMOKE, mtaps
from mtaps_ros.bag.score import score_bags


@pytest.fixture(scope="module")
def experiment(tmp_path_factory):
    root = tmp_path_factory.mktemp("experiment")
    mtaps("experiment", SMOKE, "--out", root / "out", "--record", root / "fig", "--quiet", "--seed", "7")
    return root


def test_compare_of_a_recorded_run_equals_its_summary(experiment, tmp_path):
    done = mtaps("compare", experiment / "fig", "--out", tmp_path)
    summary = json.loads((experiment / "out" / "summary.json").read_text())
    panel = json.loads((tmp_path / "compare.json").read_text())["panels"]["fig"]
    assert panel["switch_episode"] == summary["config"]["switch_episode"]
    assert panel["switch_window"] == summary["config"]["switch_window"]
    assert set(panel["conditions"]) == set(summary["conditions"]) == {"naive", "single", "dm_taps"}
    for name, expected in summary["conditions"].items():
        compared = panel["conditions"][name]
        assert compared["trials"] == summary["config"]["trials"]
        for key, value in expected.items():
            assert compared[key] == pytest.approx(value, rel=1e-12, abs=1e-15), (name, key)
    curves = (tmp_path / "curves.csv").read_text().splitlines()
    assert len(curves) == 1 + 3 * summary["config"]["episodes"]
    assert (tmp_path / "figure.png").read_bytes()[:4] == b"\x89PNG"
    assert "fig/dm_taps" in done.stdout


def test_bags_and_directories_of_bags_are_session_lines(experiment, tmp_path):
    one_bag = experiment / "fig" / "single" / "trial_000"
    mtaps("compare", one_bag, experiment / "fig" / "naive", "--out", tmp_path)
    panels = json.loads((tmp_path / "compare.json").read_text())["panels"]
    assert list(panels) == ["sessions"]
    lines = panels["sessions"]["conditions"]
    assert set(lines) == {"single/trial_000", "naive"} and lines["naive"]["trials"] == 4
    score = score_bags([one_bag])["bags"][0]
    assert lines["single/trial_000"]["final_q_diff_mean"] == score["final_q_difference"]
    assert lines["single/trial_000"]["cumulative_reward_mean"] == score["total_reward"]
    assert lines["single/trial_000"]["final_q_diff_std"] == 0.0


def test_same_named_bags_stay_apart(experiment, tmp_path):
    bags = [experiment / "fig" / condition / "trial_000" for condition in ("dm_taps", "naive")]
    mtaps("compare", *bags, "--out", tmp_path)
    lines = json.loads((tmp_path / "compare.json").read_text())["panels"]["sessions"]["conditions"]
    assert {name: line["bags"] for name, line in lines.items()} == {
        "dm_taps/trial_000": [str(bags[0])], "naive/trial_000": [str(bags[1])]}


def test_no_bags_is_a_clear_error(tmp_path):
    (tmp_path / "empty").mkdir()
    done = mtaps("compare", tmp_path / "empty", "--out", tmp_path / "out", check=False)
    assert done.returncode == 2 and "no bags found" in done.stderr and str(tmp_path / "empty") in done.stderr
    done = mtaps("compare", tmp_path / ("x" * 300), "--out", tmp_path / "out", check=False)
    assert done.returncode == 2 and "File name too long" in done.stderr and "Traceback" not in done.stderr


def test_a_condition_without_a_switch_is_measured_where_the_runner_measured(tmp_path):
    """Only `single` (one teacher throughout) of a config whose switch is not at half time: the bags have
    no switch of their own, and the dip is still taken at the run's switch (from experiment.json)."""
    config = yaml.safe_load(SMOKE.read_text())
    config["biased_right"]["ros__parameters"]["leave_episode"] = 3
    config["biased_left"]["ros__parameters"]["join_episode"] = 3
    (tmp_path / "early.yaml").write_text(yaml.safe_dump(config))
    mtaps("experiment", tmp_path / "early.yaml", "--conditions", "single", "--out", tmp_path / "out",
          "--record", tmp_path / "early", "--quiet")
    mtaps("compare", tmp_path / "early", "--out", tmp_path / "compare")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    panel = json.loads((tmp_path / "compare" / "compare.json").read_text())["panels"]["early"]
    assert panel["switch_episode"] == summary["config"]["switch_episode"] == 3
    for key, value in summary["conditions"]["single"].items():
        assert panel["conditions"]["single"][key] == pytest.approx(value, rel=1e-12, abs=1e-15), key

"""w_n on seeded reduced runs (12 trials, a teacher for 30 episodes, merged at 30): its sign per teacher kind
on several maps with the default `weight: experienced`, the old formula's failure it replaces, and the merge
experiment (d) with the honest measured relation between the weighted and identity UPDATEF."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from mtaps_ros.core.config import config_dir, load_config
from mtaps_ros.core.experiment import run_condition

TOOL = Path(__file__).resolve().parent.parent / "tools" / "measure.py"
TRIALS, LEAVE, SEED = 12, 30, 3


def measure_tool():
    """tools/measure.py, the script docs/results.md's w_n table comes from."""
    spec = importlib.util.spec_from_file_location("measure", TOOL)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("map_name", ["env_a", "env_b", "env_c", "env_d"])
def test_experienced_weight_keeps_good_teachers_and_drops_the_adversary(map_name):
    measure = measure_tool()
    weights = {kind: measure.teacher_weights(map_name, kind, "experienced", TRIALS, SEED, leave=LEAVE)
               for kind in measure.TEACHER_KINDS}
    for kind in ("perfect", "biased_left", "biased_right"):
        assert (weights[kind] > 0.5).all(), (kind, weights[kind])
    # <= 0, not < 0: a trial that never reached a goal or a hole knows no values that differ, and judges nothing
    assert (weights["adversarial"] <= 0).all() and weights["adversarial"].mean() < -0.5, weights["adversarial"]
    assert abs(weights["random"].mean()) < 0.25, weights["random"]


@pytest.mark.parametrize("map_name", ["env_b", "env_c"])
def test_the_advantage_weight_drops_the_perfect_teacher_on_maps_with_longer_paths(map_name):
    weights = measure_tool().teacher_weights(map_name, "perfect", "advantage", TRIALS, SEED, leave=LEAVE)
    assert (weights <= 0).mean() >= 0.75, weights


def test_merge_experiment_d_weighted_equals_identity_and_beats_the_advantage_weight():
    """With C = 1 only the sign of a feedback sum shapes the policy, so F_g += w_n F_n with w_n > 0 acts
    exactly like F_g = F_n: the weighted UPDATEF equals identity step for step once w_n keeps the perfect
    teacher. With the old w_n it drops that teacher and earns less after it left."""
    config = load_config(config_dir() / "experiments" / "fig2d.yaml")
    rewards = {name: run_condition(config, name, trial_ids=range(TRIALS), episodes=2 * LEAVE, seed=SEED).rewards
               for name in ("dm_taps", "dm_taps_identity", "dm_taps_advantage")}
    np.testing.assert_array_equal(rewards["dm_taps"], rewards["dm_taps_identity"])
    after = {name: values[:, LEAVE:].mean(axis=1) for name, values in rewards.items()}
    gap = after["dm_taps"].mean() - after["dm_taps_advantage"].mean()
    standard_error = np.hypot(after["dm_taps"].std(), after["dm_taps_advantage"].std()) / np.sqrt(TRIALS)
    assert gap > 3 * standard_error, (gap, standard_error)


def test_merge_experiment_e_weighted_disregards_the_adversary_identity_keeps_it():
    config = load_config(config_dir() / "experiments" / "fig2e.yaml")
    after = {name: run_condition(config, name, trial_ids=range(TRIALS), episodes=2 * LEAVE, seed=SEED)
             .rewards[:, LEAVE:].mean(axis=1) for name in ("dm_taps", "dm_taps_identity")}
    assert after["dm_taps"].min() > after["dm_taps_identity"].max()

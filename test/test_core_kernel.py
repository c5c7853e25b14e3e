"""The runner's compiled backend (core/kernel.py) against its reference, the numpy path: bit for bit on
every learner option, through the CLI's files too, and the numpy path taking over where the kernel cannot
decide a step. Few numba calls: every case shares one compiled signature (numba's cache keeps it)."""
import argparse
from dataclasses import replace

import numpy as np
import pytest

from mtaps_ros.cli import experiment as experiment_cli
from mtaps_ros.core import kernel
from mtaps_ros.core.config import config_dir, load_config
from mtaps_ros.core.experiment import run_condition

SMOKE = config_dir() / "experiments" / "smoke.yaml"
FIELDS = ("rewards", "q_diff", "steps")
OPTIONS = [  # each learner option off its default at least once, on the dm_taps and the plain learner
    {},
    {"q_init": "copy", "f_init": "global", "update_q": "minmax"},
    {"weight": "advantage", "first_merge": "copy", "update_f": "identity"},
    {"present_weight": "gate"},
    {"confidence": 0.8, "tau": 0.5, "theta": 0.2},
    {"algorithm": "plain", "confidence": 0.3},
]


def with_overlapping_teachers(config):
    """smoke.yaml with biased_left arriving while biased_right is present, and a feedback decay."""
    teachers = dict(config.teachers)
    teachers["biased_right"] = replace(teachers["biased_right"], join_episode=0, leave_episode=8)
    teachers["biased_left"] = replace(teachers["biased_left"], join_episode=3, leave_episode=-1, decay=0.9)
    return replace(config, teachers=teachers)


@pytest.mark.parametrize("options", OPTIONS, ids=lambda options: ",".join(options) or "defaults")
def test_the_kernel_equals_the_numpy_path_bit_for_bit(options):
    config = with_overlapping_teachers(load_config(SMOKE))
    condition = config.conditions["dm_taps"]
    condition = replace(condition, learner=replace(condition.learner, **options))
    config = replace(config, conditions={"probe": condition})
    reference = run_condition(config, "probe", trial_ids=range(5), episodes=12, seed=4)
    compiled = kernel.run_condition_compiled(config, "probe", range(5), 12, 4)
    assert compiled is not None
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(compiled, field), getattr(reference, field), err_msg=field)
    assert reference.steps.sum() > 5 * 12  # episodes of several moves: the loop was exercised


def test_an_undecidable_step_hands_the_condition_to_the_numpy_path(monkeypatch):
    """With an ambiguity margin wider than any u_pick, the kernel decides no shaped step; run_condition()
    then returns the numpy path's result."""
    config = load_config(SMOKE)
    reference = run_condition(config, "dm_taps")
    monkeypatch.setattr(kernel, "AMBIGUITY", 2.0)
    assert kernel.run_condition_compiled(config, "dm_taps", range(config.trials), config.episodes, 0) is None
    handed_over = run_condition(config, "dm_taps", backend="numba")
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(handed_over, field), getattr(reference, field))


@pytest.mark.parametrize("count", [0, 1, 7, 8, 9, 15, 16, 127, 128, 129, 130, 300, 1029])
def test_the_kernels_pairwise_sum_is_numpys(count):
    values = np.random.default_rng(count).standard_normal(count) ** 2
    assert kernel._pairwise_sum(values, 0, count) == np.add.reduce(values)
    if count:
        assert kernel._pairwise_sum(values, 0, count) / count == np.mean(values)


def test_mtaps_experiment_writes_the_same_files_with_either_backend(tmp_path):
    parser = argparse.ArgumentParser()
    experiment_cli.configure(parser)
    for backend in ("numpy", "numba"):
        args = parser.parse_args([str(SMOKE), "--out", str(tmp_path / backend), "--quiet", "--backend", backend])
        assert experiment_cli.run(args) == 0
    for name in ("curves.csv", "summary.json"):
        assert (tmp_path / "numba" / name).read_bytes() == (tmp_path / "numpy" / name).read_bytes()


def test_an_observer_or_an_unknown_backend():
    """An observer needs every step's calls: the numpy path runs it whatever the backend. An unknown backend
    is refused by name."""
    calls = {backend: [] for backend in ("numpy", "numba")}

    class Recorder:
        def __init__(self, sink):
            self.sink = sink

        def __getattr__(self, name):
            return lambda *args: self.sink.append((name, *map(repr, args)))

    config = load_config(SMOKE)
    for backend, sink in calls.items():
        run_condition(config, "naive", trial_ids=[1], episodes=4, observer=Recorder(sink), backend=backend)
    assert calls["numba"] == calls["numpy"] and len(calls["numpy"]) > 4
    with pytest.raises(ValueError, match="backend must be one of numpy, numba, not 'cuda'"):
        run_condition(config, "naive", backend="cuda")

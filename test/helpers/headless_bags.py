"""Bags made by the headless runner for the scoring tests: a config run in-process with the
HeadlessRecorder observer, returning the runner's own results to check the bags' scores against."""
import subprocess
import sys
from pathlib import Path

import pytest

from mtaps_ros.bag.headless import HeadlessRecorder
from mtaps_ros.core.config import load_config
from mtaps_ros.core.experiment import run_condition

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "config" / "experiments" / "smoke.yaml"
MTAPS = Path(sys.prefix) / "bin" / "mtaps"


def record(config_path, record_dir):
    """Run every condition of `config_path` with bags in record_dir/CONDITION/trial_NNN; {name: result}."""
    config = load_config(config_path)
    results = {}
    for name in config.conditions:
        with HeadlessRecorder(record_dir, name, config.shared.max_moves) as observer:
            results[name] = run_condition(config, name, observer=observer)
    return config, results


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """The smoke experiment recorded once per test module: (record_dir, config, {condition: result})."""
    record_dir = tmp_path_factory.mktemp("record")
    config, results = record(SMOKE, record_dir)
    return record_dir, config, results


def mtaps(*args, check=True):
    """Run the installed `mtaps` command; the CompletedProcess, with text output."""
    done = subprocess.run([str(MTAPS), *map(str, args)], capture_output=True, text=True, timeout=300)
    if check and done.returncode != 0:
        raise AssertionError(f"mtaps {' '.join(map(str, args))} failed ({done.returncode}):\n{done.stderr}")
    return done

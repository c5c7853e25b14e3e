"""What an experiment writes: summary.json (statistics and the config they came from), curves.csv (per
episode) and Figure 2's plot. The numbers are core.metrics'; this module only lays them out."""
import csv
import json
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from mtaps_ros.core.config import Config
from mtaps_ros.core.experiment import ConditionResult
from mtaps_ros.core.metrics import dip_window, summarize, switch_episode

CONDITION_ORDER = ("dm_taps", "single", "naive")


def summary_document(config: Config, results: Sequence[ConditionResult], episodes: int, seed: int) -> dict[str, Any]:
    """summary.json: per condition statistics and the config they came from."""
    switch = switch_episode(config, episodes)
    window = dip_window(episodes)
    return {
        "conditions": {result.name: summarize(result, switch, window) for result in results},
        "config": {
            "source": config.source, "map": config.shared.map, "gamma": config.shared.gamma,
            "max_moves": config.shared.max_moves, "move_cost_on_terminal": config.move_cost_on_terminal,
            "seed": seed, "trials": len(results[0].trial_ids),
            "episodes": episodes, "switch_episode": switch, "switch_window": window,
            "conditions": {name: {"teachers": list(c.teachers), **asdict(c.learner)}
                           for name, c in config.conditions.items()},
            "teachers": {tid: {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(t).items()}
                         for tid, t in config.teachers.items()},
        },
    }


def write_summary(path: Path, document: dict[str, Any]) -> None:
    path.write_text(json.dumps(document, indent=2) + "\n")


def write_curves(path: Path, results: Sequence[ConditionResult]) -> None:
    """curves.csv: per condition and episode, mean and std over trials of the reward and the Q-difference."""
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["condition", "episode", "reward_mean", "reward_std", "q_diff_mean", "q_diff_std"])
        for result in results:
            stats = (result.rewards.mean(0), result.rewards.std(0), result.q_diff.mean(0), result.q_diff.std(0))
            for episode, row in enumerate(zip(*stats)):
                writer.writerow([result.name, episode, *(f"{value:.6g}" for value in row)])


def panel_title(config: Config, names: Sequence[str], trials: int) -> str:
    """Figure 2's caption line: map, theta, and the teachers' L and A (of the first condition)."""
    condition = config.conditions[names[0]]
    teacher = config.teachers[condition.teachers[0]] if condition.teachers else None
    teaching = f", L={teacher.likelihood:g}, A={teacher.accuracy:g}" if teacher else ""
    return f"{config.shared.map}: theta={condition.learner.theta:g}{teaching}, {trials} trials"


def write_figure(path: Path, results: Sequence[ConditionResult], title: str) -> None:
    """Figure 2's layout for one panel: average reward on top, Q-difference below, std bands."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (top, bottom) = plt.subplots(2, 1, figsize=(4.2, 5.6), sharex=True)
    for result in sorted(results, key=lambda r: CONDITION_ORDER.index(r.name) if r.name in CONDITION_ORDER else 9):
        episodes = np.arange(result.rewards.shape[1])
        for axis, values in ((top, result.rewards), (bottom, result.q_diff)):
            mean, std = values.mean(0), values.std(0)
            (line,) = axis.plot(episodes, mean, label=result.name.replace("dm_taps", "DM-TAPS"), linewidth=1.2)
            axis.fill_between(episodes, mean - std, mean + std, color=line.get_color(), alpha=0.15, linewidth=0)
    top.set_ylabel("Average reward")
    bottom.set_ylabel("Average Q-table difference")
    bottom.set_xlabel("Episodes")
    top.legend(fontsize=8)
    top.set_title(title, fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)

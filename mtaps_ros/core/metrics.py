"""The statistics of an experiment's results, shared by the runner's reports and the bag scorer: the switch
episode, the reward dip at it, and each condition's summary over trials."""
import numpy as np

from mtaps_ros.core.config import Config
from mtaps_ros.core.experiment import ConditionResult, teacher_schedule


def switch_episode(config: Config, episodes: int) -> int:
    """The episode at which the teachers switch: the earliest join after episode 0 of any condition."""
    joins = [join for condition in config.conditions.values()
             for _, join, _ in teacher_schedule(config, condition, episodes) if join > 0]
    return min(joins) if joins else episodes // 2


def dip_window(episodes: int) -> int:
    """Episodes on each side of the switch that switch_dip compares: a tenth of the run, at least one."""
    return max(1, episodes // 10)


def switch_dip(rewards: np.ndarray, switch: int, window: int) -> np.ndarray:
    """Per trial: mean reward over the `window` episodes before `switch` minus the mean over the `window`
    episodes from `switch` on. Positive means reward dropped when the teachers switched."""
    window = max(1, min(window, switch, rewards.shape[1] - switch))
    return rewards[:, switch - window:switch].mean(axis=1) - rewards[:, switch:switch + window].mean(axis=1)


def summarize(result: ConditionResult, switch: int, window: int) -> dict[str, float]:
    """The summary.json entry of one condition (std over trials; sem = std / sqrt(trials))."""
    cumulative = result.rewards.sum(axis=1)
    final = result.q_diff[:, -1]
    dip = switch_dip(result.rewards, switch, window)
    sem = 1.0 / np.sqrt(len(result.trial_ids))
    return {
        "final_q_diff_mean": float(final.mean()), "final_q_diff_std": float(final.std()),
        "final_q_diff_sem": float(final.std() * sem),
        "cumulative_reward_mean": float(cumulative.mean()), "cumulative_reward_std": float(cumulative.std()),
        "cumulative_reward_sem": float(cumulative.std() * sem),
        "switch_dip_mean": float(dip.mean()), "switch_dip_std": float(dip.std()),
        "switch_dip_sem": float(dip.std() * sem),
    }

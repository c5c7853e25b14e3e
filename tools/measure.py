"""Rerunnable measurements behind docs/results.md (beyond Figure 2), printed as markdown tables.

  weights   w_n per map and teacher kind, both formulas (`weight: experienced` and `advantage`): each teacher
            (L .9, A 1) teaches a dm_taps learner (fig2a's) alone for episodes 0-49 and is merged at 50.
  merge     the merge experiments config/experiments/fig2{d,e,f,g}.yaml: per condition the cumulative reward,
            the reward per episode after the last teacher left, and the final Q-difference, mean +- SE.
  claim3    the paper's claim 3 (the single - dm_taps Q-difference gap shrinks from fig2a to fig2b) at
            several episode counts and learning rates.
  move-cost fig2a-c and the merge experiments with the -0.5 move cost also on the move into a goal or hole.
  present   `present_weight: gate` (beyond the paper) on (f) and (g) against naive and dm_taps: the reward per
            episode while the adversary is present and after it left, the cumulative reward, and how many
            trials distrust each teacher while it is present; and the gate on the other panels' dm_taps.

Usage: .venv/bin/python tools/measure.py {weights,merge,claim3,move-cost,present} [--trials N] [--seed S]"""
import argparse
from dataclasses import replace

import numpy as np

from mtaps_ros.core.config import Condition, config_dir, resolve_map
from mtaps_ros.core.config import load_config
from mtaps_ros.core import experiment
from mtaps_ros.core.experiment import run_condition, teacher_schedule
from mtaps_ros.core.learner import Learner
from mtaps_ros.core.teachers import TeacherParams

EXPERIMENTS = config_dir() / "experiments"
MAPS = ("env_a", "env_b", "env_c", "env_d")
TEACHER_KINDS = ("perfect", "adversarial", "random", "biased_left", "biased_right")
BIASED_ROWS = {"env_b": (0, 1)}  # as fig2c: env_b's biased teachers judge only the rows where the side is chosen
MERGE_PANELS = ("fig2d", "fig2e", "fig2f", "fig2g")
FIGURE2_PANELS = ("fig2a", "fig2b", "fig2c")
GATE_PANELS = ("fig2f", "fig2g")
GATE_CONDITIONS = ("naive", "dm_taps", "dm_taps_gate", "single", "q_learning")


class MergedWeights:
    """Observer keeping each trial's last learner status' merged weights."""

    def __init__(self):
        self.weights = {}

    def __getattr__(self, name):
        return lambda *args: None

    def learner_status(self, trial, episode, status):
        self.weights[trial] = status["merged_weights"]


def teacher_weights(map_name, kind, weight, trials, seed, leave=50):
    """w_n (trials,) of one teacher kind alone on `map_name`, taught for episodes 0..leave-1."""
    config = load_config(EXPERIMENTS / "fig2a.yaml")
    model, _, prefer = kind.partition("_")
    teacher = TeacherParams(model=model, prefer=prefer or "right", likelihood=0.9, accuracy=1.0,
                            rows=BIASED_ROWS.get(map_name) if model == "biased" else None,
                            join_episode=0, leave_episode=leave)
    condition = Condition("dm_taps", replace(config.learner, weight=weight), ("teacher",))
    config = replace(config, shared=replace(config.shared, map=map_name), map_path=resolve_map(map_name),
                     teachers={"teacher": teacher}, conditions={"dm_taps": condition}, episodes=leave + 1)
    observer = MergedWeights()
    run_condition(config, "dm_taps", trial_ids=range(trials), seed=seed, observer=observer)
    return np.array([observer.weights[trial][0] for trial in range(trials)])


def weights_table(args):
    print(f"w_n at departure ({args.trials} trials, seed {args.seed}); positive = merged, <= 0 = disregarded\n")
    print("| map | teacher | experienced: mean w_n | w_n > 0 | w_n <= 0 | advantage: mean w_n | w_n > 0 | w_n <= 0 |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for map_name in args.maps:
        for kind in TEACHER_KINDS:
            cells = []
            for weight in ("experienced", "advantage"):
                w = teacher_weights(map_name, kind, weight, args.trials, args.seed)
                cells += [f"{w.mean():+.3f}", f"{(w > 0).mean():.0%}", f"{(w <= 0).mean():.0%}"]
            print(f"| {map_name} | {kind} | " + " | ".join(cells) + " |")


def mean_sem(values):
    return f"{values.mean():.2f} ± {values.std() / np.sqrt(len(values)):.2f}"


def last_leave(config, condition, episodes):
    """The first episode with none of the condition's teachers left, or None when one stays to the end."""
    leaves = [leave for _, _, leave in teacher_schedule(config, condition, episodes)]
    if not leaves or any(leave < 0 for leave in leaves):
        return None
    return max(leaves)


def merge_tables(args, move_cost=False):
    for panel in MERGE_PANELS:
        config = load_config(EXPERIMENTS / f"{panel}.yaml")
        config = replace(config, move_cost_on_terminal=move_cost)
        after = max(filter(None, (last_leave(config, c, config.episodes) for c in config.conditions.values())))
        print(f"\n{panel} ({args.trials} trials, seed {args.seed}; 'after' = episodes {after}-{config.episodes - 1})\n")
        print("| condition | cumulative reward | reward per episode after | final Q-difference |")
        print("| --- | --- | --- | --- |")
        for name in config.conditions:
            result = run_condition(config, name, trial_ids=range(args.trials), seed=args.seed)
            rewards, q_diff = result.rewards, result.q_diff[:, -1]
            print(f"| {name} | {mean_sem(rewards.sum(1))} | {mean_sem(rewards[:, after:].mean(1))} | "
                  f"{q_diff.mean():.4f} ± {q_diff.std() / np.sqrt(len(q_diff)):.4f} |")


def q_gap(panel, episodes, learning_rate, trials, seed):
    """single - dm_taps final Q-difference of a panel: (gap, SE, per-trial arrays)."""
    config = load_config(EXPERIMENTS / f"{panel}.yaml")
    conditions = {name: replace(c, learner=replace(c.learner, learning_rate=learning_rate))
                  for name, c in config.conditions.items()}
    config = replace(config, conditions=conditions)
    final = {name: run_condition(config, name, trial_ids=range(trials), episodes=episodes, seed=seed).q_diff[:, -1]
             for name in ("single", "dm_taps")}
    gap = final["single"].mean() - final["dm_taps"].mean()
    return gap, np.sqrt(final["single"].var() / trials + final["dm_taps"].var() / trials)


def claim3_table(args):
    print(f"Claim 3: gap = single - dm_taps final Q-difference ({args.trials} trials, seed {args.seed}); "
          "shrinkage = gap a - gap b, in SE of that difference\n")
    print("| learning rate | episodes | gap fig2a (θ .01) | gap fig2b (θ .1) | gap a − gap b | in SE |")
    print("| --- | --- | --- | --- | --- | --- |")
    for learning_rate in args.learning_rates:
        for episodes in args.episodes:
            a, se_a = q_gap("fig2a", episodes, learning_rate, args.trials, args.seed)
            b, se_b = q_gap("fig2b", episodes, learning_rate, args.trials, args.seed)
            se = np.hypot(se_a, se_b)
            print(f"| {learning_rate:g} | {episodes} | {a:.4f} ± {se_a:.4f} | {b:.4f} ± {se_b:.4f} | "
                  f"{a - b:+.4f} ± {se:.4f} | {(a - b) / se:+.1f} |")


def move_cost_tables(args):
    print(f"Figure 2 panels, move cost off (shipped) vs on ({args.trials} trials, seed {args.seed})\n")
    print("| panel | condition | cumulative reward off | on | final Q-difference off | on |")
    print("| --- | --- | --- | --- | --- | --- |")
    for panel in FIGURE2_PANELS:
        config = load_config(EXPERIMENTS / f"{panel}.yaml")
        for name in config.conditions:
            cells = [[], []]
            for move_cost in (False, True):
                result = run_condition(replace(config, move_cost_on_terminal=move_cost), name,
                                       trial_ids=range(args.trials), seed=args.seed)
                q_diff = result.q_diff[:, -1]
                cells[0].append(mean_sem(result.rewards.sum(1)))
                cells[1].append(f"{q_diff.mean():.4f} ± {q_diff.std() / np.sqrt(len(q_diff)):.4f}")
            print(f"| {panel} | {name} | {' | '.join(cells[0])} | {' | '.join(cells[1])} |")
    print("\nMerge experiments with the move cost on:")
    merge_tables(args, move_cost=True)


class GateLog(Learner):
    """The runner's Learner, keeping at each episode start the trials (B,) distrusting each present teacher."""
    log = []

    def begin_episode(self, episode):
        super().begin_episode(episode)
        if self.params.present_weight == "gate":
            rows = self.distrusted_teachers()
            GateLog.log.append({teacher_id: rows.get(teacher_id, np.zeros(self.batch, bool))
                                for teacher_id in self.teachers})


def run_with_gate_log(config, name, trials, seed, episodes=None):
    """run_condition() and the gate's decisions: (result, [{teacher_id: trials distrusting it}] per episode
    start with a teacher present; [] with the gate off)."""
    original, experiment.Learner = experiment.Learner, GateLog
    GateLog.log = []
    try:
        result = run_condition(config, name, trial_ids=range(trials), episodes=episodes, seed=seed)
    finally:
        experiment.Learner = original
    return result, [entry for entry in GateLog.log if entry]


def present_tables(args):
    for panel in GATE_PANELS:
        config = load_config(EXPERIMENTS / f"{panel}.yaml")
        gated = config.conditions["dm_taps_gate"]
        adversary = next(i for i in gated.teachers if config.teachers[i].model == "adversarial")
        join, leave = next(span for i, *span in teacher_schedule(config, gated, config.episodes) if i == adversary)
        print(f"\n{panel} ({args.trials} trials, seed {args.seed}; the adversary is present for episodes "
              f"{join}-{leave - 1}, 'after' = episodes {leave}-{config.episodes - 1})\n")
        print("| condition | reward per episode, adversary present | after | cumulative reward |")
        print("| --- | --- | --- | --- |")
        logs = {}
        for name in GATE_CONDITIONS:
            result, logs[name] = run_with_gate_log(config, name, args.trials, args.seed)
            rewards = result.rewards
            print(f"| {name} | {mean_sem(rewards[:, join:leave].mean(1))} | {mean_sem(rewards[:, leave:].mean(1))} | "
                  f"{mean_sem(rewards.sum(1))} |")
        print()
        for teacher_id in gated.teachers:
            shares = [entry[teacher_id].mean() for entry in logs["dm_taps_gate"] if teacher_id in entry]
            print(f"- {teacher_id}: distrusted in {np.mean(shares):.1%} of trial-episodes over its {len(shares)} "
                  f"episodes present; in {max(shares):.0%} of the trials at most in one episode")
    print(f"\nThe gate on the other panels' dm_taps ({args.trials} trials, seed {args.seed})\n")
    print("| panel | cumulative reward, gate off | gate on | final Q-difference, off | on "
          "| trial-episodes distrusted |")
    print("| --- | --- | --- | --- | --- | --- |")
    for panel in (*FIGURE2_PANELS, "fig2d", "fig2e"):
        config = load_config(EXPERIMENTS / f"{panel}.yaml")
        condition = config.conditions["dm_taps"]
        cells = [[], []]
        for present_weight in ("off", "gate"):
            gated = replace(condition, learner=replace(condition.learner, present_weight=present_weight))
            result, log = run_with_gate_log(replace(config, conditions={"dm_taps": gated}), "dm_taps",
                                            args.trials, args.seed)
            q_diff = result.q_diff[:, -1]
            cells[0].append(mean_sem(result.rewards.sum(1)))
            cells[1].append(f"{q_diff.mean():.4f} ± {q_diff.std() / np.sqrt(len(q_diff)):.4f}")
        shares = ", ".join(f"{teacher_id} {np.mean([e[teacher_id].mean() for e in log if teacher_id in e]):.1%}"
                           for teacher_id in condition.teachers)
        print(f"| {panel} | {' | '.join(cells[0])} | {' | '.join(cells[1])} | {shares} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("weights", "merge", "claim3", "move-cost", "present"))
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--maps", nargs="+", default=MAPS, help="weights: the maps (names in config/maps/)")
    parser.add_argument("--episodes", nargs="+", type=int, default=(100, 300), help="claim3: episode counts")
    parser.add_argument("--learning-rates", nargs="+", type=float, default=(0.7, 0.3), help="claim3")
    args = parser.parse_args()
    {"weights": weights_table, "merge": merge_tables, "claim3": claim3_table,
     "move-cost": move_cost_tables, "present": present_tables}[args.what](args)


if __name__ == "__main__":
    main()

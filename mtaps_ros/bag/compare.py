"""Compare recorded sessions or conditions in the layout of Figure 2: average reward on top, Q-table
difference below, std bands, one column per experiment.

Each BAG is a line of its own; a DIR of bags is one line (mean over its bags); a DIR written by
`mtaps experiment --record` (DIR/CONDITION/trial_NNN) is a column with a line per condition, and its
numbers are those of that run's summary.json (computed by the runner's own summarize()).
Writes OUT/compare.json, OUT/curves.csv and OUT/figure.png."""
import csv
import json
import sys
from pathlib import Path

import numpy as np

SESSIONS_PANEL = "sessions"
EXPERIMENT_FILE = "experiment.json"   # written by `mtaps experiment --record DIR` next to the condition folders


def configure(parser):
    parser.add_argument("inputs", nargs="+", type=Path, metavar="BAG|DIR",
                        help="bags, directories of bags, or directories from `mtaps experiment --record`")
    parser.add_argument("--out", required=True, type=Path, help="output directory (created)")


def group_inputs(inputs):
    """{panel: {line: [bag paths]}}: a bag is its own line in the sessions panel, a directory of bags one
    line there, and a directory of condition directories a panel of its own; named by their paths below
    the folder they share, so that two trial_000 or two dm_taps stay apart. Also {panel: experiment.json}
    for the panels recorded by `mtaps experiment --record`."""
    from mtaps_ros.bag.score import bag_labels
    from mtaps_ros.bag.session import find_bags, is_bag

    panels, experiments = {}, {}
    for path, label in zip(inputs, bag_labels(inputs)):
        if is_bag(path) or path.is_file():
            panels.setdefault(SESSIONS_PANEL, {})[label] = [path]
            continue
        bags = find_bags(path)
        nested = any(bag.parent != path for bag in bags)
        lines = panels.setdefault(label if nested else SESSIONS_PANEL, {})
        for bag in bags:
            lines.setdefault(bag.parent.name if nested else label, []).append(bag)
        if nested and (path / EXPERIMENT_FILE).is_file():
            experiments[label] = path / EXPERIMENT_FILE
    return panels, experiments


def recorded_switch(path):
    """(switch episode, window) the runner used, from the experiment.json that `--record` writes."""
    from mtaps_ros.bag.session import BagError

    try:
        config = json.loads(path.read_text())["config"]
        return int(config["switch_episode"]), int(config["switch_window"])
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise BagError(f"{path}: not the experiment.json of `mtaps experiment --record` ({error!r})") from None


def switch_of(scores, episodes):
    """The switch episode of bags without an experiment.json, chosen as the runner chooses it: the earliest
    teacher arrival after episode 0 in any of them, else half the run."""
    switches = [dip["episode"] for score in scores for dip in score["switches"]]
    return min(switches) if switches else episodes // 2


def as_matrix(rows, episodes):
    return np.array([[np.nan if v is None else v for v in row[:episodes]] for row in rows], dtype=float)


def compare_panel(lines, recorded=None):
    """One panel: per line the runner's summary statistics and the per-episode curves, over the episodes
    every bag of the panel has; `recorded` is the (switch, window) of the run, when it is known."""
    from mtaps_ros.bag.score import score_session
    from mtaps_ros.bag.session import load_session
    from mtaps_ros.core.experiment import ConditionResult
    from mtaps_ros.core.metrics import dip_window, summarize

    scores = {name: [score_session(load_session(bag)) for bag in bags] for name, bags in lines.items()}
    every = [score for line in scores.values() for score in line]
    episodes = min(score["episodes"] for score in every)
    switch, window = recorded or (switch_of(every, episodes), dip_window(episodes))
    results = {name: ConditionResult(name, tuple(range(len(line))),
                                     as_matrix([s["episode_reward"] for s in line], episodes),
                                     as_matrix([s["q_difference"] for s in line], episodes),
                                     as_matrix([s["episode_steps"] for s in line], episodes).astype(np.int64))
               for name, line in scores.items()}
    return {
        "episodes": episodes, "switch_episode": switch, "switch_window": window,
        "conditions": {name: {**summarize(result, switch, window), "trials": len(result.trial_ids),
                              "bags": [s["bag"] for s in scores[name]],
                              "truncated": [s["bag"] for s in scores[name] if s["truncated"]]}
                       for name, result in results.items()},
    }, results


def write_curves(path, panels):
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["panel", "condition", "episode", "reward_mean", "reward_std", "q_diff_mean", "q_diff_std"])
        for panel, results in panels.items():
            for result in results.values():
                stats = (result.rewards.mean(0), result.rewards.std(0), result.q_diff.mean(0), result.q_diff.std(0))
                for episode, row in enumerate(zip(*stats)):
                    writer.writerow([panel, result.name, episode, *(f"{value:.10g}" for value in row)])


def write_figure(path, panels):
    """Figure 2: a column per panel, average reward on top and Q-difference below, std bands."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mtaps_ros.core.reports import CONDITION_ORDER

    def order(name):
        return CONDITION_ORDER.index(name) if name in CONDITION_ORDER else len(CONDITION_ORDER)

    figure, axes = plt.subplots(2, len(panels), figsize=(4.2 * len(panels), 5.6), squeeze=False)
    for column, (panel, results) in enumerate(panels.items()):
        top, bottom = axes[0, column], axes[1, column]
        for name in sorted(results, key=order):
            result = results[name]
            episodes = np.arange(result.rewards.shape[1])
            for axis, values in ((top, result.rewards), (bottom, result.q_diff)):
                mean, std = np.nanmean(values, 0), np.nanstd(values, 0)
                (line,) = axis.plot(episodes, mean, label=name.replace("dm_taps", "DM-TAPS"), linewidth=1.2)
                axis.fill_between(episodes, mean - std, mean + std, color=line.get_color(), alpha=0.15, linewidth=0)
        top.set_title(panel, fontsize=9)
        top.legend(fontsize=8)
        bottom.set_xlabel("Episodes")
    axes[0, 0].set_ylabel("Average reward")
    axes[1, 0].set_ylabel("Average Q-table difference")
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)


def compare(inputs):
    """{"panels": {panel: compare_panel(...)}} and the ConditionResults behind it, per panel."""
    from mtaps_ros.bag.session import BagError

    grouped, experiments = group_inputs(inputs)
    if not any(grouped.values()):
        raise BagError(f"no bags found in {', '.join(map(str, inputs))}")
    document, curves = {"panels": {}}, {}
    for panel, lines in grouped.items():
        recorded = recorded_switch(experiments[panel]) if panel in experiments else None
        document["panels"][panel], curves[panel] = compare_panel(lines, recorded)
    return document, curves


def run(args):
    from mtaps_ros.bag.session import BagError

    try:
        document, curves = compare(args.inputs)
    except BagError as error:
        print(f"mtaps compare: {error}", file=sys.stderr)
        return 2
    except OSError as error:      # a path the system refuses: a name too long, no permission
        print(f"mtaps compare: {error.filename}: {error.strerror}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "compare.json").write_text(json.dumps(document, indent=2) + "\n")
    write_curves(args.out / "curves.csv", curves)
    write_figure(args.out / "figure.png", curves)
    for panel, summary in document["panels"].items():
        for name, stats in summary["conditions"].items():
            print(f"{panel}/{name}: {stats['trials']} bags, final Q-difference {stats['final_q_diff_mean']:.4g} "
                  f"± {stats['final_q_diff_std']:.3g}, cumulative reward {stats['cumulative_reward_mean']:.4g} "
                  f"± {stats['cumulative_reward_std']:.3g}, switch dip {stats['switch_dip_mean']:.3g}")
            for bag in stats["truncated"]:
                print(f"  {bag}: truncated, compared up to the cut", file=sys.stderr)
    print(f"wrote {args.out}/compare.json, curves.csv, figure.png")
    return 0

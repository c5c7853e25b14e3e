"""Score recorded sessions: per episode reward and cumulative reward, the Q-table difference against the
true Q of EnvInfo, per teacher feedback count, rate, agreement with the optimal policy and w_n, and the
reward dips at teacher switches.

Reads bags (directories or bare .mcap files, live or from `mtaps experiment --record`) with mcap and
mcap-ros2-support, no ROS runtime. Writes OUT/score.json, OUT/episodes.csv, OUT/teachers.csv and
OUT/score.png. A truncated bag is scored up to the cut, and score.json says so.

--keys DIR (the session's keystore, `mtaps session --keystore DIR`) checks every teacher message's tag as
the learner did and scores only the authentic ones; score.json's "authentication" says, per teacher, how many
were authentic and why the others were not. Without it, only signed and unsigned are counted."""
import csv
import dataclasses
import json
import os
import sys
from pathlib import Path

import numpy as np

from mtaps_ros.bag.session import ARRIVE, ABSTAIN, BagError, presence
from mtaps_ros.credit import standing

MAX_LEGEND_ENTRIES = 12


def configure(parser):
    parser.add_argument("bags", nargs="+", type=Path, metavar="BAG",
                        help="bag directories or .mcap files (a directory of bags scores each one)")
    parser.add_argument("--out", required=True, type=Path, help="output directory (created)")
    parser.add_argument("--keys", metavar="DIR", help="the session's keystore: score only authentic teacher "
                                                      "messages and count the others")


def grid_of(session):
    """The GridMap of the session's EnvInfo; BagError naming the bag when the map text is not a grid."""
    from mtaps_ros.core.gridworld import MapError, parse_map

    info = session.env_info
    try:
        return parse_map(info.map_text, name=info.map_name, source=f"{session.path}: EnvInfo.map_text")
    except MapError as error:
        raise BagError(str(error)) from None


def episode_totals(transitions):
    """(total reward, moves) of every episode from 0 to the last one recorded."""
    episodes = np.array([t.episode for t in transitions], dtype=np.int64)
    rewards = np.bincount(episodes, weights=[t.reward for t in transitions])
    return rewards, np.bincount(episodes, minlength=len(rewards))


def agent_q(status):
    """The Q the learner acts with (DESIGN.md): the last present teacher's, else the global one."""
    table = status.teachers[-1].q if status.teachers else status.global_q
    return np.asarray(table, dtype=float).reshape(status.num_states, status.num_actions)


def q_difference_by_episode(statuses, true_q, grid, episodes):
    """The Q-difference of the last LearnerStatus of each episode (NaN where an episode has none): what
    the runner measures at each episode's end, with its own function on the batch of those tables."""
    from mtaps_ros.core.gridworld import q_difference

    last = {}
    for status in statuses:
        last[status.episode] = status
    measured = [episode for episode in range(episodes) if episode in last]
    result = np.full(episodes, np.nan)
    if measured:
        result[measured] = q_difference(np.stack([agent_q(last[e]) for e in measured]), true_q, grid)
    return result


def switch_episodes(events):
    """Episodes at which a teacher arrives after the start: the teacher switches."""
    return sorted({e.episode for e in events if e.kind == ARRIVE and e.episode > 0})


def switch_dips(rewards, switches):
    """The dip at each switch, with the runner's definition (core.metrics.switch_dip and dip_window)."""
    from mtaps_ros.core.metrics import dip_window, switch_dip

    window = dip_window(len(rewards))
    return [{"episode": int(switch), "window": window,
             "dip": float(switch_dip(np.asarray(rewards)[None, :], switch, window)[0])}
            for switch in switches if 0 < switch < len(rewards)]


def optimal_actions(true_q):
    """(S, A) bool: the actions of the optimal policy, ties included (the teachers' own tolerance)."""
    from mtaps_ros.core.teachers import OPTIMAL_TOLERANCE

    return true_q >= true_q.max(axis=1, keepdims=True) - OPTIMAL_TOLERANCE


def steps_present(episode_steps, spans):
    """The steps of the episodes a teacher was present in (from `first` up to, not including, `end`)."""
    present = np.zeros(len(episode_steps), dtype=bool)
    for first, end in spans:
        present[first:end] = True
    return int(episode_steps[present].sum())


def teacher_stats(session, true_q, episode_steps):
    """Per teacher: feedback count (ABSTAIN not counted; a person's undone presses neither, the undos are
    counted apart in "undone"), rate per step present, agreement of its feedback
    with the optimal policy (+1 on an optimal action, -1 on another), and w_n when it was merged."""
    optimal = optimal_actions(true_q)
    spans = presence(session.events)
    weights = {}
    if session.statuses:
        final = session.statuses[-1]
        weights = dict(zip(final.merged_teacher_ids, final.merged_weights))
    judged = {}
    for feedback in session.feedback:
        if feedback.value != ABSTAIN:
            judged.setdefault(feedback.teacher_id, []).append(feedback)
    stats = {}
    for teacher in list(spans) + [t for t in judged if t not in spans]:
        given, undone = standing(judged.get(teacher, []))      # an undo is no feedback: it takes a press back
        steps = steps_present(episode_steps, spans.get(teacher, []))
        agree = [(f.value > 0) == optimal[f.state, f.action] for f in given]
        stats[teacher] = {
            "feedback_count": len(given),
            "positive": sum(f.value > 0 for f in given),
            "negative": sum(f.value < 0 for f in given),
            "undone": undone,
            "steps_present": steps,
            "rate": len(given) / steps if steps else None,
            "agreement": float(np.mean(agree)) if agree else None,
            "w_n": weights.get(teacher),
            "presence": [[first, end] for first, end in spans.get(teacher, [])],
        }
    return stats


def score_session(session, keys=None):
    """Everything `mtaps score` reports about one session, as plain JSON-able values; with `keys` ({id: key})
    only the authentic teacher messages count (bag/authentic.py)."""
    from mtaps_ros.bag.authentic import check_messages

    authentication, feedback, events, env_info = check_messages(session, keys)
    session = dataclasses.replace(session, feedback=feedback, events=events, env_info=env_info)
    grid = grid_of(session)
    true_q = session.true_q
    rewards, steps = episode_totals(session.transitions)
    q_diff = q_difference_by_episode(session.statuses, true_q, grid, len(rewards))
    dips = switch_dips(rewards, switch_episodes(session.events))
    finite = q_diff[np.isfinite(q_diff)]
    return {
        "bag": session.path,
        "name": session.name,
        "map": session.env_info.map_name,
        "truncated": session.cut is not None,
        "cut": session.cut,
        "malformed": session.malformed,
        "episodes": len(rewards),
        "steps": len(session.transitions),
        "total_reward": float(rewards.sum()),
        "final_q_difference": float(finite[-1]) if len(finite) else None,
        "episode_reward": rewards.tolist(),
        "episode_steps": steps.tolist(),
        "cumulative_reward": np.cumsum(rewards).tolist(),
        "q_difference": [None if np.isnan(v) else float(v) for v in q_diff],
        "teachers": teacher_stats(session, true_q, steps),
        "switches": dips,
        "switch_dip_mean": float(np.mean([d["dip"] for d in dips])) if dips else None,
        "authentication": authentication,
    }


def score_bags(paths, keys=None):
    """Score every bag at or below `paths`: {"bags": [score_session(...), ...]}. BagError on a bad bag."""
    from mtaps_ros.bag.session import find_bags, load_session

    bags = [bag for path in paths for bag in find_bags(path)]
    if not bags:
        raise BagError(f"no bags found in {', '.join(map(str, paths))}")
    scores = [score_session(load_session(bag), keys) for bag in bags]
    for score, label in zip(scores, bag_labels(bags)):
        score["name"] = label
    return {"bags": scores}


def bag_labels(bags):
    """Short unambiguous names: each bag's path below the deepest folder holding all of them
    (dm_taps/trial_000 and naive/trial_000 of one recorded run), with .mcap dropped."""
    root = Path(os.path.commonpath([Path(bag).resolve().parent for bag in bags]))
    return [str(Path(bag).resolve().relative_to(root)).removesuffix(".mcap") for bag in bags]


def write_csvs(scores, out):
    with open(out / "episodes.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["bag", "episode", "reward", "cumulative_reward", "q_difference"])
        for score in scores["bags"]:
            for episode, row in enumerate(zip(score["episode_reward"], score["cumulative_reward"],
                                              score["q_difference"])):
                writer.writerow([score["name"], episode, *("" if v is None else f"{v:.10g}" for v in row)])
    with open(out / "teachers.csv", "w", newline="") as handle:
        columns = ["feedback_count", "positive", "negative", "undone", "steps_present", "rate", "agreement", "w_n"]
        writer = csv.writer(handle)
        writer.writerow(["bag", "teacher", *columns])
        for score in scores["bags"]:
            for teacher, stats in score["teachers"].items():
                writer.writerow([score["name"], teacher, *("" if stats[c] is None else stats[c] for c in columns)])


def write_plot(scores, path):
    """Four panels: reward per episode, cumulative reward, Q-difference (switches dashed), teacher bars."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, 2, figsize=(10, 7))
    (reward_axis, cumulative_axis), (q_axis, teacher_axis) = axes
    for score in scores["bags"]:
        label = score["name"] + (" (truncated)" if score["truncated"] else "")
        reward_axis.plot(score["episode_reward"], label=label, linewidth=1)
        cumulative_axis.plot(score["cumulative_reward"], linewidth=1)
        q_axis.plot([np.nan if v is None else v for v in score["q_difference"]], linewidth=1)
        for dip in score["switches"]:
            for axis in (reward_axis, cumulative_axis, q_axis):
                axis.axvline(dip["episode"], color="grey", linestyle="--", linewidth=0.8)
    for axis, title in ((reward_axis, "Reward per episode"), (cumulative_axis, "Cumulative reward"),
                        (q_axis, "Q-table difference")):
        axis.set_title(title, fontsize=10)
        axis.set_xlabel("Episode")
    if len(scores["bags"]) <= MAX_LEGEND_ENTRIES:
        reward_axis.legend(fontsize=7)
    rows = [(f"{score['name']}:{teacher}", stats) for score in scores["bags"]
            for teacher, stats in score["teachers"].items()]
    positions = np.arange(len(rows))
    for offset, key in ((-0.2, "rate"), (0.2, "agreement")):
        teacher_axis.bar(positions + offset, [stats[key] or 0.0 for _, stats in rows], 0.4, label=key)
    teacher_axis.set_xticks(positions, [label for label, _ in rows], rotation=30, ha="right", fontsize=7)
    teacher_axis.set_ylim(0, 1.05)
    teacher_axis.set_title("Teachers: feedback rate and agreement with the optimal policy", fontsize=10)
    teacher_axis.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)


def authentication_line(report):
    """One line on a bag's teacher messages: verdicts summed over teachers and kinds."""
    if "teachers" not in report:
        return report["note"]
    totals = {}
    for per_kind in report["teachers"].values():
        for verdicts in per_kind.values():
            for verdict, n in verdicts.items():
                totals[verdict] = totals.get(verdict, 0) + n
    how = "tags checked with the keystore" if report["checked"] else "not checked (no --keys)"
    return f"teacher messages, {how}: " + (", ".join(f"{n} {v}" for v, n in sorted(totals.items())) or "none")


def run(args):
    from mtaps_ros.core.auth import KeystoreError, load_keystore
    try:
        keys = load_keystore(args.keys) if args.keys else None
        scores = score_bags(args.bags, keys)
    except (BagError, KeystoreError) as error:
        print(f"mtaps score: {error}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "score.json").write_text(json.dumps(scores, indent=2) + "\n")
    write_csvs(scores, args.out)
    write_plot(scores, args.out / "score.png")
    for score in scores["bags"]:
        dip = score["switch_dip_mean"]
        print(f"{score['name']}: {score['episodes']} episodes, total reward {score['total_reward']:g}, "
              f"final Q-difference {score['final_q_difference']}, switch dip {dip}")
        print(f"  {authentication_line(score['authentication'])}")
        if score["cut"]:
            print(f"  {score['bag']}: {score['cut']}", file=sys.stderr)
        for topic, count in score["malformed"].items():
            print(f"  {score['bag']}: left out {count} {topic} messages with fields out of range", file=sys.stderr)
    print(f"wrote {args.out}/score.json, episodes.csv, teachers.csv, score.png")
    return 0

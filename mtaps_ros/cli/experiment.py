"""Run a Figure 2 experiment headless: every condition of CONFIG over N trials.

Writes DIR/summary.json (per condition: final Q-difference, cumulative reward and switch dip, mean and
std over trials), DIR/curves.csv (per episode and condition: mean and std of reward and Q-difference)
and DIR/figure.png (reward on top, Q-difference below, std bands). Deterministic for a seed."""
import sys
from pathlib import Path


def configure(parser):
    parser.add_argument("config", help="a ROS params file with an `mtaps` section (config/experiments/*.yaml)")
    parser.add_argument("--out", required=True, type=Path, help="output directory (created)")
    parser.add_argument("--trials", type=int, help="trials per condition (default: mtaps.trials)")
    parser.add_argument("--episodes", type=int,
                        help="episodes per trial (default: mtaps.episodes; teacher joins/leaves scale with it)")
    parser.add_argument("--seed", type=int, help="seed of every random stream (default: /**.seed)")
    parser.add_argument("--jobs", type=int, default=1, help="processes, one condition each (default 1)")
    parser.add_argument("--conditions", nargs="+", metavar="NAME", help="run only these conditions")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--record", type=Path, metavar="DIR",
                        help="also write one bag per condition and trial, DIR/CONDITION/trial_NNN (mtaps score)")
    from mtaps_ros.core.experiment import BACKENDS
    parser.add_argument("--backend", choices=BACKENDS, default=BACKENDS[0],
                        help="the runner's loop: numpy (the reference) or numba (compiled, bit-identical results; "
                             "--record always runs numpy)")


def _run_one(job):
    """One condition in a worker process, with its own progress bar line."""
    from contextlib import nullcontext

    from tqdm import tqdm

    from mtaps_ros.core.experiment import run_condition
    config, name, trials, episodes, seed, position, quiet, record, backend = job
    if record is None:
        recorder = nullcontext()
    else:
        from mtaps_ros.bag.headless import HeadlessRecorder
        recorder = HeadlessRecorder(record, name, config.shared.max_moves, episodes)
    with tqdm(total=episodes, desc=f"{name:>8}", position=position, leave=True, disable=quiet,
              file=sys.stderr) as bar, recorder as observer:
        return run_condition(config, name, trial_ids=range(trials), episodes=episodes, seed=seed,
                             observer=observer, progress=bar, backend=backend)


def run(args):
    from mtaps_ros.core.config import ConfigError, load_config
    from mtaps_ros.core.reports import panel_title, summary_document, write_curves, write_figure, write_summary
    from mtaps_ros.core.gridworld import MapError

    try:
        config = load_config(args.config)
        config.load_grid()
    except (ConfigError, MapError) as error:
        print(f"mtaps experiment: {error}", file=sys.stderr)
        return 2
    for flag in ("trials", "episodes", "jobs"):
        value = getattr(args, flag)
        if value is not None and value < 1:
            print(f"mtaps experiment: --{flag} must be at least 1, not {value}", file=sys.stderr)
            return 2
    if args.seed is not None and args.seed < 0:
        print(f"mtaps experiment: --seed must be >= 0, not {args.seed}", file=sys.stderr)
        return 2
    names = args.conditions or list(config.conditions)
    unknown = [name for name in names if name not in config.conditions]
    if not names or unknown:
        print(f"mtaps experiment: {args.config}: no condition {unknown or names!r} in mtaps.conditions "
              f"(has: {', '.join(config.conditions) or 'none'})", file=sys.stderr)
        return 2
    trials = args.trials or config.trials
    episodes = args.episodes or config.episodes
    seed = config.shared.seed if args.seed is None else args.seed
    if args.record is not None and args.record.exists() and any(args.record.iterdir()):
        print(f"mtaps experiment: --record {args.record} is not empty; bags are never overwritten", file=sys.stderr)
        return 2
    jobs = [(config, name, trials, episodes, seed, position, args.quiet, args.record, args.backend)
            for position, name in enumerate(names)]
    if args.jobs > 1 and len(jobs) > 1:
        import multiprocessing
        with multiprocessing.get_context("fork").Pool(min(args.jobs, len(jobs))) as pool:
            results = pool.map(_run_one, jobs)
    else:
        results = [_run_one(job) for job in jobs]
    args.out.mkdir(parents=True, exist_ok=True)
    document = summary_document(config, results, episodes, seed)
    write_summary(args.out / "summary.json", document)
    if args.record is not None:   # where the runner measured the switch dip, for `mtaps compare` of the bags
        write_summary(args.record / "experiment.json", {"config": document["config"]})
    write_curves(args.out / "curves.csv", results)
    write_figure(args.out / "figure.png", results, panel_title(config, names, trials))
    print(f"wrote {args.out}/summary.json, curves.csv, figure.png")
    return 0

"""Benchmark of the headless runner against honest baselines, side by side in one run on the same work
(by default fig2a: 40 trials x 100 episodes x 3 conditions, from the config to every episode's reward,
moves and Q-difference):
- plain loop: bench/plain_loop.py, a plain-Python scalar loop drawing from numpy's Generator, as a
  researcher would write it;
- compiled loop: the same source compiled by numba (numba's Generator), its compile time reported apart;
  also timed as "compiled kernel", its tables made once outside the timing (the loop alone);
- the runner, numpy path (the reference) and numba backend (core/kernel.py), whose first call (a compile,
  or a load from numba's cache) is reported apart.
Each is timed --rounds times, round-robin (the machine is shared), and its best round kept; env-steps/s =
moves taken / CPU seconds of the process (wall seconds in parentheses). Checked: the numba runner's
results equal the numpy runner's bit for bit; the baselines draw other numbers, so their mean cumulative
reward and final Q-difference are compared with the runner's (within 4 standard errors). Also the wall
time of `mtaps experiment` on three Figure 2 panels per backend (fresh processes, twice each, alternating),
and (--cold) numba's compile times with an empty cache, in a fresh process.

Usage: .venv/bin/python bench/experiment.py [--config FILE] [--rounds N] [--skip-panels] [--cold]"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from plain_loop import as_array, as_list, condition_tables, make_trial_loop, run_trials, unsupported

from mtaps_ros.core.config import config_dir, load_config
from mtaps_ros.core.experiment import run_condition

EXPERIMENTS = config_dir() / "experiments"
LOOPS = ("plain loop", "compiled loop", "compiled kernel", "runner numpy", "runner numba")


def timed(work):
    started = time.perf_counter()
    result = work()
    return time.perf_counter() - started, result


def cpu_and_wall(work):
    """(CPU seconds of this process, wall seconds, result): every loop here runs on one thread, so CPU time
    is its cost, and on this shared machine it varies less than wall time, which waits for other sessions."""
    cpu_started, wall_started = time.process_time(), time.perf_counter()
    result = work()
    return time.process_time() - cpu_started, time.perf_counter() - wall_started, result


def loop_runs(config, plain, compiled):
    """Per loop, a function running every condition once, from the config (each makes its own tables, but
    the compiled kernel, whose tables are made once here): -> {condition: (rewards, q_diff, steps)}."""
    shared, conditions = config.shared, config.conditions
    made_once = {name: condition_tables(config, condition, config.episodes) for name, condition in conditions.items()}

    def baseline(loop, as_buffer, tables=None):
        def run():
            return {name: run_trials(loop, tables[name] if tables else condition_tables(config, condition,
                                                                                        config.episodes),
                                     condition.learner, config.trials, config.episodes, shared.max_moves, shared.seed,
                                     as_buffer)
                    for name, condition in conditions.items()}
        return run

    def runner(backend):
        def run():
            results = {name: run_condition(config, name, backend=backend) for name in conditions}
            return {name: (r.rewards, r.q_diff, r.steps) for name, r in results.items()}
        return run
    return {"plain loop": baseline(plain, as_list), "compiled loop": baseline(compiled, as_array),
            "compiled kernel": baseline(compiled, as_array, made_once), "runner numpy": runner("numpy"),
            "runner numba": runner("numba")}


def first_calls(config, compiled):
    """Seconds of the first call of each compiled loop (compile, or load from the cache), on one episode."""
    tiny = dict(trial_ids=[0], episodes=1)
    name, condition = next(iter(config.conditions.items()))
    kernel_first, _ = timed(lambda: run_condition(config, name, backend="numba", **tiny))
    tables = condition_tables(config, condition, 1)
    loop_first, _ = timed(lambda: run_trials(compiled, tables, condition.learner, 1, 1, config.shared.max_moves, 0,
                                             as_array))
    from mtaps_ros.core.kernel import run_episodes
    return {"runner numba": kernel_first, "compiled loop": loop_first,
            "runner numba from cache": bool(run_episodes.stats.cache_hits)}


def agreement(results):
    """One line per condition and baseline: its mean cumulative reward and final Q-difference against the
    numpy runner's, and whether each is within 4 standard errors of the difference."""
    lines, all_agree = [], True
    for name, (rewards, q_diff, _) in results["runner numpy"].items():
        for loop in ("plain loop", "compiled loop"):
            other_rewards, other_q, _ = results[loop][name]
            for label, mine, theirs in (("cumulative reward", rewards.sum(1), other_rewards.sum(1)),
                                        ("final Q-difference", q_diff[:, -1], other_q[:, -1])):
                error = np.sqrt(mine.var() / len(mine) + theirs.var() / len(theirs))
                agrees = abs(mine.mean() - theirs.mean()) <= 4 * error
                all_agree &= agrees
                lines.append(f"  {name:8} {label:19} runner {mine.mean():9.4f}  {loop} {theirs.mean():9.4f}  "
                             f"({'agree' if agrees else 'DIFFER'}, 4 s.e. = {4 * error:.4f})")
    return lines, all_agree


def time_panels(panels, backend):
    """Wall time of `mtaps experiment` on each panel at full size (--jobs 2), each a fresh process as a user
    runs it (numba's import and cache load included)."""
    mtaps = Path(sys.prefix) / "bin" / "mtaps"
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        for panel in panels:
            subprocess.run([str(mtaps), "experiment", str(EXPERIMENTS / f"{panel}.yaml"), "--out", f"{out}/{panel}",
                            "--jobs", "2", "--quiet", "--backend", backend], check=True, capture_output=True)
        return time.perf_counter() - started


def cold_first_calls(config_path):
    """first_calls() in a fresh process whose numba cache is empty: the compile times."""
    with tempfile.TemporaryDirectory() as cache:
        completed = subprocess.run([sys.executable, __file__, "--config", str(config_path), "--first-calls"],
                                   env={**os.environ, "NUMBA_CACHE_DIR": cache}, capture_output=True, text=True,
                                   check=True)
    return json.loads(completed.stdout)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", type=Path, default=EXPERIMENTS / "fig2a.yaml", help="experiment to measure")
    parser.add_argument("--rounds", type=int, default=5, help="timed rounds of every loop (best kept)")
    parser.add_argument("--skip-panels", action="store_true", help="do not time the three Figure 2 panels")
    parser.add_argument("--cold", action="store_true", help="also measure numba's compile times, empty cache")
    parser.add_argument("--first-calls", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    config = load_config(args.config)
    missing = sorted({option for condition in config.conditions.values() for option in unsupported(condition.learner)})
    if missing:
        print(f"bench/experiment.py: {args.config}: the plain loop does not implement {', '.join(missing)}",
              file=sys.stderr)
        return 2
    plain, compiled = make_trial_loop(lambda function: function), make_trial_loop(numba.njit)
    first = first_calls(config, compiled)
    if args.first_calls:
        print(json.dumps(first))
        return 0
    runs = loop_runs(config, plain, compiled)
    best_cpu, best_wall = dict.fromkeys(LOOPS, float("inf")), dict.fromkeys(LOOPS, float("inf"))
    results = {}
    for _ in range(args.rounds):
        for loop in LOOPS:
            cpu, wall, results[loop] = cpu_and_wall(runs[loop])
            best_cpu[loop], best_wall[loop] = min(best_cpu[loop], cpu), min(best_wall[loop], wall)
    steps = {loop: sum(int(r[2].sum()) for r in results[loop].values()) for loop in LOOPS}
    rate = {loop: steps[loop] / best_cpu[loop] for loop in LOOPS}
    wall_rate = {loop: steps[loop] / best_wall[loop] for loop in LOOPS}
    identical = all(np.array_equal(a, b) for name in config.conditions
                    for a, b in zip(results["runner numpy"][name], results["runner numba"][name]))
    lines, agree = agreement(results)
    print(f"config: {args.config} ({config.trials} trials x {config.episodes} episodes x "
          f"{len(config.conditions)} conditions), best of {args.rounds} rounds; env-steps per CPU second "
          f"(per wall second)")
    for loop in LOOPS:
        print(f"{loop:16} {rate[loop]:12,.0f} env-steps/s  ({wall_rate[loop]:12,.0f})  ({steps[loop]} moves in "
              f"{best_cpu[loop] * 1e3:8.1f} ms CPU)")

    def ratio(top, bottom):
        return f"{rate[top] / rate[bottom]:6.2f}x  ({wall_rate[top] / wall_rate[bottom]:6.2f}x)"
    print(f"runner numba / plain loop:      {ratio('runner numba', 'plain loop')}   (target >= 20x)")
    print(f"runner numba / compiled loop:   {ratio('runner numba', 'compiled loop')}   (target >= 0.3x)")
    print(f"runner numba / compiled kernel: {ratio('runner numba', 'compiled kernel')}   (the loop alone, its "
          "tables made once outside the timing)")
    print(f"runner numpy / plain loop:      {ratio('runner numpy', 'plain loop')}")
    print(f"runner numba / runner numpy:    {ratio('runner numba', 'runner numpy')}")
    from mtaps_ros.core.kernel import run_condition_compiled
    handed_over = sum(run_condition_compiled(config, name, range(config.trials), config.episodes,
                                             config.shared.seed) is None for name in config.conditions)
    print(f"runner numba results equal the numpy runner's bit for bit: {identical}; conditions the kernel "
          f"handed to the numpy path (a step it could not decide): {handed_over} of {len(config.conditions)}")
    print(f"first call, one episode (numba {'cache load' if first['runner numba from cache'] else 'compile'}): "
          f"runner numba {first['runner numba']:.2f} s; compiled loop (not cached, compiles) "
          f"{first['compiled loop']:.2f} s")
    if args.cold:
        cold = cold_first_calls(args.config)
        print(f"numba compile, empty cache, fresh process: runner numba {cold['runner numba']:.2f} s, "
              f"compiled loop {cold['compiled loop']:.2f} s")
    print(f"baselines against the runner (other random numbers): {'all agree' if agree else 'SOME DIFFER'}")
    print("\n".join(lines))
    if not args.skip_panels:
        panels = {backend: [] for backend in ("numpy", "numba", "numpy", "numba")}
        for backend in ("numpy", "numba", "numpy", "numba"):
            panels[backend].append(time_panels(("fig2a", "fig2b", "fig2c"), backend))
        for backend, seconds in panels.items():
            print(f"mtaps experiment fig2a, fig2b, fig2c (40 trials, --jobs 2, --backend {backend}, fresh processes): "
                  f"{' and '.join(f'{s:.1f}' for s in seconds)} s")
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Many teachers at once: what one step of the live learner (a batch of one) costs with 1, 5, 20 and 100
present teachers, side by side in one run, as a ratio to 1 teacher; and the learner's memory against the
bytes of its tables.

A step is what learner_node does for one Action: act (the shaped policy over every present teacher), apply
each teacher's feedback of the step, learn the transition. The feedback is timed two ways: one
`Learner.feedback` call per teacher message (what the node does today), and `Learner.feedback_step`, one
call for the step's messages together. The policy is also timed against a per-teacher loop of
`feedback_policy` calls (the code before the tables were stacked), whose result it must equal bit for bit.

Usage: .venv/bin/python bench/teachers.py [--map-size 50] [--steps 4000] [--teachers 1 5 20 100]
[--q-init shared|copy]"""
import argparse
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from mtaps_ros.core.learner import Learner, LearnerParams  # noqa: E402
from mtaps_ros.core.policy import boltzmann_weights, feedback_policy  # noqa: E402

NUM_ACTIONS = 4


def loop_policy(learner, cells):
    """The policy as a Python loop of numpy calls per present teacher (the reference)."""
    p = learner.params
    product = boltzmann_weights(learner.acting_q().reshape(-1, NUM_ACTIONS).take(cells, axis=0), p.tau)
    for table in learner.feedback_tables():
        product = product * feedback_policy(table.reshape(-1, NUM_ACTIONS).take(cells, axis=0), p.confidence)
    return product / np.add.reduce(product, axis=-1, keepdims=True)


def learner_with(teachers, num_states, q_init, seed=0):
    """A batch-of-one DM-TAPS learner with `teachers` present and some feedback already in their tables."""
    params = LearnerParams(q_init=q_init, confidence=0.8)
    learner = Learner(num_states, NUM_ACTIONS, params)
    for n in range(teachers):
        learner.arrive(f"t{n}", 0)
    learner.begin_episode(0)
    rng = np.random.default_rng(seed)
    for teacher_id in learner.present_teachers():
        states = rng.integers(0, num_states, 200)
        for state, action, value in zip(states, rng.integers(0, NUM_ACTIONS, 200), rng.choice([-1, 1], 200)):
            learner.feedback(teacher_id, [state], [action], [value])
    return learner


def time_steps(learner, steps, num_states, batched, seed=1):
    """Seconds per step of (policy, feedback, learn), each the median over `steps` steps."""
    rng = np.random.default_rng(seed)
    ids = learner.present_teachers()
    states = rng.integers(0, num_states, steps)
    uniforms = rng.random((steps, 2))
    values = rng.choice([-1, 0, 1], (steps, len(ids)))
    timings = np.empty((steps, 3))
    clock = time.perf_counter
    for i in range(steps):
        state = states[i:i + 1]
        t0 = clock()
        action = learner.act(state, uniforms[i:i + 1])
        t1 = clock()
        if batched:
            learner.feedback_step(ids, state, action, values[i])
        else:
            for teacher_id, value in zip(ids, values[i]):
                learner.feedback(teacher_id, state, action, [value])
        t2 = clock()
        learner.learn(state, action, [-0.5], states[(i + 1) % steps:(i + 1) % steps + 1], [False])
        t3 = clock()
        timings[i] = (t1 - t0, t2 - t1, t3 - t2)
    return np.median(timings, axis=0)


def time_policy(learner, steps, num_states):
    """Median seconds of policy_at and of the loop reference; fails unless they agree bit for bit."""
    cells = np.random.default_rng(2).integers(0, num_states, steps)[:, None]
    stacked, loop = np.empty(steps), np.empty(steps)
    clock = time.perf_counter
    for i, cell in enumerate(cells):
        t0 = clock()
        ours = learner.policy_at(cell)
        t1 = clock()
        reference = loop_policy(learner, cell)
        loop[i], stacked[i] = clock() - t1, t1 - t0
        if not np.array_equal(ours, reference):
            sys.exit(f"policy_at differs from the per-teacher loop at cell {cell}")
    return np.median(stacked), np.median(loop)


def memory(teachers, num_states, q_init):
    """(bytes the learner holds, bytes of its tables): tracemalloc's peak-free count after building it."""
    tracemalloc.start()
    before = tracemalloc.get_traced_memory()[0]
    learner = learner_with(teachers, num_states, q_init)
    held = tracemalloc.get_traced_memory()[0] - before
    tracemalloc.stop()
    tables = {id(a): a.nbytes for a in [learner.q_global, learner.f_global]
              + [t for slot in learner.teachers.values() for t in (slot.q, slot.f)]}
    return held, sum(tables.values())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--map-size", type=int, default=50, help="a square map of this side (default 50)")
    parser.add_argument("--steps", type=int, default=4000, help="steps timed per teacher count (default 4000)")
    parser.add_argument("--teachers", type=int, nargs="+", default=[1, 5, 20, 100])
    parser.add_argument("--q-init", choices=["shared", "copy"], default="shared")
    args = parser.parse_args(argv)
    num_states = args.map_size ** 2
    print(f"{args.map_size}x{args.map_size} map, q_init {args.q_init}, median of {args.steps} steps, in us")
    print(f"{'teachers':>8} {'policy':>7} {'loop':>7} {'feedback':>9} {'fb_step':>8} {'learn':>6} "
          f"{'step':>7} {'step_b':>7} {'x1':>5} {'x1_b':>5} {'policy_x1':>9} {'loop_x1':>7} {'MB':>6} "
          f"{'tableMB':>7}")
    base = None
    for teachers in args.teachers:
        learner = learner_with(teachers, num_states, args.q_init)
        policy, loop = time_policy(learner, args.steps, num_states)
        _, feedback, learn = time_steps(learner, args.steps, num_states, batched=False)
        act, feedback_step, learn_b = time_steps(learner, args.steps, num_states, batched=True)
        step, step_b = act + feedback + learn, act + feedback_step + learn_b
        held, table_bytes = memory(teachers, num_states, args.q_init)
        base = base or (step, step_b, policy, loop)
        print(f"{teachers:8d} {policy * 1e6:7.1f} {loop * 1e6:7.1f} {feedback * 1e6:9.1f} {feedback_step * 1e6:8.1f} "
              f"{learn * 1e6:6.1f} {step * 1e6:7.1f} {step_b * 1e6:7.1f} {step / base[0]:5.2f} "
              f"{step_b / base[0]:5.2f} {policy / base[2]:9.2f} {loop / base[3]:7.2f} {held / 1e6:6.2f} "
              f"{table_bytes / 1e6:7.2f}")
    print("step = act + one feedback() per teacher + learn; step_b = act + feedback_step() + learn; "
          "x1 = ratio to the first row's step, x1_b = step_b over it")


if __name__ == "__main__":
    main()

"""Benchmark of bag I/O, measured side by side in one run (docs/DESIGN.md, Bags):

1. Recording. A real recorder process records N Actions that a real rclpy publisher sends over DDS at a
   rising rate (then as fast as it can), with the QoS of DESIGN.md (reliable, keep_last 100); each run
   counts drops (recorded vs sent). The zero-drop throughput is the best recorded msg/s of a run without
   drops. The same CDR bytes, read back from the bag, are then written by the raw `mcap` Writer (chunked,
   uncompressed) and by BagWriter.write alone. Printed: msg/s of each, and the recorder against the raw
   writer (target >= 0.8x) by wall clock and per CPU second of the recorder process.
2. Crash loss. A recorder (flush_period P) records Actions a publisher sends at --crash-rate msg/s and is
   killed with kill -9 at a random moment, --kills times; `mtaps recover` repairs each bag. Printed per
   kill: the Actions sent before the kill that the recovered bag lacks, and how far back before the kill
   the oldest of them was sent (the guarantee: at most P).
3. Scoring. `mtaps score` (mtaps_ros.bag.score.score_bags: reading, decoding, scoring) against rosbags
   reading and decoding every message of the same bags, on the 120 trial bags of a full fig2a
   `mtaps experiment --record` run and on long bags (`--trials 1 --episodes 1000, 2000, 4000`): bag msg/s
   of each, best of 5 runs interleaved, and the ratio (target >= 1x on all), plus the cost per message of
   each against the small bags' (linear growth: flat as the bag grows).

Usage: .venv/bin/python bench/bag_io.py [--parts recording crash scoring] [--messages N] [--rates R ...]
       [--kills K] [--crash-rate R] [--flush-period P] [--long-episodes E] [--domain ID]"""
import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mcap.writer import CompressionType, Writer

from mtaps_ros import domains

ROOT = Path(__file__).resolve().parent.parent
VENV = Path(sys.prefix)
PUBLISHER = ROOT / "test" / "scripts" / "bag_publisher.py"
CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
PARTS = ["recording", "crash", "scoring"]


def cpu_seconds(pid):
    """User + system CPU time of a live process, from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


def ros_env(domain, log_dir):
    from mtaps_ros.wheels import child_environment
    return child_environment(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                             ROS_LOG_DIR=str(log_dir), PYTHONPATH=str(ROOT))


def record_live(work, messages, rate, domain):
    """Run recorder + publisher at `rate` msg/s (0: flat out); returns (bag, sent, recorded, missing steps,
    wall_s, recorder_cpu_s, publisher msg/s)."""
    from mtaps_ros.bag.reader import BagReader

    env = ros_env(domain, work / "ros_log")
    bag = work / f"live_{rate}"
    with open(work / "recorder.log", "w") as recorder_log, open(work / "publisher.log", "w") as publisher_log:
        recorder = subprocess.Popen([VENV / "lib" / "mtaps_ros" / "recorder", "--ros-args", "-p", f"output:={bag}"],
                                    env=env, stdout=recorder_log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            time.sleep(2.0)                     # let it start and join the graph
            cpu_before = cpu_seconds(recorder.pid)
            publisher = subprocess.run([sys.executable, PUBLISHER, "session", "--count", str(messages),
                                        "--rate", str(rate), "--linger", "2"],
                                       env=env, stdout=publisher_log, stderr=subprocess.STDOUT, timeout=600)
            cpu_after = cpu_seconds(recorder.pid)
        finally:
            os.kill(recorder.pid, signal.SIGTERM)
            recorder.wait(30)
    if publisher.returncode != 0 or recorder.returncode != 0:
        sys.exit(f"live run failed: see {work}/publisher.log and {work}/recorder.log")
    sent = [line.split() for line in (work / "publisher.log").read_text().splitlines()
            if line.startswith("SENT /mtaps/action")]
    recorded = list(BagReader(bag).messages(["/mtaps/action"]))
    wall_s = (recorded[-1].log_time_ns - recorded[0].log_time_ns) / 1e9
    publish_s = (int(sent[-1][3]) - int(sent[0][3])) / 1e9
    missing = sorted(set(range(len(sent))) - {m.message.step for m in recorded})
    return bag, len(sent), len(recorded), missing, wall_s, cpu_after - cpu_before, len(sent) / publish_s


def timed(write_all):
    """(wall s, CPU s) of one call, best wall of three."""
    runs = []
    for _ in range(3):
        wall, cpu = time.perf_counter(), time.process_time()
        write_all()
        runs.append((time.perf_counter() - wall, time.process_time() - cpu))
    return min(runs)


def write_raw_mcap(path, payloads, schema_text):
    with open(path, "wb") as stream:
        writer = Writer(stream, compression=CompressionType.NONE)
        writer.start(profile="ros2")
        schema_id = writer.register_schema("mtaps_interfaces/msg/Action", "ros2msg", schema_text.encode())
        channel_id = writer.register_channel("/mtaps/action", "cdr", schema_id)
        for index, (log_time, data) in enumerate(payloads):
            writer.add_message(channel_id, log_time, data, log_time, index)
        writer.finish()


def write_bag(path, payloads):
    from mtaps_ros.bag import qos
    from mtaps_ros.bag.writer import BagWriter

    with BagWriter(path) as writer:
        writer.add_topic("/mtaps/action", "mtaps_interfaces/msg/Action", [qos.profile(depth=100)])
        for log_time, data in payloads:
            writer.write("/mtaps/action", data, log_time)


def bench_recording(work, messages, rates, domain):
    from mtaps_ros.bag import schema
    from mtaps_ros.bag.reader import BagReader

    print(f"recording: live recorder over DDS, {messages} Actions per run")
    best = None
    for rate in rates:
        bag, sent, recorded, missing, wall_s, cpu_s, sent_rate = record_live(work, messages, rate, domain)
        print(f"  publisher asked {rate or 'max':>6} msg/s, sent {sent_rate:6.0f} msg/s: recorded {recorded}/{sent} "
              f"(drops {sent - recorded}) at {recorded / wall_s:6.0f} msg/s, {recorded / cpu_s:6.0f} per recorder CPU s"
              + (f"; missing steps {missing[0]}..{missing[-1]}" if missing else ""))
        if sent == recorded and (best is None or recorded / wall_s > best[1]):
            best = (bag, recorded / wall_s, recorded / cpu_s)
    if best is None:
        sys.exit("every live run dropped messages")
    bag, live_rate, live_per_cpu = best
    payloads = [(m.log_time_ns, m.message) for m in BagReader(bag).messages(["/mtaps/action"], raw=True)]
    text = schema.msgdef_text("mtaps_interfaces/msg/Action")
    counter = iter(range(10**6))
    raw_wall, raw_cpu = timed(lambda: write_raw_mcap(work / f"raw{next(counter)}.mcap", payloads, text))
    bag_wall, _ = timed(lambda: write_bag(work / f"bagwriter{next(counter)}", payloads))
    n = len(payloads)
    raw_rate, raw_per_cpu = n / raw_wall, n / raw_cpu
    print(f"  the same {n} CDR payloads ({len(payloads[0][1])} bytes each), written in one process:")
    print(f"  raw mcap Writer:                        {raw_rate:8.0f} msg/s ({raw_per_cpu:.0f} per CPU s)")
    print(f"  BagWriter.write (the recorder's writes): {n / bag_wall:7.0f} msg/s   ratio {raw_wall / bag_wall:.2f}x")
    print(f"  recorder, zero drops, wall clock:        {live_rate:7.0f} msg/s   ratio {live_rate / raw_rate:.2f}x "
          f"(target >= 0.8x)")
    print(f"  recorder, per its CPU second:            {live_per_cpu:7.0f} msg/s   "
          f"ratio {live_per_cpu / raw_per_cpu:.2f}x")


def bench_crash_loss(work, kills, rate, flush_period, domain):
    from mtaps_ros.bag.reader import BagReader
    from mtaps_ros.bag.recover import recover

    env = ros_env(domain, work / "ros_log")
    print(f"crash loss: recorder (flush_period {flush_period} s) killed with kill -9 while {rate} Actions/s arrive")
    worst_messages, worst_s = 0, 0.0
    for kill in range(kills):
        bag = work / f"killed_{kill}"
        publisher_log = work / f"crash_publisher_{kill}.log"
        with open(publisher_log, "w") as log, open(work / "crash_recorder.log", "w") as recorder_log:
            recorder = subprocess.Popen([VENV / "lib" / "mtaps_ros" / "recorder", "--ros-args", "-p",
                                         f"output:={bag}", "-p", f"flush_period:={flush_period}"],
                                        env=env, stdout=recorder_log, stderr=subprocess.STDOUT,
                                        start_new_session=True)
            publisher = subprocess.Popen([sys.executable, PUBLISHER, "session", "--count", str(rate * 60),
                                          "--rate", str(rate), "--linger", "0"], env=env, stdout=log,
                                         stderr=subprocess.STDOUT, start_new_session=True)
            try:
                deadline = time.monotonic() + 60
                while "SENT /mtaps/action 0 " not in publisher_log.read_text():
                    if time.monotonic() > deadline:
                        sys.exit(f"the crash-loss publisher never started: see {publisher_log}")
                    time.sleep(0.05)
                time.sleep(2.0 + random.random() * 2.0)
                killed_ns = time.time_ns()
                os.kill(recorder.pid, signal.SIGKILL)
                recorder.wait(10)
            finally:
                os.kill(publisher.pid, signal.SIGTERM)
                publisher.wait(30)
        recovery = recover(bag)
        sent = {}
        for line in publisher_log.read_text().splitlines():
            if line.startswith("SENT /mtaps/action "):
                _, _, step, at = line.split()
                sent[int(step)] = int(at)
        kept = {m.message.step for m in BagReader(bag).messages(["/mtaps/action"])}
        lost = [step for step, at in sent.items() if at < killed_ns and step not in kept]
        window_s = (killed_ns - min(sent[step] for step in lost)) / 1e9 if lost else 0.0
        worst_messages, worst_s = max(worst_messages, len(lost)), max(worst_s, window_s)
        print(f"  kill {kill + 1}: {len(kept)} Actions kept, {len(lost)} sent before the kill lost, the oldest "
              f"sent {window_s:.3f} s before it ({'within' if window_s <= flush_period else 'BEYOND'} the flush "
              f"period); {sum(recovery.kept.values())} messages recovered")
    print(f"  worst of {kills}: {worst_messages} Actions lost, reaching {worst_s:.3f} s back "
          f"(flush_period {flush_period} s, {rate} msg/s: at most {int(rate * flush_period)} by the guarantee)")


def rosbags_decode(bags):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader(bags, default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)


def experiment_bags(work, name, *options):
    from mtaps_ros.bag.session import find_bags

    record = work / name
    subprocess.run([VENV / "bin" / "mtaps", "experiment", ROOT / "config" / "experiments" / "fig2a.yaml",
                    "--out", work / f"{name}_out", "--record", record, "--quiet", *options],
                   check=True, stdout=subprocess.DEVNULL)
    return record, find_bags(record)


def bench_scoring(work, long_episodes, runs=5):
    from mtaps_ros.bag.reader import BagReader
    from mtaps_ros.bag.score import score_bags

    sets = [("120 trial bags, fig2a --record", *experiment_bags(work, "small"))]
    for episodes in (long_episodes // 4, long_episodes // 2, long_episodes):    # the cost's growth
        sets.append((f"one long bag, --trials 1 --episodes {episodes}",
                     *experiment_bags(work, f"long{episodes}", "--trials", "1", "--episodes", str(episodes),
                                      "--conditions", "dm_taps")))
    print(f"scoring: mtaps score (read, decode, score) against rosbags (read, decode every message), "
          f"best of {runs}, interleaved")
    per_message = []
    for label, record, bags in sets:
        total = sum(r.message_count for bag in bags for r in BagReader(bag).topics().values())
        size = sum(path.stat().st_size for bag in bags for path in Path(bag).glob("*.mcap"))
        score_runs, rosbags_runs = [], []
        for _ in range(runs):
            start = time.perf_counter()
            score_bags([record])
            score_runs.append(time.perf_counter() - start)
            start = time.perf_counter()
            rosbags_decode(bags)
            rosbags_runs.append(time.perf_counter() - start)
        score_s, rosbags_s = min(score_runs), min(rosbags_runs)
        per_message.append((score_s / total, rosbags_s / total))
        print(f"  {label}: {len(bags)} bags, {total} messages, {size / 1e6:.1f} MB")
        print(f"    mtaps score:         {score_s:6.3f} s ({total / score_s:7.0f} msg/s, {score_s / total * 1e6:5.1f} us/msg; "
              f"runs {min(score_runs):.2f}-{max(score_runs):.2f} s)")
        print(f"    rosbags read+decode: {rosbags_s:6.3f} s ({total / rosbags_s:7.0f} msg/s, "
              f"{rosbags_s / total * 1e6:5.1f} us/msg; runs {min(rosbags_runs):.2f}-{max(rosbags_runs):.2f} s)")
        print(f"    ratio {rosbags_s / score_s:.2f}x (target >= 1x)")
    (small_score, small_rosbags), *longs = per_message
    print("  cost per message against the small bags' (linear growth: flat, near or below 1), long bags of "
          f"{long_episodes // 4}, {long_episodes // 2}, {long_episodes} episodes:")
    print(f"    mtaps score {', '.join(f'{score / small_score:.2f}' for score, _ in longs)}; "
          f"rosbags {', '.join(f'{other / small_rosbags:.2f}' for _, other in longs)}")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--messages", type=int, default=30_000, help="Actions per live run (default 30000)")
    parser.add_argument("--rates", type=int, nargs="+", default=[5000, 10000, 20000, 0],
                        help="publisher rates of the live runs, msg/s, 0 = flat out (default 5000 10000 20000 0)")
    parser.add_argument("--kills", type=int, default=5, help="kill -9 runs of the crash-loss part (default 5)")
    parser.add_argument("--crash-rate", type=int, default=1000, help="Actions/s while killing (default 1000)")
    parser.add_argument("--flush-period", type=float, default=0.5, help="the recorder's flush_period (default 0.5)")
    parser.add_argument("--long-episodes", type=int, default=4000, help="episodes of the long bag (default 4000)")
    parser.add_argument("--parts", nargs="+", choices=PARTS, default=PARTS, help="what to measure (default: all)")
    parser.add_argument("--domain", type=int, default=87, help="ROS_DOMAIN_ID of the live runs (default 87)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_bag_io_") as tmp, domains.hold(args.domain):
        if "recording" in args.parts:
            bench_recording(Path(tmp), args.messages, args.rates, args.domain)
        if "crash" in args.parts:
            bench_crash_loss(Path(tmp), args.kills, args.crash_rate, args.flush_period, args.domain)
        if "scoring" in args.parts:
            bench_scoring(Path(tmp), args.long_episodes)


if __name__ == "__main__":
    main()

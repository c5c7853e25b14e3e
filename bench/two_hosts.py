#!/usr/bin/env python3
"""Teachers on another host, measured: N runs of the demo session with env and learner in one network
namespace and both oracles in the other, over the user-space relay of test/helpers/netns.py (30 ms and 2 % loss each
way by default), each against the same session run locally. Per run: UDP round trip (median) and loss of
200 echoes, whether the lockstep result equals the local run, steps whose feedback_from differs, LOST events
with the link up (false LOSTs), the learner's re-requests and the feedback messages seen twice (answers to
them), and the session's time. Then --paced runs of the demo paced at 4 steps/s: the feedback the teachers
sent (seen on their host) against what the learner applied. Then --cuts runs of a long session with the
link cut for 5 s: LOST time after the cut, false LOSTs, and when the teacher is re-admitted after restore.

Needs root and `ip netns`. Usage: .venv/bin/python bench/two_hosts.py [--runs 10] [--paced 3] [--cuts 3]
[--delay-ms 30] [--loss 0.02]"""
import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "test"))
from helpers import netns  # noqa: E402
from helpers.two_host_sessions import (cut_and_restore, differences, duplicates, learner_log_figures,  # noqa: E402
                               lost_events, paced_across, session_across, session_local)

DEMO = ROOT / "config" / "sessions" / "demo.yaml"


def ros_env(domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               AMENT_PREFIX_PATH=sys.prefix, PYTHONUNBUFFERED="1")
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    return env


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--paced", type=int, default=3)
    parser.add_argument("--cuts", type=int, default=3)
    parser.add_argument("--delay-ms", type=float, default=30.0)
    parser.add_argument("--loss", type=float, default=0.02)
    parser.add_argument("--domain", type=int, default=87, help="ROS_DOMAIN_ID of the local reference runs")
    args = parser.parse_args(argv)
    reason = netns.namespaces_unavailable()
    if reason:
        sys.exit(f"two_hosts: {reason}")
    env = ros_env(args.domain)
    with tempfile.TemporaryDirectory() as tmp:
        local = session_local(env, DEMO, tmp)
    print(f"link: {args.delay_ms:g} ms and {args.loss:.0%} loss each way; demo session, {len(local['transitions'])} "
          f"steps locally")
    print(f"{'run':>3} {'rtt_ms':>7} {'lost/200':>8} {'exit':>4} {'equal':>5} {'fb_from_diff':>12} "
          f"{'false_LOST':>10} {'re-requests':>11} {'dup_feedback':>12} {'seconds':>7}  differences")
    equal_runs = 0
    for run in range(args.runs):
        with netns.TwoHosts(args.delay_ms, args.loss, seed=run) as hosts, tempfile.TemporaryDirectory() as tmp:
            rtts, lost = hosts.ping(200, 0.01)
            code, across, seconds = session_across(hosts, env, DEMO, tmp)
            re_requests = learner_log_figures(Path(tmp) / "across-logs")[0]
        found = differences(local, across) if across and across["statuses"] else {"no result": 1}
        equal_runs += not found
        print(f"{run:3d} {statistics.median(rtts):7.1f} {lost:8d} {code:4d} {str(not found):>5} "
              f"{found.get('steps whose feedback_from differs', 0):12d} "
              f"{len(lost_events(across)) if across else -1:10d} {re_requests:11d} "
              f"{duplicates(across) if across else -1:12d} {seconds:7.1f}  {found or ''}", flush=True)
    print(f"equal to the local run: {equal_runs} of {args.runs}", flush=True)
    print(f"{'paced':>5} {'exit':>4} {'sent':>5} {'applied':>7} {'re-requests':>11}")
    for run in range(args.paced):
        with netns.TwoHosts(args.delay_ms, args.loss, seed=50 + run) as hosts, tempfile.TemporaryDirectory() as tmp:
            measured = paced_across(hosts, env, tmp)
        print(f"{run:5d} {measured['code']:4d} {sum(measured['sent'].values()):5d} "
              f"{sum(measured['applied'].values()):7d} {measured['re_requests']:11d}"
              f"{'' if measured['sent'] == measured['applied'] else '  per teacher differs: ' + str(measured)}",
              flush=True)
    print(f"{'cut':>3} {'LOST_after_cut_s':>16} {'false_LOST':>10} {'readmitted_after_restore_s':>26} {'by':>8} "
          f"{'steps':>6}")
    for run in range(args.cuts):
        with netns.TwoHosts(args.delay_ms, args.loss, seed=100 + run) as hosts, tempfile.TemporaryDirectory() as tmp:
            measured = cut_and_restore(hosts, env, tmp)
        lost_s, back_s = measured["lost_after_cut_s"], measured["readmitted_after_restore_s"]
        print(f"{run:3d} {'never' if lost_s is None else f'{lost_s:.2f}':>16} {measured['false_lost']:10d} "
              f"{'never' if back_s is None else f'{back_s:.2f}':>26} {str(measured['readmitted_by']):>8} "
              f"{measured['steps']:6d}", flush=True)


if __name__ == "__main__":
    main()

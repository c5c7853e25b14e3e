"""A user-space Ethernet link between two TAP devices, with a fixed one-way delay and random loss each way:
what `tc qdisc ... netem` would do (this kernel has no sch_netem).

    python netns_relay.py TAP_A TAP_B --delay-ms 30 --loss 0.02 --seed 1 --max-seconds 300

creates both TAP devices (they exist while this process lives), prints "ready" and forwards frames until
stdin closes, --max-seconds pass or --max-frames were forwarded. Commands on stdin, one a line: `cut`
(drop everything), `restore`, `stats` (prints one JSON line of counters). Only ever reads and writes its
own two devices: traffic stays between what the test attached to them."""
import argparse
import fcntl
import heapq
import json
import os
import random
import select
import struct
import sys
import time

TUNSETIFF = 0x400454CA
IFF_TAP, IFF_NO_PI = 0x0002, 0x1000
MAX_FRAME = 65536


def open_tap(name):
    fd = os.open("/dev/net/tun", os.O_RDWR | os.O_NONBLOCK)
    fcntl.ioctl(fd, TUNSETIFF, struct.pack("16sH", name.encode(), IFF_TAP | IFF_NO_PI))
    return fd


def relay(tap_a, tap_b, delay_s, loss, seed, max_seconds, max_frames):
    rng = random.Random(seed)
    fds = {"a": open_tap(tap_a), "b": open_tap(tap_b)}
    other = {"a": "b", "b": "a"}
    stats = {"a_to_b": 0, "b_to_a": 0, "lost": 0, "cut_dropped": 0}
    queue = []          # (due, order, to_side, frame)
    order = 0
    cut = False
    print("ready", flush=True)
    deadline = time.monotonic() + max_seconds
    stdin = sys.stdin.fileno()
    readers = [fds["a"], fds["b"], stdin]
    side_of = {fds["a"]: "a", fds["b"]: "b"}
    while time.monotonic() < deadline and stats["a_to_b"] + stats["b_to_a"] < max_frames:
        now = time.monotonic()
        while queue and queue[0][0] <= now:
            _, _, to_side, frame = heapq.heappop(queue)
            try:
                os.write(fds[to_side], frame)
            except OSError:
                pass                        # the device is down (its namespace is going): the frame is lost
        timeout = max(0.0, min(queue[0][0] - now, 0.5)) if queue else 0.5
        ready, _, _ = select.select(readers, [], [], timeout)
        for fd in ready:
            if fd == stdin:
                line = sys.stdin.readline()
                if not line:
                    return
                command = line.strip()
                if command == "cut":
                    cut = True
                elif command == "restore":
                    cut = False
                elif command == "stats":
                    print(json.dumps(stats), flush=True)
                continue
            side = side_of[fd]
            for _ in range(256):            # drain, bounded
                try:
                    frame = os.read(fd, MAX_FRAME)
                except BlockingIOError:
                    break
                except OSError:
                    break
                if cut:
                    stats["cut_dropped"] += 1
                elif rng.random() < loss:
                    stats["lost"] += 1
                else:
                    stats[f"{side}_to_{other[side]}"] += 1
                    heapq.heappush(queue, (time.monotonic() + delay_s, order, other[side], frame))
                    order += 1


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("tap_a")
    parser.add_argument("tap_b")
    parser.add_argument("--delay-ms", type=float, default=30.0)
    parser.add_argument("--loss", type=float, default=0.02)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-seconds", type=float, default=300.0)
    parser.add_argument("--max-frames", type=int, default=10_000_000)
    args = parser.parse_args()
    relay(args.tap_a, args.tap_b, args.delay_ms / 1000, args.loss, args.seed, args.max_seconds, args.max_frames)


if __name__ == "__main__":
    main()

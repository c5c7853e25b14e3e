"""Two "hosts" on one machine: two Linux network namespaces, each with a TAP device, joined by the user-space
relay of netns_relay.py (delay and loss each way; `cut` and `restore`). Host A is 10.231.0.1/24, host B
10.231.0.2/24, each with a multicast route 224.0.0.0/4 on its TAP, so DDS discovery runs with
ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET across the link and only there.

Every name starts with PREFIX and the creating pid, so what a crashed earlier run left (its pid gone) is
found and removed before a new link is made; the namespaces, devices and relay are removed on every way out
(`with TwoHosts(...)`, and the pytest fixture's finalizer)."""
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

PREFIX = "mtapsnet"
ADDRESSES = {"a": "10.231.0.1", "b": "10.231.0.2"}
RELAY = Path(__file__).resolve().parent.parent / "scripts" / "netns_relay.py"
UDP_PING = Path(__file__).resolve().parent.parent / "scripts" / "udp_ping.py"
NAME = re.compile(rf"{PREFIX}(\d+)([ab])")
# Fast DDS would carry traffic between the namespaces over shared memory (/dev/shm is one for both), past
# the link: UDP only, so everything between the hosts crosses the relay.
DDS_ENV = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}


def ip(*args, check=True):
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20, check=check)


def namespaces_unavailable():
    """Why namespaces cannot be made here (for a skip), or None."""
    if shutil.which("ip") is None:
        return "no `ip` command (iproute2)"
    if not os.path.exists("/dev/net/tun"):
        return "no /dev/net/tun"
    probe = f"{PREFIX}probe{os.getpid()}"
    made = ip("netns", "add", probe, check=False)
    if made.returncode != 0:
        return f"`ip netns add` fails: {made.stderr.strip()}"
    ip("netns", "del", probe, check=False)
    return None


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_leftovers():
    """Namespaces and devices of earlier runs whose creating process is gone."""
    names = ip("netns", "list", check=False).stdout.split()
    names += [line.split(":")[1].strip().split("@")[0] for line in ip("-o", "link", check=False).stdout.splitlines()]
    for name in set(names):
        match = NAME.fullmatch(name) or (name.startswith(f"{PREFIX}probe") and None)
        if match and not _alive(int(match.group(1))):
            ip("netns", "del", name, check=False)
            ip("link", "del", name, check=False)


class TwoHosts:
    """The namespaces and the relay between them; `run_in(side, argv)` starts a process on a host."""

    def __init__(self, delay_ms=30.0, loss=0.02, seed=0, max_seconds=600.0, multicast=True):
        self.names = {side: f"{PREFIX}{os.getpid()}{side}" for side in "ab"}
        self.delay_ms, self.loss, self.seed, self.max_seconds = delay_ms, loss, seed, max_seconds
        self.multicast = multicast      # False: no multicast route, so discovery needs ROS_STATIC_PEERS
        self.relay = None

    def __enter__(self):
        try:
            self.up()
        except BaseException:
            self.down()
            raise
        return self

    def __exit__(self, *exc):
        self.down()

    def up(self):
        remove_leftovers()
        self.down()
        for name in self.names.values():
            ip("netns", "add", name)
        self.relay = subprocess.Popen(
            [sys.executable, str(RELAY), self.names["a"], self.names["b"], "--delay-ms", str(self.delay_ms),
             "--loss", str(self.loss), "--seed", str(self.seed), "--max-seconds", str(self.max_seconds)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, start_new_session=True)
        if self.relay.stdout.readline().strip() != "ready":
            raise RuntimeError("the relay did not start (is /dev/net/tun usable?)")
        for side, name in self.names.items():          # each TAP device is named after its namespace
            ip("link", "set", name, "netns", name)
            self.exec_ip(side, "link", "set", "lo", "up")
            self.exec_ip(side, "addr", "add", f"{ADDRESSES[side]}/24", "dev", name)
            self.exec_ip(side, "link", "set", name, "up", "multicast", "on" if self.multicast else "off")
            if self.multicast:
                self.exec_ip(side, "route", "add", "224.0.0.0/4", "dev", name)

    def down(self):
        if self.relay is not None and self.relay.poll() is None:
            self.relay.kill()
            self.relay.wait(10)
        for name in self.names.values():
            ip("netns", "del", name, check=False)
            ip("link", "del", name, check=False)

    def exec_ip(self, side, *args):
        return ip("netns", "exec", self.names[side], "ip", *args)

    def argv(self, side, *argv):
        """argv that runs on host `side`."""
        return ["ip", "netns", "exec", self.names[side], *map(str, argv)]

    def command(self, line):
        self.relay.stdin.write(line + "\n")
        self.relay.stdin.flush()

    def cut(self):
        self.command("cut")

    def restore(self):
        self.command("restore")

    def stats(self):
        self.command("stats")
        return json.loads(self.relay.stdout.readline())

    def ping(self, count=200, interval=0.02, port=47999):
        """(round trips in ms, lost) of `count` UDP echoes from A to B (udp_ping.py: no `ping` here)."""
        server = subprocess.Popen([*self.argv("b", sys.executable, UDP_PING, "serve", port, count * interval + 30)],
                                  stdout=subprocess.PIPE, text=True, start_new_session=True)
        try:
            server.stdout.readline()
            done = subprocess.run(self.argv("a", sys.executable, UDP_PING, "ping", ADDRESSES["b"], port, count,
                                            interval), capture_output=True, text=True, timeout=count * 1.1 + 30)
            result = json.loads(done.stdout)
        finally:
            server.kill()
            server.wait(10)
        return result["rtt_ms"], result["lost"]

    def exists(self):
        listed = ip("netns", "list", check=False).stdout.split()
        return any(name in listed for name in self.names.values())

"""Teachers on another host: two network namespaces joined by a user-space relay with delay and loss
(test/helpers/netns.py). env, learner and the session's observer on host A, the oracles on host B."""
import statistics
import subprocess
import sys

import pytest

from helpers import netns
from mtaps_ros.nodes.qos import LIVELINESS_LEASE_S
from helpers.two_host_sessions import (cut_and_restore, differences, lost_events, paced_across, session_across,
                                      session_local)

DEMO = netns.Path(__file__).resolve().parent.parent / "config" / "sessions" / "demo.yaml"
UNAVAILABLE = netns.namespaces_unavailable()
pytestmark = pytest.mark.skipif(UNAVAILABLE is not None, reason=f"network namespaces cannot be made here: "
                                                                f"{UNAVAILABLE}")


@pytest.fixture
def two_hosts(request):
    """A link with the delay and loss given by indirect parametrization (default 30 ms, 2 % each way)."""
    hosts = netns.TwoHosts(**getattr(request, "param", {}))
    request.addfinalizer(hosts.down)
    with hosts:
        yield hosts
    assert not hosts.exists()


@pytest.mark.parametrize("two_hosts", [dict(delay_ms=30, loss=0.02, seed=3)], indirect=True, ids=["link"])
def test_link_delays_loses_cuts_and_restores(two_hosts):
    rtts, lost = two_hosts.ping(100, 0.01)
    assert 60 <= statistics.median(rtts) < 90 and lost < 15
    two_hosts.cut()
    assert two_hosts.ping(5, 0.01) == ([], 5)
    two_hosts.restore()
    assert len(two_hosts.ping(5, 0.01)[0]) >= 3
    stats = two_hosts.stats()
    assert stats["cut_dropped"] >= 5 and stats["a_to_b"] >= 100


def test_leftovers_of_a_dead_run_are_removed():
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    leftover = f"{netns.PREFIX}{dead.pid}a"
    netns.ip("netns", "add", leftover)
    try:
        netns.remove_leftovers()
        assert leftover not in netns.ip("netns", "list").stdout.split()
    finally:
        netns.ip("netns", "del", leftover, check=False)


LOSSY = dict(delay_ms=30, loss=0.02, seed=5)


@pytest.mark.parametrize("two_hosts", [dict(delay_ms=30, loss=0.0), LOSSY], indirect=True, ids=["delay", "lossy"])
def test_a_lockstep_session_across_the_link_equals_the_local_run(two_hosts, ros_env, tmp_path):
    code, across, _ = session_across(two_hosts, ros_env, DEMO, tmp_path)
    assert code == 0 and across is not None
    assert lost_events(across) == []
    assert differences(session_local(ros_env, DEMO, tmp_path), across) == {}


@pytest.mark.parametrize("two_hosts", [LOSSY], indirect=True, ids=["lossy"])
def test_a_paced_session_across_a_lossy_link_applies_every_feedback_sent(two_hosts, ros_env, tmp_path):
    measured = paced_across(two_hosts, ros_env, tmp_path)
    assert measured["code"] == 0
    assert sum(measured["sent"].values()) > 50 and measured["applied"] == measured["sent"], measured


@pytest.mark.parametrize("two_hosts", [LOSSY], indirect=True, ids=["lossy"])
def test_cutting_a_lossy_link_gives_lost_within_lease_plus_one_second_and_restoring_it_readmits(
        two_hosts, ros_env, tmp_path):
    measured = cut_and_restore(two_hosts, ros_env, tmp_path, cut_after_s=4.0, cut_for_s=5.0,
                               watch_after_s=LIVELINESS_LEASE_S + 3.0)
    assert measured["false_lost"] == 0, measured
    assert measured["lost_after_cut_s"] is not None and measured["lost_after_cut_s"] <= LIVELINESS_LEASE_S + 1.0, \
        measured
    assert measured["readmitted_after_restore_s"] is not None, measured


@pytest.mark.parametrize("two_hosts", [dict(LOSSY, multicast=False)], indirect=True, ids=["no_multicast"])
def test_without_multicast_static_peers_make_the_same_session(two_hosts, ros_env, tmp_path):
    """The README's ROS_STATIC_PEERS set-up: no multicast route between (or on) the hosts, each names both."""
    peers = dict(ros_env, ROS_STATIC_PEERS=";".join(netns.ADDRESSES.values()))
    code, across, _ = session_across(two_hosts, peers, DEMO, tmp_path)
    assert code == 0 and across is not None and lost_events(across) == []
    assert differences(session_local(ros_env, DEMO, tmp_path), across) == {}

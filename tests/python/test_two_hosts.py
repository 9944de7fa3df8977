"""The node loop split over two "hosts": two network namespaces joined by a veth pair, plant and
disturbance source on one, controller and analyzer on the other, discovery over the veth
(ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET). The loop must close and give the same LOS RMS as the
single-host lockstep run of the same config and duration (and as `eots simulate`).

The two namespaces are created inside the test's own namespace (tests/run makes it private),
each held by an `unshare --net sleep` child, and have nothing but lo and their veth end: no
route leads outside, so SUBNET discovery still cannot leave the machine.
"""
import os
import sys

import pytest

from nodes_helpers import (
    NetNs, Nodes, assert_rms_equal, eots_simulate, run_lockstep, veth_pair,
)

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("isolated_netns")]

DURATION = 8
HOST_A, HOST_B = "10.99.0.1/24", "10.99.0.2/24"


def _skip_loudly(what, err):
    msg = (f"two-host test cannot build its network namespaces here: {what}: {err}. "
           "It needs root (or an unprivileged user namespace) with unshare/nsenter/ip and veth "
           "support in the kernel.")
    sys.stderr.write(f"\n!!!! SKIPPED: {msg} !!!!\n")
    pytest.skip(msg)


@pytest.fixture
def two_hosts():
    """Two namespaces joined by a veth pair; closed (with their links) afterwards."""
    hosts = []
    try:
        try:
            hosts = [NetNs("host_a"), NetNs("host_b")]
        except OSError as e:
            _skip_loudly("unshare --net", e)
        try:
            veth_pair(hosts[0], hosts[1], HOST_A, HOST_B)
        except OSError as e:
            _skip_loudly("veth pair", e)
        for ns in hosts:
            r = ns.run("ip", "-o", "link", "show")
            links = sorted(line.split(":")[1].strip().split("@")[0]
                           for line in r.stdout.splitlines())
            assert links == ["eots0", "lo"] or links == ["eots1", "lo"], (
                f"{ns.label} has links {links}")
            routes = ns.run("ip", "route", "show").stdout
            assert "default" not in routes, f"{ns.label} has a default route:\n{routes}"
        yield hosts
    finally:
        for ns in hosts:
            ns.close()


def test_loop_over_two_hosts_equals_single_host(tmp_path, ros_domain_id, two_hosts):
    host_a, host_b = two_hosts
    ref = eots_simulate(DURATION)

    # Single host: the test's own namespace, loopback only.
    with Nodes(tmp_path / "single", ros_domain_id) as nodes:
        single = run_lockstep(nodes, tmp_path / "single" / "summary.json", DURATION)
    assert_rms_equal(single, ref, what="single-host lockstep vs eots simulate")

    # Two hosts: discovery over the veth.
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    placement = {
        "gimbal_plant": host_a.prefix,
        "disturbance_source": host_a.prefix,
        "stabilization_controller": host_b.prefix,
        "los_analyzer": host_b.prefix,
    }
    with Nodes(tmp_path / "two", ros_domain_id, env=env) as nodes:
        assert nodes.base_env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
        two = run_lockstep(nodes, tmp_path / "two" / "summary.json", DURATION,
                           placement=placement, ready=lambda: _settle(nodes))
        for axis in ("pan", "tilt"):
            n = two["axes"][axis]["samples"]
            assert n == DURATION * 1000, f"two hosts: {axis}: analyzer counted {n} samples"
        assert two.get("gaps") == 0, f"two hosts: analyzer saw gaps: {two.get('gaps')}"
        assert_rms_equal(two, single, what="two-host lockstep vs single-host lockstep")
        assert_rms_equal(two, ref, what="two-host lockstep vs eots simulate")
        # The loop can only have closed over the veth; check that both ends counted traffic.
        for ns, dev in ((host_a, "eots0"), (host_b, "eots1")):
            rx = _rx_packets(ns, dev)
            assert rx > 100 * DURATION, f"{ns.label}/{dev} received only {rx} packets"


def _rx_packets(ns, dev):
    """RX packet count of dev in ns, from `ip -s link` (sysfs would show the outer netns)."""
    lines = ns.run("ip", "-s", "link", "show", dev).stdout.splitlines()
    for i, line in enumerate(lines):
        if line.strip().startswith("RX:"):
            return int(lines[i + 1].split()[1])
    raise AssertionError(f"no RX statistics for {dev}:\n" + "\n".join(lines))


def _settle(nodes):
    """The three sim-time nodes need a moment to find each other over the veth before the
    plant starts (run.sh's `sleep 1`; SUBNET discovery over a fresh veth is slower)."""
    import time

    time.sleep(2.0)
    nodes.assert_running("before the plant started")

"""Hosts made of network namespaces on one switch: DDS across real links that tests can break.

Each host has its own network stack, hostname and /dev/shm, so Fast DDS cannot take its
shared-memory shortcut: everything crosses the links, which carry only this run's traffic
and lead nowhere else. The switch is a bridge in a namespace of its own; each host hangs on
it by a veth pair. A host's link can be set down and up, and nftables rules on a host drop
a share of its UDP packets or all multicast, as a bad Wi-Fi or a strict switch would.
Creating namespaces needs root, iproute2 and util-linux; `nft` needs Debian's nftables.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import NodeProcess

NEEDS_ROOT = pytest.mark.skipif(
    os.geteuid() != 0 or shutil.which("ip") is None or shutil.which("unshare") is None,
    reason="network namespaces need root, iproute2 and util-linux",
)
NEEDS_NFT = pytest.mark.skipif(
    shutil.which("nft") is None, reason="dropping packets needs nftables (apt install nftables)"
)
DOMAIN = int(os.environ["ROS_DOMAIN_ID"])  # unique per run: names the namespaces and subnet
# Run a command as on a host of its own: the host's /dev/shm (shared by its processes, as on
# a machine) and its hostname, in private mounts. Arguments: hostname, shm folder, command.
AS_HOST = 'mount --bind "$1" /dev/shm && hostname "$0" && shift && exec "$@"'
FILTER_TABLE = "scara"  # the nftables table of a host's rules


@dataclass(frozen=True)
class Host:
    """One network namespace with a veth end ``device`` at ``address`` and its own /dev/shm."""

    netns: str
    device: str
    address: str
    shm: Path

    @property
    def prefix(self) -> list[str]:
        """The command that runs the arguments after it on this host."""
        isolate = ["unshare", "--mount", "--uts", "--propagation", "private"]
        as_host = ["sh", "-c", AS_HOST, self.netns, str(self.shm)]
        return ["ip", "netns", "exec", self.netns, *isolate, *as_host]

    def env(self, **overrides: str) -> dict[str, str]:
        """This run's environment with discovery over the subnet, as between machines."""
        return {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", **overrides}

    def run(self, *argv: str, timeout: float = 90, **env: str) -> subprocess.CompletedProcess:
        """Run ``argv`` on this host to completion; its exit code and output."""
        command = [*self.prefix, *argv]
        return subprocess.run(
            command, capture_output=True, text=True, env=self.env(**env), timeout=timeout
        )

    def start(self, entry_point: str, *args: str, **env: str) -> NodeProcess:
        return NodeProcess(entry_point, *args, env=self.env(**env), prefix=self.prefix)

    def packets_received(self) -> int:
        statistics = f"/sys/class/net/{self.device}/statistics/rx_packets"
        return int(ip("netns", "exec", self.netns, "cat", statistics).stdout)

    def set_link(self, up: bool) -> None:
        """Plug the host's cable in (``up``) or pull it out."""
        ip("-n", self.netns, "link", "set", self.device, "up" if up else "down")

    def drop_udp(self, percent: int) -> None:
        """Drop ``percent`` % of the UDP packets that reach the host, at random (instead of
        any share set before); 0 heals the link. On every host of a link, that is a loss of
        ``percent`` % each way."""
        self.clear_rules()
        if percent:
            self.add_rule(f"meta l4proto udp numgen random mod 100 < {percent} drop")

    def block_multicast(self) -> None:
        """Drop every multicast packet that reaches the host, as a switch that blocks it."""
        self.add_rule("ip daddr 224.0.0.0/4 drop")

    def add_rule(self, rule: str) -> None:
        """Apply the nftables ``rule`` (a match and verdict) to what reaches the host. Only
        on input: a drop on output would fail the sender's call, which a lossy link does not."""
        if self._nft("list", "table", "inet", FILTER_TABLE, check=False).returncode != 0:
            self._nft("add", "table", "inet", FILTER_TABLE)
            hook = "{ type filter hook input priority 0; }"
            self._nft("add", "chain", "inet", FILTER_TABLE, "input", hook)
        self._nft("add", "rule", "inet", FILTER_TABLE, "input", *rule.split())

    def clear_rules(self) -> None:
        """Remove every rule added to the host."""
        self._nft("delete", "table", "inet", FILTER_TABLE, check=False)

    def _nft(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        command = ["ip", "netns", "exec", self.netns, "nft", *args]
        return subprocess.run(command, capture_output=True, text=True, check=check)


def serving(host: Host, *entry_points: str) -> Iterator[dict[str, NodeProcess]]:
    """The nodes ``entry_points`` started on ``host``, for a fixture: after it, each must
    stop cleanly (status 0), so none died on the way."""
    started = {name: host.start(name) for name in entry_points}
    yield started
    for name, node in started.items():
        status, output = node.stop()
        assert status == 0, f"{name} exited with {status}:\n{output}"


def ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=True)


def remove_netns(name: str) -> None:
    subprocess.run(["ip", "netns", "delete", name], capture_output=True)


@contextmanager
def network(tag: str, count: int, shm_root: Path) -> Iterator[list[Host]]:
    """``count`` hosts on one switch, namespaces named by this run's domain and ``tag`` (one
    letter), subnet 10.<tag's code>.<domain>.0/24; removed on exit."""
    subnet = f"10.{ord(tag)}.{DOMAIN}"
    switch = f"scara{DOMAIN}{tag}s"
    hosts = [
        Host(f"scara{DOMAIN}{tag}{n}", "eth0", f"{subnet}.{n}", shm_root / f"shm{tag}{n}")
        for n in range(1, count + 1)
    ]
    names = [switch, *(host.netns for host in hosts)]
    for name in names:
        remove_netns(name)  # left over by a run that was killed
        ip("netns", "add", name)
    try:
        ip("-n", switch, "link", "add", "br0", "type", "bridge")
        ip("-n", switch, "link", "set", "br0", "up")
        for n, host in enumerate(hosts, start=1):
            _plug(host, switch, f"port{n}")
        yield hosts
    finally:
        for name in names:
            remove_netns(name)


def _plug(host: Host, switch: str, port: str) -> None:
    """Join ``host`` to the switch's bridge by a veth pair, with an address and multicast."""
    host.shm.mkdir(parents=True, exist_ok=True)
    ip("-n", switch, "link", "add", port, "type", "veth", "peer", host.device, "netns", host.netns)
    ip("-n", switch, "link", "set", port, "master", "br0")
    ip("-n", switch, "link", "set", port, "up")
    ip("-n", host.netns, "addr", "add", f"{host.address}/24", "dev", host.device)
    for device in ("lo", host.device):
        ip("-n", host.netns, "link", "set", device, "up")
    ip("-n", host.netns, "route", "add", "224.0.0.0/4", "dev", host.device)  # discovery

"""A multi-host test bed on one machine: one Linux network namespace per host, joined by veth pairs on a bridge.

No ROS here: :class:`NetBed` creates (root needed, ``ip`` from iproute2)

* a switch namespace ``<prefix>-sw`` holding a Linux bridge ``br0`` (nothing of the bed
  touches the caller's namespace: no address, no route, no interface there);
* per host a namespace ``<prefix>-<host>`` with ``lo`` up and one interface ``eth0``,
  address ``10.<net>.0.<i>/24`` (i = 1, 2, ... in host order), a route for multicast
  (224.0.0.0/4, DDS discovery) through it; its veth peer ``<host>`` sits on the bridge
  in the switch namespace.

Faults act on the host's port of the switch (:meth:`NetBed.link`, down/up: the host is
cut from every other host at once, as a Wi-Fi drop) or on the host's own interface
(:meth:`NetBed.limit`: a token bucket filter, ``tc qdisc ... tbf``, on its egress, and
the same on its port of the switch, the host's ingress; this kernel has no netem).
:meth:`NetBed.exec_argv` prefixes a command with ``ip netns exec``. Every name the bed
makes starts with its prefix (e.g. ``n12-3fa2``), and :meth:`NetBed.down` removes all
of them (namespaces go with their interfaces); :func:`leftovers` lists a prefix's
namespaces still present. The addresses are private and live only inside these
namespaces: no packet leaves the bridge.

:func:`can_run` says why the bed cannot run here (not root, no ``ip``, no network
namespaces), for tests to skip with that one line.
"""
from __future__ import annotations

import os
import secrets
import shutil
import subprocess
from dataclasses import dataclass, field
from typing import Optional, Sequence

PREFIX = "n12"
# A cut link flushes the interface's neighbours; each packet to a peer then waits in its ARP queue
# (unres_qlen_bytes, 212992 bytes by default) and holds its socket's send buffer for the ~3 s of
# resolution attempts: a full buffer stalled a blocking sender (a robot's plant, 2.8 s) and, with
# Fast DDS's non-blocking sends, dropped its messages to local readers too. A small queue per
# unresolved peer leaves the buffer to the reachable ones.
NEIGH_SYSCTLS = {"unres_qlen_bytes": 4096}


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check)


def can_run() -> Optional[str]:
    """None when the bed can be made here, else the one-line reason why not."""
    if os.geteuid() != 0:
        return "the network-namespace test bed needs root (ip netns add)"
    for tool in ("ip", "tc"):
        if shutil.which(tool) is None:
            return f"the network-namespace test bed needs '{tool}' (iproute2)"
    probe = f"{PREFIX}-probe-{secrets.token_hex(2)}"
    made = _ip("netns", "add", probe, check=False)
    if made.returncode != 0:
        return f"network namespaces unavailable: {made.stderr.strip() or made.returncode}"
    _ip("netns", "del", probe, check=False)
    return None


def namespaces() -> list[str]:
    out = _ip("netns", "list", check=False).stdout
    return [line.split()[0] for line in out.splitlines() if line.strip()]


def leftovers(prefix: str = PREFIX) -> list[str]:
    """Namespaces whose name starts with ``prefix`` (a bed not taken down)."""
    return [n for n in namespaces() if n.startswith(prefix + "-") or n == prefix]


@dataclass
class NetBed:
    """Namespaces ``<prefix>-<host>`` on one bridge; see the module docstring."""

    hosts: Sequence[str]
    prefix: str = field(default_factory=lambda: f"{PREFIX}-{secrets.token_hex(2)}")
    net: int = 0                       # second octet of 10.<net>.0.0/24; 0: derived from the prefix
    up_: bool = False

    def __post_init__(self) -> None:
        self.hosts = list(self.hosts)
        if len(self.hosts) > 250 or len(set(self.hosts)) != len(self.hosts):
            raise ValueError(f"hosts must be distinct and at most 250, got {self.hosts}")
        too_long = [h for h in self.hosts if len(h) > 15]
        if too_long:
            raise ValueError(f"host names must fit an interface name (15 characters): {too_long}")
        if not self.net:
            self.net = 200 + int(self.prefix[-2:], 16) % 50 if self.prefix[-2:].isalnum() else 200

    @property
    def switch(self) -> str:
        return f"{self.prefix}-sw"

    def ns(self, host: str) -> str:
        return f"{self.prefix}-{host}"

    def address(self, host: str) -> str:
        return f"10.{self.net}.0.{self.hosts.index(host) + 1}"

    def up(self) -> "NetBed":
        """Create the switch and every host; on any failure, remove what was made and raise."""
        try:
            _ip("netns", "add", self.switch)
            _ip("-n", self.switch, "link", "set", "lo", "up")
            _ip("-n", self.switch, "link", "add", "br0", "type", "bridge")
            _ip("-n", self.switch, "link", "set", "br0", "up")
            self.up_ = True
            for h in self.hosts:
                ns = self.ns(h)
                _ip("netns", "add", ns)
                # both ends are made inside the host's namespace, then the peer moves to the switch
                _ip("-n", ns, "link", "add", "eth0", "type", "veth", "peer", "name", h)
                _ip("-n", ns, "link", "set", h, "netns", self.switch)
                _ip("-n", self.switch, "link", "set", h, "master", "br0")
                _ip("-n", self.switch, "link", "set", h, "up")
                _ip("-n", ns, "link", "set", "lo", "up")
                _ip("-n", ns, "addr", "add", f"{self.address(h)}/24", "dev", "eth0")
                _ip("-n", ns, "link", "set", "eth0", "up")
                _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", "eth0")
                for key, value in NEIGH_SYSCTLS.items():     # as on a robot computer (docs/multihost.md)
                    subprocess.run(["ip", "netns", "exec", ns, "sysctl", "-qw", f"net.ipv4.neigh.eth0.{key}={value}"],
                                   check=True, capture_output=True, text=True)
        except subprocess.CalledProcessError as exc:
            self.down()
            raise RuntimeError(f"test bed {self.prefix}: '{' '.join(exc.cmd)}' failed: {exc.stderr.strip()}") from None
        return self

    def down(self) -> None:
        """Remove every namespace of the bed (their interfaces go with them); idempotent."""
        for n in leftovers(self.prefix):
            _ip("netns", "del", n, check=False)
        self.up_ = False

    def __enter__(self) -> "NetBed":
        return self.up()

    def __exit__(self, *exc) -> None:
        self.down()

    # ------------------------------------------------------------------ faults
    def link(self, host: str, up: bool) -> None:
        """Cut (``up`` false) or restore host's link: its port on the switch goes down or up."""
        _ip("-n", self.switch, "link", "set", host, "up" if up else "down")

    def limit(self, host: str, kbit: Optional[int], burst_bytes: int = 4096, latency_ms: int = 100) -> None:
        """Limit host's link to ``kbit`` kbit/s both ways (tbf on its eth0 and on its switch port); None lifts it."""
        for ns, dev in ((self.ns(host), "eth0"), (self.switch, host)):
            subprocess.run(["ip", "netns", "exec", ns, "tc", "qdisc", "del", "dev", dev, "root"],
                           capture_output=True, text=True)
            if kbit is not None:
                subprocess.run(["ip", "netns", "exec", ns, "tc", "qdisc", "add", "dev", dev, "root", "tbf",
                                "rate", f"{int(kbit)}kbit", "burst", str(int(burst_bytes)),
                                "latency", f"{int(latency_ms)}ms"], capture_output=True, text=True, check=True)

    def tc_stats(self, host: str) -> str:
        """``tc -s qdisc`` of host's eth0 (sent, dropped, overlimits)."""
        return subprocess.run(["ip", "netns", "exec", self.ns(host), "tc", "-s", "qdisc", "show", "dev", "eth0"],
                              capture_output=True, text=True).stdout

    def exec_argv(self, host: str, argv: Sequence[str]) -> list[str]:
        """``argv`` run inside host's namespace."""
        return ["ip", "netns", "exec", self.ns(host), *argv]


__all__ = ["NetBed", "PREFIX", "can_run", "leftovers", "namespaces"]

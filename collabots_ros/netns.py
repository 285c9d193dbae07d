"""Hosts on one machine, for the tests and benchmarks of a swarm across hosts: network namespaces on a bridge,
all made and removed by their user.

Every host is a namespace with one veth (eth0, 10.213.77.<k>/24) whose peer sits on a bridge in a switch
namespace of its own, so the machine's own namespace gains no interface, address or route. cut()/mend()
take a host's link down and up. close() deletes every namespace (their veths and the bridge go with them),
whatever happened before.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import uuid
from typing import Self

SUBNET = "10.213.77"  # private test subnet, only ever seen inside these namespaces


class NetnsUnavailable(RuntimeError):
    pass


def _ip(*args: str) -> None:
    r = subprocess.run(["ip", *args], check=False, capture_output=True, text=True, timeout=20)
    if r.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {r.stderr.strip()}")


class TestNet:
    def __init__(self, hosts: list[str]):
        if os.geteuid() != 0:
            raise NetnsUnavailable("network namespaces need root")
        if shutil.which("ip") is None:
            raise NetnsUnavailable("iproute2 (ip) is not installed")
        self.prefix = f"cbt{uuid.uuid4().hex[:6]}"
        self.switch = f"{self.prefix}-sw"
        self.made: list[str] = []
        self.hosts: dict[str, str] = {}  # host name -> namespace
        self.addr: dict[str, str] = {}
        try:
            self._add_ns(self.switch)
        except RuntimeError as e:
            self.close()
            raise NetnsUnavailable(f"cannot create a network namespace here ({e})") from None
        try:
            _ip("-n", self.switch, "link", "add", "br0", "type", "bridge", "mcast_snooping", "0")
            _ip("-n", self.switch, "link", "set", "br0", "up")
            for k, h in enumerate(hosts, start=1):
                ns = f"{self.prefix}-{h}"
                self._add_ns(ns)
                port = f"p{k}"
                _ip("-n", ns, "link", "add", "eth0", "type", "veth", "peer", "name", port, "netns", self.switch)
                _ip("-n", self.switch, "link", "set", port, "master", "br0", "up")
                _ip("-n", ns, "addr", "add", f"{SUBNET}.{k}/24", "dev", "eth0")
                _ip("-n", ns, "link", "set", "eth0", "up")
                # SIMPLE discovery multicasts to 239.255.0.1: route it onto the test link
                _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", "eth0")
                self.hosts[h], self.addr[h] = ns, f"{SUBNET}.{k}"
        except Exception:
            self.close()
            raise

    def _add_ns(self, ns: str) -> None:
        _ip("netns", "add", ns)
        self.made.append(ns)
        _ip("-n", ns, "link", "set", "lo", "up")

    def cmd(self, host: str, argv: list[str]) -> list[str]:
        """argv run inside host's namespace (ip netns exec execs it: same pid, signals reach it)."""
        return ["ip", "netns", "exec", self.hosts[host], *argv]

    def cut(self, host: str) -> None:
        _ip("-n", self.hosts[host], "link", "set", "eth0", "down")

    def mend(self, host: str) -> None:
        _ip("-n", self.hosts[host], "link", "set", "eth0", "up")
        _ip("-n", self.hosts[host], "route", "replace", "224.0.0.0/4", "dev", "eth0")

    def close(self) -> list[str]:
        """Delete every namespace made; returns those that could not be deleted."""
        left = []
        for ns in reversed(self.made):
            r = subprocess.run(["ip", "netns", "del", ns], check=False, capture_output=True, text=True, timeout=20)
            if r.returncode != 0:
                left.append(ns)
        self.made = left
        return left

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def leftovers(prefix: str) -> list[str]:
    r = subprocess.run(["ip", "netns", "list"], check=False, capture_output=True, text=True, timeout=20)
    return [line.split()[0] for line in r.stdout.splitlines() if line.startswith(prefix)]

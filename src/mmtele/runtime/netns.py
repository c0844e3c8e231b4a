"""Two hosts on one machine: the robot side, the relay and the operator side each in a network
namespace of its own, joined by veth pairs, so that they talk over a real IP path that is not
loopback (root only: ``ip netns``, ``ip link``).

.. code-block:: text

    operator  10.231.1.2 ==veth== 10.231.1.1  relay  10.231.2.1 ==veth== 10.231.2.2  robot

Each pair is its own /30. The relay listens on both of its addresses; each side connects to the
relay's address on its pair, and nothing routes between the two sides but the relay. Only these
addresses are used, all on links this module made; the namespaces (and with them the veth ends)
are removed on exit, also after an error. Each namespace has its own loopback, so a process in
one cannot reach another's ``127.0.0.1``.

:func:`certificates` makes a throwaway certificate authority and a certificate per host (with its
address as the subject's IP name), with the ``openssl`` command, for TLS on the pairs.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

from mmtele.errors import MmteleError

ROLES = ("operator", "relay", "robot")
SUBNET = "10.231"
"""The pairs' addresses: ``10.231.1.0/30`` (operator to relay), ``10.231.2.0/30`` (relay to
robot). A machine whose own networks use 10.231/16 can pick another with ``subnet``."""


class NamespaceError(MmteleError):
    """Network namespaces cannot be made here (not root, no ``ip``, a kernel without them), or
    one of the commands that build them failed."""


def _ip(*args: str) -> None:
    r = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20)
    if r.returncode != 0:
        raise NamespaceError(f"ip {' '.join(args)}: {r.stderr.strip() or r.returncode}")


def available() -> str | None:
    """Why namespaces cannot be made here, or None when they can (tried, then removed)."""
    if os.geteuid() != 0:
        return "network namespaces need root"
    if shutil.which("ip") is None:
        return "network namespaces need the ip command (iproute2)"
    name = f"mmtele-probe-{os.getpid()}"
    try:
        _ip("netns", "add", name)
    except NamespaceError as exc:
        return str(exc)
    _ip("netns", "del", name)
    return None


@dataclass
class Hosts:
    """Three namespaces joined by two veth pairs (see the module's docstring); a context
    manager. ``address[role]`` is each host's address on its pair (the relay's two under
    ``relay_operator`` and ``relay_robot``); :meth:`wrap` is the prefix that runs a command in a
    role's namespace."""

    tag: str = field(default_factory=lambda: str(os.getpid()))
    subnet: str = SUBNET
    routed: bool = False
    """Also route between the two sides through the relay's namespace (its kernel forwards
    between the pairs): a path of two hops for a benchmark's ping. Off for a teleoperation run,
    whose sides reach each other only through the relay process."""
    names: dict[str, str] = field(init=False)
    address: dict[str, str] = field(init=False)

    def __post_init__(self) -> None:
        self.names = {r: f"mmtele-{r}-{self.tag}" for r in ROLES}
        self.address = {"operator": f"{self.subnet}.1.2", "relay_operator": f"{self.subnet}.1.1",
                        "relay_robot": f"{self.subnet}.2.1", "robot": f"{self.subnet}.2.2"}
        self._made: list[str] = []

    def wrap(self, role: str) -> list[str]:
        return ["ip", "netns", "exec", self.names[role]]

    def __enter__(self) -> Hosts:
        why = available()
        if why is not None:
            raise NamespaceError(why)
        try:
            for role in ROLES:
                _ip("netns", "add", self.names[role])
                self._made.append(self.names[role])
                _ip("-n", self.names[role], "link", "set", "lo", "up")
            for i, (side, here) in enumerate((("operator", "relay_operator"),
                                              ("robot", "relay_robot")), start=1):
                a, b = f"mmt{i}s{self.tag}"[:15], f"mmt{i}r{self.tag}"[:15]
                _ip("link", "add", a, "type", "veth", "peer", "name", b)
                _ip("link", "set", a, "netns", self.names[side])
                _ip("link", "set", b, "netns", self.names["relay"])
                for ns, dev, addr in ((self.names[side], a, self.address[side]),
                                      (self.names["relay"], b, self.address[here])):
                    _ip("-n", ns, "addr", "add", f"{addr}/30", "dev", dev)
                    _ip("-n", ns, "link", "set", dev, "up")
                if self.routed:
                    _ip("-n", self.names[side], "route", "add", "default", "via",
                        self.address[here])
            if self.routed:
                r = subprocess.run([*self.wrap("relay"), "sysctl", "-qw",
                                    "net.ipv4.ip_forward=1"], capture_output=True, text=True,
                                   timeout=20)
                if r.returncode != 0:
                    raise NamespaceError(f"forwarding in the relay's namespace: {r.stderr}")
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Remove the namespaces (their veth ends go with them)."""
        for name in reversed(self._made):
            subprocess.run(["ip", "netns", "del", name], capture_output=True, timeout=20)
        self._made.clear()

    def cut(self, role: str, up: bool = False) -> None:
        """Pull a side's cable (``operator`` or ``robot``) at the relay's end: that pair's veth
        end in the relay's namespace goes down, and whatever either end sends over it is lost,
        as when a cable or a switch port fails. ``up``: plug it back in."""
        dev = f"mmt{1 if role == 'operator' else 2}r{self.tag}"[:15]
        _ip("-n", self.names["relay"], "link", "set", dev, "up" if up else "down")

    def link_bytes(self, role: str) -> dict[str, int]:
        """Bytes received and sent on a side's veth end (``operator`` or ``robot``), from the
        kernel's counters: evidence that the traffic crossed the pair."""
        dev = f"mmt{1 if role == 'operator' else 2}s{self.tag}"[:15]
        out = {}
        for what in ("rx_bytes", "tx_bytes"):
            r = subprocess.run([*self.wrap(role), "cat", f"/sys/class/net/{dev}/statistics/"
                                f"{what}"], capture_output=True, text=True, timeout=20)
            out[what] = int(r.stdout.strip() or 0)
        return out


def certificates(folder: Path, hosts: Hosts) -> dict[str, tuple[Path, Path]]:
    """A certificate authority (``ca.pem``) and, per role, a certificate and key for its
    address(es), in ``folder``; ``{role: (cert, key)}``."""
    if shutil.which("openssl") is None:
        raise NamespaceError("the two-host run makes its test certificates with the openssl "
                             "command, which is not installed")
    folder.mkdir(parents=True, exist_ok=True)

    def run(*args: str) -> None:
        r = subprocess.run(["openssl", *args], cwd=folder, capture_output=True, text=True,
                           timeout=60)
        if r.returncode != 0:
            raise NamespaceError(f"openssl {args[0]}: {r.stderr.strip().splitlines()[-1:]}")

    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes"]
    run("req", "-x509", *ec, "-days", "2", "-subj", "/CN=mmtele two-host CA", "-keyout",
        "ca.key", "-out", "ca.pem")
    ips = {"operator": [hosts.address["operator"]], "robot": [hosts.address["robot"]],
           "relay": [hosts.address["relay_operator"], hosts.address["relay_robot"]]}
    out = {}
    for role in ROLES:
        run("req", *ec, "-subj", f"/CN={role}", "-keyout", f"{role}.key", "-out", f"{role}.csr")
        names = ",".join(f"IP:{ip}" for ip in ips[role])
        (folder / f"{role}.ext").write_text(f"subjectAltName={names}\n"
                                            "extendedKeyUsage=serverAuth,clientAuth\n")
        run("x509", "-req", "-in", f"{role}.csr", "-CA", "ca.pem", "-CAkey", "ca.key",
            "-CAcreateserial", "-days", "2", "-extfile", f"{role}.ext", "-out", f"{role}.pem")
        out[role] = (folder / f"{role}.pem", folder / f"{role}.key")
    return out


__all__ = ["Hosts", "NamespaceError", "available", "certificates"]

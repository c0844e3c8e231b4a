"""Cyclone DDS's receive sockets held to one network device.

Cyclone DDS binds every receive socket to all addresses (0.0.0.0), whatever interface its
configuration names: with one interface its unicast sockets are made with ``bind_to_any`` set,
and no configuration key changes that. A host on the network could then send RTPS to a
participant that speaks only to loopback peers, and DDS traffic carries no tag.

Linux's ``SO_BINDTODEVICE`` restricts a bound socket to the packets that arrive on one device,
and the packets it sends to that device's routes. It can be set after the bind, from any
descriptor of the socket, so it is set here on the sockets the participant's domain has just
opened: ``lo`` for a loopback participant, the named (or the address's) device for one on a
network. Nothing else reads those sockets differently; a packet from another device is dropped
by the kernel as to a closed port (``Udp: NoPorts`` in ``/proc/net/snmp``).

This is written here because neither Cyclone DDS nor its Python binding offers it. Unprivileged
processes may set it since Linux 5.7; elsewhere :func:`pin_new` says why it could not, and the
caller warns.
"""

from __future__ import annotations

import fcntl
import os
import socket
import struct
import sys

SIOCGIFADDR = 0x8915  # Linux's ioctl for a device's IPv4 address


def udp_sockets() -> dict[int, int]:
    """This process's sockets: ``{inode: descriptor}`` (Linux's ``/proc/self/fd``)."""
    out: dict[int, int] = {}
    try:
        names = os.listdir("/proc/self/fd")
    except OSError:
        return out
    for name in names:
        try:
            link = os.readlink(f"/proc/self/fd/{name}")
        except OSError:
            continue  # closed since the listing
        if link.startswith("socket:["):
            out.setdefault(int(link[8:-1]), int(name))
    return out


def device_of(interface: str | None) -> str:
    """The device to hold DDS's sockets to: ``lo`` for loopback (``interface`` None), the name
    itself, or the device that carries an IPv4 ``interface`` address. Raises ``OSError`` if no
    device carries it."""
    if interface is None:
        return "lo"
    if not all(c.isdigit() or c == "." for c in interface):
        return interface
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        for _, name in socket.if_nameindex():
            try:
                req = fcntl.ioctl(probe.fileno(), SIOCGIFADDR,
                                  struct.pack("256s", name.encode()[:15]))
            except OSError:
                continue  # a device without an IPv4 address
            if socket.inet_ntoa(req[20:24]) == interface:
                return name
    raise OSError(f"no network device carries {interface}")


def pin_new(before: dict[int, int], device: str) -> tuple[list[int], str | None]:
    """Hold every UDP socket opened since ``before`` (from :func:`udp_sockets`) to ``device``
    and close it on exec, so that a child process holds none of them. Returns the local ports
    held, and None or the reason one could not be held."""
    if not sys.platform.startswith("linux"):
        return [], f"holding a socket to a device needs Linux, not {sys.platform}"
    ports: list[int] = []
    for inode, fd in udp_sockets().items():
        if inode in before:
            continue
        try:
            s = socket.socket(fileno=os.dup(fd))
        except OSError:
            continue  # closed since the listing
        try:
            if s.type != socket.SOCK_DGRAM or s.family not in (socket.AF_INET, socket.AF_INET6):
                continue
            s.setsockopt(socket.SOL_SOCKET, socket.SO_BINDTODEVICE, device.encode())
            flags = fcntl.fcntl(fd, fcntl.F_GETFD)
            fcntl.fcntl(fd, fcntl.F_SETFD, flags | fcntl.FD_CLOEXEC)
            ports.append(int(s.getsockname()[1]))
        except OSError as exc:
            return ports, f"SO_BINDTODEVICE {device}: {exc.strerror or exc}"
        finally:
            s.close()  # the duplicate only; the option stays on the socket
    return sorted(ports), None


def held_to(fd: int) -> str:
    """The device a socket is held to, or '' if none."""
    s = socket.socket(fileno=os.dup(fd))
    try:
        raw = s.getsockopt(socket.SOL_SOCKET, socket.SO_BINDTODEVICE, 16)
    finally:
        s.close()
    return raw.split(b"\0", 1)[0].decode()


__all__ = ["device_of", "held_to", "pin_new", "udp_sockets"]

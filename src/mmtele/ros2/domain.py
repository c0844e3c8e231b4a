"""A DDS participant on ROS 2's terms: its domain, its network, its topic names and its QoS.

**Deny by default.** With no ``interface`` the participant speaks on loopback only (127.0.0.1,
unicast discovery to itself, no multicast): nothing beyond this machine sees mmtele's topics or
reaches its readers. ``interface: <address or name>`` joins that network with multicast
discovery, as a ROS 2 node on it does. Either way the domain's sockets are held to that one
device (:mod:`mmtele.ros2.pinning`), as Cyclone DDS itself binds them to every address.

**ROS 2's conventions**, which a node on any middleware (rmw_cyclonedds, rmw_fastrtps) expects:

- a topic ``/a/b`` is the DDS topic ``rt/a/b`` (:func:`dds_topic`);
- its type is named ``pkg::msg::dds_::Name_`` (:mod:`mmtele.ros2.types`);
- ROS 2's default QoS for a publisher: reliable, keep last 10, volatile
  (``rmw_qos_profile_default``); its sensor-data QoS for a subscriber: best effort, keep last 5
  (``rmw_qos_profile_sensor_data``), which matches a writer of either reliability.
"""

from __future__ import annotations

import re
import sys
from typing import Any

from mmtele.ros2.pinning import device_of, pin_new, udp_sockets
from mmtele.ros2.types import Ros2Error

_TOPIC = re.compile(r"^/?[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$")


def dds_topic(name: str) -> str:
    """ROS 2's DDS topic of ``name``: ``/force_sensor_ros/Force`` -> ``rt/force_sensor_ros/Force``.
    Raises :class:`Ros2Error` for a name ROS 2 refuses."""
    if not _TOPIC.match(name) or "__" in name:
        raise Ros2Error(f"{name!r} is not a ROS 2 topic name (letters, digits, _ and /, each "
                        "part starting with a letter)")
    return "rt/" + name.lstrip("/")


def config_xml(interface: str | None) -> str:
    """Cyclone DDS's configuration: loopback only (``interface`` None), or ``interface`` (an
    address or a name) with multicast discovery."""
    if interface is None:
        return ("<CycloneDDS><Domain id=\"any\"><General><Interfaces>"
                "<NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
                "<AllowMulticast>false</AllowMulticast></General>"
                "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>"
                "32</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers>"
                "</Discovery></Domain></CycloneDDS>")
    key = "address" if re.match(r"^[0-9.:]+$", interface) else "name"
    return (f"<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface "
            f"{key}=\"{interface}\"/></Interfaces></General></Domain></CycloneDDS>")


_DOMAINS: dict[int, tuple[Any, str | None]] = {}
HELD: dict[int, dict[str, Any]] = {}
"""Per domain: the device its sockets are held to, the ports held, and why not, if not
(:mod:`mmtele.ros2.pinning`)."""


def participant(domain_id: int = 0, interface: str | None = None) -> Any:
    """A participant on ROS 2 domain ``domain_id`` (0 to 232), on loopback unless ``interface``
    says otherwise. A process has one configuration per domain: asking for another on the same
    domain raises :class:`Ros2Error`."""
    try:
        from cyclonedds.domain import Domain, DomainParticipant
    except ImportError:
        raise Ros2Error("ROS 2 topics need cyclonedds: pip install 'mmtele[ros2]'") from None
    if not 0 <= domain_id <= 232:
        raise Ros2Error(f"ROS 2 domain {domain_id} is outside 0..232")
    have = _DOMAINS.get(domain_id)
    if have is not None and have[1] != interface:
        raise Ros2Error(f"domain {domain_id} already runs on {have[1] or 'loopback'} in this "
                        f"process, not on {interface or 'loopback'}")
    if have is not None:
        return DomainParticipant(domain_id)
    try:
        device = device_of(interface)
    except OSError as exc:
        raise Ros2Error(f"ros2.interface {interface!r}: {exc}") from None
    before = udp_sockets()
    _DOMAINS[domain_id] = (Domain(domain_id, config_xml(interface)), interface)
    dp = DomainParticipant(domain_id)
    ports, why = pin_new(before, device)
    HELD[domain_id] = {"device": device, "ports": ports, "not_held": why}
    if why is not None:
        print(f"mmtele: ROS 2 domain {domain_id}: Cyclone DDS listens on every address here "
              f"({why}); a firewall rule in docs/security.md closes it", file=sys.stderr)
    return dp


def default_qos() -> Any:
    """ROS 2's default QoS: reliable, keep last 10, volatile."""
    from cyclonedds.core import Policy, Qos
    from cyclonedds.util import duration

    return Qos(Policy.Reliability.Reliable(duration(milliseconds=100)),
               Policy.History.KeepLast(10), Policy.Durability.Volatile)


def sensor_qos() -> Any:
    """ROS 2's sensor-data QoS: best effort, keep last 5, volatile."""
    from cyclonedds.core import Policy, Qos

    return Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5),
               Policy.Durability.Volatile)


__all__ = ["HELD", "config_xml", "dds_topic", "default_qos", "participant", "sensor_qos"]

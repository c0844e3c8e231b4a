"""The network between the operator side and the robot side: packets and the link."""

from mmtele.channel.network import (
    LinkParams,
    deadband_should_send,
    link_draws,
    link_pop,
    link_send,
    link_state,
    rx_accept,
)
from mmtele.channel.packets import CommandPacket, ParamPacket

__all__ = [
    "CommandPacket",
    "LinkParams",
    "ParamPacket",
    "deadband_should_send",
    "link_draws",
    "link_pop",
    "link_send",
    "link_state",
    "rx_accept",
]

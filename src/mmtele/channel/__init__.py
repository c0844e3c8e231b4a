"""The channel between the two sides: packets, the network, the receiver's rule and the send
policy."""

from mmtele.channel.network import LinkParams, link_draws, link_pop, link_send, link_state
from mmtele.channel.packets import CommandPacket, ParamPacket
from mmtele.channel.policy import deadband_should_send, param_send_due
from mmtele.channel.receiver import packet_age, rx_rule

__all__ = [
    "CommandPacket",
    "LinkParams",
    "ParamPacket",
    "deadband_should_send",
    "link_draws",
    "link_pop",
    "link_send",
    "link_state",
    "packet_age",
    "param_send_due",
    "rx_rule",
]

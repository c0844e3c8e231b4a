"""The network between the operator side and the robot side."""

from mmtele.channel.delay import (
    CommandPacket,
    DelayLine,
    ParamPacket,
    queue_pop_ready,
    queue_push,
)

__all__ = ["CommandPacket", "DelayLine", "ParamPacket", "queue_pop_ready", "queue_push"]

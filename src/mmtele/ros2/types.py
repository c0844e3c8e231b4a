"""ROS 2 message types as Cyclone DDS types, built from ROS 2's own definitions.

A ROS 2 node on any DDS middleware matches a topic by its DDS type name and decodes it by the
type's layout, both fixed by the ``.msg`` definition. rosbags ships those definitions (the
``ROS2_HUMBLE`` typestore); :func:`dds_type` turns one into a Cyclone DDS ``IdlStruct`` class,
field by field and nested types first, so no message is written by hand here:

- the type name is ROS 2's mangling, ``pkg/msg/Name`` -> ``pkg::msg::dds_::Name_``;
- ``float64`` and the other primitives map to the IDL primitives of the same size, ``string`` to
  a string, ``T[]`` to a sequence, ``T[n]`` to an array.

The encoding is then XCDR1 little-endian, the bag's: ``tests/test_ros2.py`` checks that a message
serialised by Cyclone DDS deserialises in rosbags' typestore to the same values, and back to the
same bytes.
"""

from __future__ import annotations

import dataclasses
import types
from functools import cache
from typing import Any

from mmtele.errors import MmteleError


class Ros2Error(MmteleError):
    """A ROS 2 type, topic or participant that cannot be made."""


def dds_name(msgtype: str) -> str:
    """ROS 2's DDS type name of ``msgtype``: ``geometry_msgs/msg/WrenchStamped`` ->
    ``geometry_msgs::msg::dds_::WrenchStamped_``."""
    pkg, kind, name = msgtype.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def _primitives() -> dict[str, Any]:
    import cyclonedds.idl.types as t

    return {"bool": bool, "byte": t.uint8, "char": t.uint8, "int8": t.int8, "uint8": t.uint8,
            "int16": t.int16, "uint16": t.uint16, "int32": t.int32, "uint32": t.uint32,
            "int64": t.int64, "uint64": t.uint64, "float32": t.float32, "float64": t.float64,
            "string": str}


def _field_type(node: Any) -> Any:
    import cyclonedds.idl.types as t
    from rosbags.interfaces import Nodetype

    kind, spec = node
    if kind == Nodetype.BASE:
        name, bound = spec
        if name == "string" and bound:
            return t.bounded_str[bound]  # type: ignore[misc]
        return _primitives()[name]
    if kind == Nodetype.NAME:
        return dds_type(spec)
    if kind == Nodetype.ARRAY:
        sub, length = spec
        return t.array[_field_type(sub), length]  # type: ignore[misc]
    if kind == Nodetype.SEQUENCE:
        sub, bound = spec
        if bound:
            return t.sequence[_field_type(sub), bound]  # type: ignore[misc]
        return t.sequence[_field_type(sub)]  # type: ignore[misc]
    raise Ros2Error(f"a ROS 2 field of kind {kind} has no DDS type here")


@cache
def dds_type(msgtype: str) -> type:
    """The Cyclone DDS type of the ROS 2 message ``msgtype`` (``geometry_msgs/msg/Wrench``)."""
    try:
        from cyclonedds.idl import IdlStruct
    except ImportError:
        raise Ros2Error("ROS 2 topics need cyclonedds: pip install 'mmtele[ros2]'") from None
    from mmtele.bag.messages import typestore

    defs = typestore().fielddefs
    if msgtype not in defs:
        raise Ros2Error(f"{msgtype} is not a ROS 2 Humble message type")
    fields = defs[msgtype][1]
    annotations = {name: _field_type(node) for name, node in fields}
    cls_name = msgtype.split("/")[-1]

    def body(ns: dict[str, Any]) -> None:
        ns["__annotations__"] = annotations
        ns["__module__"] = __name__

    cls = types.new_class(cls_name, (IdlStruct,), {"typename": dds_name(msgtype)}, body)
    return dataclasses.dataclass(cls)


def default(msgtype: str) -> Any:
    """A message of type ``msgtype`` with every field zero or empty."""
    from mmtele.bag.messages import typestore

    return dds_type(msgtype)(**{name: _zero(node)
                                for name, node in typestore().fielddefs[msgtype][1]})


def _zero(node: Any) -> Any:
    from rosbags.interfaces import Nodetype

    kind, spec = node
    if kind == Nodetype.BASE:
        return {"string": "", "bool": False, "float32": 0.0, "float64": 0.0}.get(spec[0], 0)
    if kind == Nodetype.NAME:
        return default(spec)
    if kind == Nodetype.ARRAY:
        return [_zero(spec[0]) for _ in range(spec[1])]
    return []  # a sequence


__all__ = ["Ros2Error", "dds_name", "dds_type", "default"]

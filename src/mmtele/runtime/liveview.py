"""A live view for Foxglove (the ``view`` extra, foxglove-sdk): a websocket server on localhost
that streams what a side is doing, to watch forces and parameters during a run.

Open Foxglove (app or https://app.foxglove.dev), *Open connection*, *Foxglove WebSocket*,
``ws://localhost:8765`` (the port given to ``--foxglove``), and plot, for example,
``/mmtele/operator.finger_force_N`` or ``/mmtele/robot.K``. Each side streams one JSON topic at
``rate`` Hz (default 50: enough to watch, and a tick that streams costs some tens of microseconds
more than one that does not):

- ``/mmtele/operator``: the rendered finger and hand forces, the fade gain, the parameters the
  operator side renders with and their age;
- ``/mmtele/robot``: the measured finger and wrist forces, the gripper width, the current
  estimates with their standard deviations and identifiability bits.

The server listens on 127.0.0.1 only, unless a host is given.
"""

from __future__ import annotations

import math
from typing import Any

from mmtele.errors import MmteleError

OPERATOR_SCHEMA = {
    "type": "object",
    "properties": {name: {"type": "number"} for name in (
        "t", "finger_force_N", "hand_force_x_N", "hand_force_y_N", "hand_force_z_N", "fade",
        "K", "B", "n", "m", "param_age_s")},
}
ROBOT_SCHEMA = {
    "type": "object",
    "properties": {name: {"type": "number"} for name in (
        "t", "finger_force_N", "wrist_force_x_N", "wrist_force_y_N", "wrist_force_z_N",
        "width_m", "K", "B", "n", "m", "K_std", "n_std", "m_std", "flex_flags", "inert_flags")},
}


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


class LiveView:
    """One side's stream: ``publish(k, values)`` every ``period`` ticks."""

    def __init__(self, topic: str, schema: dict[str, Any], port: int, host: str = "127.0.0.1",
                 rate: float = 50.0, tick: float = 1e-3) -> None:
        try:
            import foxglove
        except ImportError:
            raise MmteleError("the live view needs foxglove-sdk: pip install 'mmtele[view]'") \
                from None
        self.server = foxglove.start_server(name="mmtele", host=host, port=port)
        self.channel = foxglove.Channel(topic, schema=schema)
        self.period = max(1, int(round(1.0 / (rate * tick))))
        self.sent = 0

    @property
    def port(self) -> int:
        return int(self.server.port)

    def due(self, k: int) -> bool:
        return k % self.period == 0

    def publish(self, values: dict[str, float], log_time_ns: int | None = None) -> None:
        self.channel.log({k: _num(v) for k, v in values.items()}, log_time=log_time_ns)
        self.sent += 1

    def close(self) -> None:
        self.server.stop()

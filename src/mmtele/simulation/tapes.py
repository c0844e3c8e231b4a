"""Tapes: what a simulated run draws or samples ahead of its ticks, held in rings.

A simulated run needs, per tick, the operator's script (position, velocity, acceleration and the
grip's width and rate), the sensors' unit-normal draws, and per packet each link's random draws.
Drawn for the whole run at once they cost 220 bytes a tick, 19 GB for a day at 1 kHz. Instead
each is a ring of :data:`RING` rows that the compiled loop reads at row ``k % RING`` (the
script, the sensors) or at its draw counter (the links), and that :meth:`Tapes.fill` writes
ahead of the ticks, a piece of at most :data:`PIECE` ticks at a time, between the loop's calls.

A row depends on its tick (or packet) alone, not on how the run is cut into pieces:
- the script is a function of time;
- the sensors' draws come from one stream, in tick order, as one big draw gives them;
- each link's five draws per packet come from five streams of their own, in packet order.

So a run gives the same record to the bit however it is advanced (``tests/test_tapes.py``).
"""

from __future__ import annotations

import numpy as np

from mmtele.backends.sim_device import Script, SimDevice
from mmtele.backends.sim_robot import SimRobot
from mmtele.channel.network import N_DRAW, Draw, LinkStat, LinkState
from mmtele.physics.script import GripSegment, MotionSegment, script_operator
from mmtele.scenario import Scenario
from mmtele.seam import N_SENSOR

RING = 1 << 14
"""Rows of a tape (16 s at 1 kHz): 2.3 MB for the script, the sensors' and both links' draws."""

PIECE = RING // 4
"""The most ticks the loop runs between two fills: a fill writes a piece ahead of the ticks
and never over a row the loop has yet to read."""

_NORMAL = (Draw.JITTER, Draw.DUP_JITTER)


def ring_rows(n: int) -> int:
    """Rows of a tape for a run of ``n`` ticks (a short run's tapes hold it whole)."""
    return min(max(n, 1), RING)


class _ScriptTape:
    def __init__(self, sc: Scenario, script: Script) -> None:
        op = sc.operator
        self.sc, self.script = sc, script
        self.args = (sc.duration, sc.dt, np.array(sc.robot.start_position),
                     [MotionSegment(m.start, m.duration, m.frequency, m.amplitude, m.phase,
                                    m.ramp) for m in op.motion],
                     op.hold_width,
                     [GripSegment(g.start, g.duration, g.frequency or 0.0, g.amplitude,
                                  g.ramp, g.shape == "hold") for g in op.grip])
        self.done = 0  # samples written

    def fill(self, k_end: int) -> None:
        k_end = min(k_end, self.script.n)
        if k_end <= self.done:
            return
        traj = script_operator(*self.args, ticks=(self.done, k_end))
        rows = np.arange(self.done, k_end) % self.script.p.shape[0]
        sp = self.script
        sp.p[rows], sp.v[rows], sp.a[rows] = traj.p, traj.v, traj.a
        sp.w[rows], sp.wdot[rows] = traj.w, traj.wdot
        self.done = k_end


class _NoiseTape:
    def __init__(self, sc: Scenario, noise: np.ndarray) -> None:
        self.rng = np.random.default_rng(sc.seed)
        self.noise = noise
        self.done = 0

    def fill(self, k_end: int) -> None:
        if k_end <= self.done:
            return
        rows = np.arange(self.done, k_end) % self.noise.shape[0]
        self.noise[rows] = self.rng.standard_normal((k_end - self.done, N_SENSOR))
        self.done = k_end


class _DrawTape:
    """One link's draws: packet ``j`` at row ``j % rows``, where the link's draw counter is."""

    def __init__(self, sc: Scenario, direction: int, link: LinkState) -> None:
        self.rngs = [np.random.default_rng([sc.seed, 1, direction, c]) for c in range(N_DRAW)]
        self.link = link
        self.done = 0  # packets drawn

    def used(self) -> int:
        st = self.link.stat
        return int(st[LinkStat.SENT] - st[LinkStat.OUTAGE])

    def fill(self, ticks: int) -> None:
        """Draws for every packet the next ``ticks`` ticks can send (one a tick at most)."""
        end = self.used() + ticks + 1
        if end <= self.done:
            return
        d = self.link.draws
        n = end - self.done
        rows = np.arange(self.done, end) % d.shape[0]
        for c, rng in enumerate(self.rngs):
            d[rows, c] = rng.standard_normal(n) if c in _NORMAL else rng.random(n)
        self.done = end


class Tapes:
    """The tapes of a simulated run's blocks (any of them may be absent: a live side has one
    block). :meth:`fill` before the loop runs ticks ``k0`` to ``k1``."""

    def __init__(self, sc: Scenario, robot: SimRobot | None = None,
                 device: SimDevice | None = None, links: tuple[LinkState, ...] = ()) -> None:
        self.sc = sc
        self.tapes_k: list[_ScriptTape | _NoiseTape] = []
        if device is not None:
            self.tapes_k.append(_ScriptTape(sc, device.script))
        if robot is not None:
            self.tapes_k.append(_NoiseTape(sc, robot.sensors.noise))
        self.draws = [_DrawTape(sc, i, link) for i, link in enumerate(links)]
        self.fill(0, min(PIECE, sc.n_ticks))

    def fill(self, k0: int, k1: int) -> None:
        """Write every row ticks ``k0`` to ``k1 - 1`` read (``k1 - k0 <= PIECE``)."""
        if k1 - k0 > PIECE:
            raise ValueError(f"a piece of {k1 - k0} ticks is longer than the tapes allow")
        for tape in self.tapes_k:
            tape.fill(k1)
        for dt in self.draws:
            dt.fill(k1 - k0)

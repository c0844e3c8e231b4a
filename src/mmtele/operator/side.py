"""The operator side: one bundle of parameters and state, and the side's steps around its device.

Ports (per tick ``k``):

- in from the device backend: a :class:`~mmtele.seam.DeviceState` row (``ds``);
- in from the channel: the newest packet taken (``params``: a parameter packet under MMT, a force
  packet under a classic architecture) and its age (:func:`mmtele.channel.receiver.packet_age`);
- out to the device backend: a :class:`~mmtele.seam.DeviceCommand` row (``force``);
- out to the channel: a command packet (:func:`command_packet`), the device's pose and grip;
- out to the record: the rendered forces ``rend`` (:class:`~mmtele.operator.render.Render`), the
  fade gain, the ports' energies.

A tick is::

    <device backend fills ds>
    command_packet(op, seq, t, out)     the command that goes out now
    operator_step(op, age)              render, fade on link loss, observe energy -> op.force
    <device backend renders op.force>

Rendering is open-loop from the device's acceleration (:func:`~mmtele.operator.render.render_step`)
for a position source, passive through a proxy (:mod:`mmtele.operator.coupling`) when a hand
closes the loop, or a classic architecture's operator end (:mod:`mmtele.baselines`). Then the
device's limits (:func:`~mmtele.operator.render.clamp_to_device`), the link-loss fade, the slew
limit (:func:`~mmtele.operator.render.slew`: the device's force moves at most
``RenderParams.grip_slew`` / ``hand_slew`` [N] per tick, whatever came before it) and the
passivity observers (:mod:`mmtele.operator.safety`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from mmtele.baselines.architectures import (
    ARCH_MMT,
    ArchParams,
)
from mmtele.channel.packets import CommandPacket
from mmtele.models.relaxing import N_GRID
from mmtele.operator.baselines import operator_account, operator_command, operator_render
from mmtele.operator.coupling import CouplingParams, Rendered, render_coupled
from mmtele.operator.render import Render, RenderParams, clamp_to_device, render_step, slew
from mmtele.operator.safety import fade_step, po_step, smooth_gain
from mmtele.seam import DeviceCommand, DeviceState


class OperatorTickConfig(NamedTuple):
    h: float  # step [s]
    link_timeout: float  # parameters older than this fade the forces out [s]
    fade_time: float  # how long the fade takes [s]
    coupled: int  # 1: render through the proxy (a hand closes the loop); 0: open loop
    arch: int  # ARCH_MMT, or a classic architecture of mmtele.baselines


class OperatorSide(NamedTuple):
    """Everything the operator side holds."""

    cfg: OperatorTickConfig
    rp: RenderParams  # the device's scaling and limits, and the local models' gravity
    cp: CouplingParams
    ap: ArchParams
    end: NDArray[np.float64]  # the architecture's operator end (OperatorEnd)
    rendered: NDArray[np.float64]  # the proxy and the rendered parameters (Rendered)
    fade: NDArray[np.float64]  # (1,) the link-loss fade state
    po_energy: NDArray[np.float64]  # (2,) passivity observers: hand port, finger port [J]
    params: NDArray[np.float64]  # the newest packet taken
    have: NDArray[np.int64]  # (1,) 1 once a packet has been taken
    ds: NDArray[np.float64]  # the device's state this tick (DeviceState)
    rend: NDArray[np.float64]  # the rendered forces (Render)
    force: NDArray[np.float64]  # the command to the device (DeviceCommand)
    slewed: NDArray[np.float64]  # (2,) ticks the slew limit held the finger, the handle back


@njit(cache=True, inline="always")
def command_packet(op: OperatorSide, seq: float, t: float, out: NDArray[np.float64]) -> None:
    """The command ``seq`` stamped ``t`` [s]: the device's pose and grip, and what the
    architecture adds."""
    ds = op.ds
    out[CommandPacket.SEQ] = seq
    out[CommandPacket.STAMP] = t
    for i in range(3):
        out[CommandPacket.P + i] = ds[DeviceState.P + i]
        out[CommandPacket.V + i] = ds[DeviceState.V + i]
    out[CommandPacket.W] = ds[DeviceState.W]
    out[CommandPacket.WDOT] = ds[DeviceState.WDOT]
    # what the operator feels of the model (the quintic can round to one ulp above 1)
    out[CommandPacket.GAIN] = min(1.0, smooth_gain(op.fade[0]))
    if op.cfg.arch != ARCH_MMT:
        operator_command(op.cfg.arch, op.end, ds, op.ap, out)


@njit(cache=True, inline="always")
def operator_step(op: OperatorSide, age: float) -> float:
    """Render from the newest packet (``age`` [s] old; inf: none yet), fade on link loss,
    observe both ports' energy; the forces for the device go to ``op.force``. Returns the fade
    gain."""
    cfg, ds, rend = op.cfg, op.ds, op.rend
    have = op.have[0] == 1
    if cfg.arch != ARCH_MMT:
        operator_render(cfg.arch, op.end, ds, op.params, have, op.ap, cfg.h, rend)
        clamp_to_device(op.rp, rend)
    elif cfg.coupled:
        render_coupled(op.rendered, ds, op.params, have, op.cp, op.rp, cfg.h, rend)
    else:
        render_step(op.params, have, ds[DeviceState.W], ds[DeviceState.WDOT],
                    ds[DeviceState.A:DeviceState.A + 3], op.rp, rend,
                    op.rendered[Rendered.U:Rendered.U + N_GRID])
    gain = fade_step(op.fade, age, cfg.link_timeout, cfg.fade_time, cfg.h)
    # then the slew limit, from what the device was told last tick (op.force still holds it);
    # not on a classic architecture (simulation only), whose own passivity controller must
    # have the last word on the force (TDPA's energy balance would not close otherwise)
    rp = op.rp
    mmt = cfg.arch == ARCH_MMT
    target = rend[Render.F_FINGER] * gain
    f = slew(op.force[DeviceCommand.F_FINGER], target, rp.grip_slew) if mmt else target
    if f != target:
        op.slewed[0] += 1.0
    rend[Render.F_FINGER] = f
    f3 = op.force[DeviceCommand.F_HAND:DeviceCommand.F_HAND + 3]
    held = False
    for i in range(3):
        target = rend[Render.F_HAND + i] * gain
        rend[Render.F_HAND + i] = slew(f3[i], target, rp.hand_slew) if mmt else target
        held = held or rend[Render.F_HAND + i] != target
        f3[i] = rend[Render.F_HAND + i]
    if held:
        op.slewed[1] += 1.0
    op.force[DeviceCommand.F_FINGER] = rend[Render.F_FINGER]
    po_step(op.po_energy, 0, f3, ds[DeviceState.V:DeviceState.V + 3], cfg.h)  # out of the handle
    # the finger force opens: +w
    po_step(op.po_energy, 1, op.force[DeviceCommand.F_FINGER:DeviceCommand.F_FINGER + 1],
            ds[DeviceState.WDOT:DeviceState.WDOT + 1], cfg.h)
    if cfg.arch != ARCH_MMT:
        operator_account(op.end, ds, f3, rend[Render.F_FINGER], cfg.h)
    return gain

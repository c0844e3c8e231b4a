"""The simulated operator's intent: sinusoid segments of the handle in the horizontal plane, and a
grip, which the simulated device backend follows (:mod:`mmtele.backends.sim_device`).

The operator is a position source here: the handle's position ``p_m_W`` [m], velocity and
acceleration follow the script exactly, in the robot's workspace coordinates (the device-to-robot
position scale is applied before). Each motion segment adds::

    p(t) = A e(t - t0) sin(2 pi f (t - t0) + phi)     per horizontal axis

with an envelope ``e`` that ramps in and out over ``ramp_s`` with zero slope and curvature at
its ends, so that acceleration never steps. The grip is a commanded gripper width: held at
``hold_width`` [m], plus squeeze segments ``-A e(t - t0) sin(2 pi f (t - t0))`` that squeeze and
release the object around the held width, or hold segments ``-A e(t - t0)`` that squeeze once
(over the ramp), hold and release. Velocity and acceleration are the analytic derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class MotionSegment:
    """A sinusoid of the handle in the horizontal plane."""

    start_s: float
    duration_s: float
    frequency_hz: float
    amplitude_m: tuple[float, float]  # along x and y [m]
    phase_rad: tuple[float, float] = (0.0, 0.0)
    ramp_s: float = 1.0


@dataclass(frozen=True)
class GripSegment:
    """A squeeze-and-release sinusoid of the gripper width around the held width, or (with
    ``hold``) one squeeze by the amplitude, held to the segment's end and released."""

    start_s: float
    duration_s: float
    frequency_hz: float  # unused by a hold
    amplitude_m: float  # width amplitude [m]
    ramp_s: float = 1.0
    hold: bool = False


@dataclass(frozen=True)
class OperatorTrajectory:
    """The sampled script. Shapes: ``t`` (N,), ``p``/``v``/``a`` (N, 3), ``w``/``wdot`` (N,)."""

    t: NDArray[np.float64]
    p: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    w: NDArray[np.float64]
    wdot: NDArray[np.float64]


def _envelope(
    tau: NDArray[np.float64], duration: float, ramp: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Window over [0, duration] that ramps in and out over ``ramp`` with the quintic
    ``10 u^3 - 15 u^4 + 6 u^5`` ("smootherstep"), and its first two derivatives.

    Value, slope and curvature are all zero at the ends, so the handle's acceleration never steps
    (a raised cosine's curvature does not vanish at its ends: the acceleration would jump there
    and shake the object between the fingers, as a hand does not)."""
    e = np.zeros_like(tau)
    de = np.zeros_like(tau)
    dde = np.zeros_like(tau)
    ramp = min(ramp, 0.5 * duration)
    inside = (tau >= 0.0) & (tau <= duration)
    e[inside] = 1.0
    if ramp > 0.0:
        for r, sgn in ((tau, 1.0), (duration - tau, -1.0)):
            m = inside & (r < ramp)
            u = r[m] / ramp
            e[m] = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)  # smootherstep
            de[m] = sgn * 30.0 * u**2 * (1.0 - u) ** 2 / ramp
            dde[m] = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / ramp**2
    return e, de, dde


def _sine_segment(
    t: NDArray[np.float64], t0: float, T: float, f: float, A: float, phi: float, ramp: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``A e(t - t0) sin(2 pi f (t - t0) + phi)`` and its first two time derivatives."""
    tau = t - t0
    e, de, dde = _envelope(tau, T, ramp)
    w = 2.0 * np.pi * f
    s = np.sin(w * tau + phi)
    c = np.cos(w * tau + phi)
    y = A * e * s
    dy = A * (de * s + e * w * c)
    ddy = A * (dde * s + 2.0 * de * w * c - e * w * w * s)
    return y, dy, ddy


def script_operator(
    duration_s: float,
    dt_s: float,
    start_W: NDArray[np.float64],
    motion: list[MotionSegment],
    hold_width_m: float,
    grip: list[GripSegment],
    ticks: tuple[int, int] | None = None,
) -> OperatorTrajectory:
    """Sample the operator's script at every tick of a run of ``duration_s``, or at ticks
    ``ticks = (k0, k1)`` only: a sample depends on its tick alone, so a long run is sampled a
    piece at a time (:mod:`mmtele.simulation.tapes`) with the same values as all at once."""
    k0, k1 = (0, int(round(duration_s / dt_s))) if ticks is None else ticks
    n = k1 - k0
    t: NDArray[np.float64] = np.arange(k0, k1, dtype=np.float64) * dt_s
    p = np.tile(np.asarray(start_W, dtype=float), (n, 1))
    v = np.zeros((n, 3))
    a = np.zeros((n, 3))
    for seg in motion:
        for axis in (0, 1):
            y, dy, ddy = _sine_segment(
                t, seg.start_s, seg.duration_s, seg.frequency_hz, seg.amplitude_m[axis],
                seg.phase_rad[axis], seg.ramp_s,
            )
            p[:, axis] += y
            v[:, axis] += dy
            a[:, axis] += ddy
    w = np.full(n, float(hold_width_m))
    wdot = np.zeros(n)
    for g in grip:
        if g.hold:
            e, de, _ = _envelope(t - g.start_s, g.duration_s, g.ramp_s)
            y, dy = g.amplitude_m * e, g.amplitude_m * de  # A e(t - t0): squeezed, held, released
        else:
            y, dy, _ = _sine_segment(
                t, g.start_s, g.duration_s, g.frequency_hz, g.amplitude_m, 0.0, g.ramp_s
            )
        w -= y
        wdot -= dy
    return OperatorTrajectory(t=t, p=p, v=v, a=a, w=w, wdot=wdot)

"""A Force Dimension omega.7 (or sigma.7, lambda.7) as the operator's device, through the SDK.

A :class:`~mmtele.seam.DeviceBackend` on ``forcedimension-core``, the Python bindings of
the Force Dimension SDK (``pip install 'mmtele[omega]'``; LGPL-3.0, loaded only when this backend
is used). The bindings load the SDK's own library (``libdrd``), which is proprietary and comes
with the device: :func:`load_dhd` names what is missing in one line, before anything starts.

**Reading** (:meth:`OmegaDevice.read`, units SI as the SDK gives them): the handle's position and
velocity (``dhdGetPosition``, ``dhdGetLinearVelocity``, [m], [m/s], device frame), the gripper's
gap and its rate (``dhdGetGripperGap``, ``dhdGetGripperLinearVelocity``). In the robot's world
frame::

    p_W = origin + scale R p_dev          R: a turn of ``yaw`` about z
    v_W = scale R v_dev
    a_W += alpha (dv_W / h - a_W)         alpha = 1 - exp(-2 pi f_c h)
    w = grip_offset + grip_scale gap,   wdot = grip_scale gapdot

The device's frame has x towards the operator, y to the operator's right and z up; at the
default ``yaw`` of 180 degrees an operator standing behind the robot pushes the handle away to
move the robot forward. The SDK gives no acceleration, which the rendered hand force needs: it is
the velocity's derivative through a first-order low-pass at ``accel_cutoff``. A read the SDK
reports as failed (a negative return) or that is not finite keeps the last good state and is
counted (:attr:`OmegaDevice.bad_reads`).

**Writing** (:meth:`OmegaDevice.write`): the handle force rotated into the device frame,
``f_dev = R^T f_W``, its magnitude clamped to the hand limit, the gripper force clamped to the
grip limit, non-finite values replaced by zero, then ``dhdSetForceAndGripperForce``. The
limits are the scenario's (``operator_side.hand_force_limit``,
``operator_side.grip_force_limit``), lowered to the device's own maxima; the SDK's own
saturation is set to the same hand limit (``dhdSetMaxForce``), so a force above it is clamped twice.

**Start and stop** (:meth:`OmegaDevice.start`, :meth:`OmegaDevice.stop`, or ``with``): open the
first device, refuse one without a gripper, turn gravity compensation on, set the force limit,
command zero force, then enable forces; at the stop command zero force, disable forces and
close. A stop always runs, also after an error.
"""

from __future__ import annotations

import importlib
import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mmtele.errors import MissingExtraError
from mmtele.seam import BackendError, DeviceBackend, DeviceCommand, DeviceState

GRIPPER_DEVICES = ("OMEGA7_RIGHT", "OMEGA7_LEFT", "SIGMA7_RIGHT", "SIGMA7_LEFT",
                   "LAMBDA7_RIGHT", "LAMBDA7_LEFT")
"""Device types with an active gripper (``forcedimension_core.constants.DeviceType`` names)."""


class DeviceError(BackendError):
    """The haptic device could not be opened or driven."""


def load_dhd() -> Any:
    """``forcedimension_core.dhd``, or :class:`MissingExtraError` in one line naming what to
    install: the bindings (the omega extra) or the SDK's library they load."""
    import contextlib
    import io

    said = io.StringIO()  # the bindings print their own note on a failed load: ours replaces it
    try:
        with contextlib.redirect_stderr(said):
            return importlib.import_module("forcedimension_core.dhd")
    except ModuleNotFoundError:
        raise MissingExtraError(
            "the omega device needs the omega extra (forcedimension-core), which is not "
            "installed: pip install 'mmtele[omega]'") from None
    except (ImportError, OSError):
        raise MissingExtraError(
            "the omega device needs the Force Dimension SDK's library (libdrd), which "
            "forcedimension-core could not load: install the SDK that came with the device "
            "and set FDSDK to its folder (or put libdrd.so on LD_LIBRARY_PATH)") from None


def yaw_matrix(yaw: float) -> NDArray[np.float64]:
    """The turn by ``yaw`` [rad] about z, device frame to world frame (3, 3)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class OmegaDevice(DeviceBackend):
    """A Force Dimension device with a gripper as a device backend. ``cfg``: the scenario's
    ``operator_side.device``; ``origin``: the world point [m] its centre maps to; ``hand_limit``,
    ``grip_limit`` [N]; ``dt``: the tick [s]; ``dhd``: the bindings' ``dhd`` module (None: load
    it)."""

    def __init__(self, cfg: Any, origin: tuple[float, float, float], hand_limit: float,
                 grip_limit: float, dt: float, dhd: Any = None) -> None:
        self.dhd = dhd if dhd is not None else load_dhd()
        self.R = yaw_matrix(cfg.yaw)
        self.scale, self.grip_scale, self.grip_offset = cfg.scale, cfg.grip_scale, \
            cfg.grip_offset
        self.origin = np.array(origin, dtype=float)
        self.hand_limit, self.grip_limit = float(hand_limit), float(grip_limit)
        self.dt = dt
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * cfg.accel_cutoff * dt)
        self.id = -1
        self.kind = ""
        self.bad_reads = 0
        self.bad_writes = 0
        self.saturated = 0  # writes the SDK reported as saturating its motors
        self._p = [0.0, 0.0, 0.0]
        self._v = [0.0, 0.0, 0.0]
        self._last = np.zeros(int(DeviceState.N))
        self._v_prev: NDArray[np.float64] | None = None
        self._a = np.zeros(3)
        self._f = [0.0, 0.0, 0.0]

    # ------------------------------------------------------------------ start, stop
    def start(self) -> None:
        """Open the first device and make it safe to render on (see the module's docstring)."""
        dhd = self.dhd
        self.id = int(dhd.open())
        if self.id < 0:
            raise DeviceError("no Force Dimension device could be opened (dhdOpen returned "
                              f"{self.id}): is it connected, powered and calibrated?")
        try:
            kind = dhd.getSystemType(self.id)
            self.kind = str(getattr(kind, "name", kind))
            if self.kind not in GRIPPER_DEVICES:
                raise DeviceError(f"the device is a {self.kind}, without the active gripper "
                                  "the finger force needs (an omega.7, sigma.7 or lambda.7)")
            self._check(dhd.setGravityCompensation(True, self.id), "turn gravity compensation on")
            dev_max = float(dhd.getMaxForce(self.id))
            if dev_max > 0.0:
                self.hand_limit = min(self.hand_limit, dev_max)
            grip_max = float(dhd.getMaxGripperForce(self.id))
            if grip_max > 0.0:
                self.grip_limit = min(self.grip_limit, grip_max)
            self._check(dhd.setMaxForce(self.hand_limit, self.id), "set the force limit")
            self._check(dhd.setForceAndGripperForce([0.0, 0.0, 0.0], 0.0, self.id),
                        "command zero force")
            self._check(dhd.enableForce(True, self.id), "enable forces")
        except BaseException:
            self.stop()
            raise

    def stop(self) -> None:
        """Zero force, forces off, close; safe to call twice or after a failed start."""
        if self.id < 0:
            return
        dhd, i = self.dhd, self.id
        self.id = -1
        try:
            dhd.setForceAndGripperForce([0.0, 0.0, 0.0], 0.0, i)
        finally:
            try:
                dhd.enableForce(False, i)
            finally:
                dhd.close(i)

    def _check(self, err: Any, what: str) -> None:
        if int(err) < 0:
            raise DeviceError(f"the device refused to {what} (the SDK returned {int(err)})")

    # ------------------------------------------------------------------ the seam
    def read(self, k: int, state: NDArray[np.float64]) -> None:
        """The handle and the gripper at tick ``k`` into ``state`` (a DeviceState row)."""
        dhd, i = self.dhd, self.id
        p, v = self._p, self._v
        gap, gapdot = _Out(), _Out()
        errs = (dhd.getPosition(p, i), dhd.getLinearVelocity(v, i),
                dhd.getGripperGap(gap.c, i), dhd.getGripperLinearVelocity(gapdot.c, i))
        raw = [*p, *v, gap.value, gapdot.value]
        if min(int(e) for e in errs) < 0 or not all(math.isfinite(x) for x in raw):
            self.bad_reads += 1
            state[:] = self._last  # the last good state
            return
        pW = self.origin + self.scale * (self.R @ np.array(p))
        vW = self.scale * (self.R @ np.array(v))
        if self._v_prev is not None:
            self._a += self.alpha * ((vW - self._v_prev) / self.dt - self._a)
        self._v_prev = vW
        state[DeviceState.STAMP] = k * self.dt
        state[DeviceState.P:DeviceState.P + 3] = pW
        state[DeviceState.V:DeviceState.V + 3] = vW
        state[DeviceState.A:DeviceState.A + 3] = self._a
        state[DeviceState.W] = self.grip_offset + self.grip_scale * gap.value
        state[DeviceState.WDOT] = self.grip_scale * gapdot.value
        self._last[:] = state

    def write(self, k: int, force: NDArray[np.float64]) -> None:
        """Render the DeviceCommand ``force`` [N, world frame] for tick ``k``, within the
        limits."""
        f = np.nan_to_num(force[DeviceCommand.F_HAND:DeviceCommand.F_HAND + 3], nan=0.0,
                          posinf=0.0, neginf=0.0)
        f_dev = self.R.T @ f
        norm = float(np.linalg.norm(f_dev))
        if norm > self.hand_limit:
            f_dev *= self.hand_limit / norm
        fg = float(force[DeviceCommand.F_FINGER])
        fg = min(max(fg, -self.grip_limit), self.grip_limit) if math.isfinite(fg) else 0.0
        self._f[0], self._f[1], self._f[2] = float(f_dev[0]), float(f_dev[1]), float(f_dev[2])
        err = int(self.dhd.setForceAndGripperForce(self._f, fg, self.id))
        if err < 0:
            self.bad_writes += 1
        elif err > 0:
            self.saturated += 1

    def summary(self) -> dict[str, Any]:
        return {"device": self.kind, "bad_reads": self.bad_reads, "bad_writes": self.bad_writes,
                "saturated_writes": self.saturated, "hand_limit_N": self.hand_limit,
                "grip_limit_N": self.grip_limit}


class _Out:
    """A ``c_double`` the SDK writes into."""

    def __init__(self) -> None:
        from ctypes import c_double

        self.c = c_double(math.nan)

    @property
    def value(self) -> float:
        return float(self.c.value)


@contextmanager
def omega_device(sc: Any) -> Iterator[OmegaDevice]:
    """The scenario's omega device, started, and stopped when the block ends (also on an
    error)."""
    m = sc.operator_side
    origin = m.device.origin if m.device.origin is not None else sc.robot.start_position
    dev = OmegaDevice(m.device, tuple(origin), m.hand_force_limit, m.grip_force_limit, sc.dt)
    dev.start()
    try:
        yield dev
    finally:
        dev.stop()


def sdk_test_mode() -> None:
    """Make ``forcedimension-core`` load a stand-in for the SDK's library (its own test mode:
    every C function a ``unittest.mock.Mock``), before it is first imported; for tests."""
    os.environ["__fdsdkpy_unittest__"] = "True"


__all__ = ["DeviceError", "GRIPPER_DEVICES", "OmegaDevice", "load_dhd", "omega_device",
           "sdk_test_mode", "yaw_matrix"]


def live_device(sc: Any) -> OmegaDevice:
    """The registry's builder (:mod:`mmtele.backends.registry`): the scenario's omega.7, its
    origin at ``operator_side.device.origin`` (the robot's start position if unset)."""
    d = sc.operator_side.device
    origin = d.origin if d.origin is not None else sc.robot.start_position
    side = sc.operator_side
    return OmegaDevice(d, tuple(origin), side.hand_force_limit, side.grip_force_limit, sc.dt)

"""The omega.7 backend against the Force Dimension SDK's C functions, faked at the bindings'
boundary: ``forcedimension-core``'s own test mode loads a ``Mock`` in place of the SDK's library,
and each C function the backend needs is given the behaviour of a device here. Checked: the calls
at start and stop, the units and axes from the device's frame to the robot's, the force limits,
bad reads, and the operator side ticking on it."""

from __future__ import annotations

import math
from ctypes import c_double
from typing import Any

import numpy as np
import pytest

from mmtele.backends.omega import DeviceError, OmegaDevice, load_dhd, sdk_test_mode
from mmtele.errors import MissingExtraError
from mmtele.scenario import load_scenario
from mmtele.seam import N_DCMD, N_DSTATE, DeviceCommand, DeviceState

OMEGA7_RIGHT, OMEGA3 = 35, 33


class FakeDevice:
    """The device behind the faked C functions: its handle, gripper and what it was told."""

    def __init__(self, lib: Any) -> None:
        self.p = [0.01, 0.02, 0.03]  # [m], device frame
        self.v = [0.1, -0.2, 0.3]  # [m/s]
        self.gap, self.gapdot = 0.02, -0.01  # [m], [m/s]
        self.fail_position = False
        self.kind = OMEGA7_RIGHT
        self.forces: list[tuple[float, ...]] = []
        lib.reset_mock()
        for name in ("dhdSetGravityCompensation", "dhdSetMaxForce", "dhdEnableForce",
                     "dhdClose", "dhdGetLinearVelocity"):
            getattr(lib, name).return_value = 0
        lib.dhdOpen.return_value = 0
        lib.dhdGetSystemType.side_effect = lambda _id: self.kind
        lib.dhdGetMaxForce.return_value = 12.0
        lib.dhdGetMaxGripperForce.return_value = 8.0
        lib.dhdGetPosition.side_effect = self._position
        lib.dhdGetLinearVelocity.side_effect = self._velocity
        lib.dhdGetGripperGap.side_effect = lambda out, _id: self._one(out, self.gap)
        lib.dhdGetGripperLinearVelocity.side_effect = lambda out, _id: self._one(out,
                                                                                 self.gapdot)
        lib.dhdSetForceAndGripperForce.side_effect = self._force

    def _position(self, px: c_double, py: c_double, pz: c_double, _id: int) -> int:
        px.value, py.value, pz.value = self.p
        return -1 if self.fail_position else 0

    def _velocity(self, vx: c_double, vy: c_double, vz: c_double, _id: int) -> int:
        vx.value, vy.value, vz.value = self.v
        return 0

    @staticmethod
    def _one(out: c_double, v: float) -> int:
        out.value = v
        return 0

    def _force(self, fx: float, fy: float, fz: float, fg: float, _id: int) -> int:
        self.forces.append((fx, fy, fz, fg))
        return 0


@pytest.fixture()
def sdk() -> tuple[Any, Any]:
    sdk_test_mode()
    dhd = pytest.importorskip("forcedimension_core.dhd")
    import forcedimension_core.runtime as runtime

    lib = runtime._libdhd
    return dhd, FakeDevice(lib)


def _device(dhd: Any, **cfg: Any) -> OmegaDevice:
    sc = load_scenario("live", [f"operator_side.device.{k}={v}" for k, v in cfg.items()])
    side = sc.operator_side
    return OmegaDevice(side.device, (0.45, 0.0, 0.35), side.hand_force_limit,
                       side.grip_force_limit, sc.dt, dhd=dhd)


def test_start_makes_the_device_safe_and_stop_releases_it(sdk: tuple[Any, Any]) -> None:
    dhd, fake = sdk
    lib = __import__("forcedimension_core.runtime", fromlist=["_libdhd"])._libdhd
    dev = _device(dhd)
    dev.start()
    names = [c[0] for c in lib.method_calls]
    assert names.index("dhdSetGravityCompensation") < names.index("dhdEnableForce")
    lib.dhdSetGravityCompensation.assert_called_with(True, 0)
    lib.dhdSetMaxForce.assert_called_with(12.0, 0)  # the scenario's 12 N, the device's 12 N
    assert fake.forces == [(0.0, 0.0, 0.0, 0.0)]  # zero force before forces are enabled
    assert names.index("dhdSetForceAndGripperForce") < names.index("dhdEnableForce")
    lib.dhdEnableForce.assert_called_with(True, 0)
    dev.stop()
    assert fake.forces[-1] == (0.0, 0.0, 0.0, 0.0)
    lib.dhdEnableForce.assert_called_with(False, 0)
    lib.dhdClose.assert_called_once_with(0)
    dev.stop()  # twice is harmless
    lib.dhdClose.assert_called_once_with(0)


def test_a_device_without_a_gripper_or_none_at_all_is_refused(sdk: tuple[Any, Any]) -> None:
    dhd, fake = sdk
    lib = __import__("forcedimension_core.runtime", fromlist=["_libdhd"])._libdhd
    fake.kind = OMEGA3
    with pytest.raises(DeviceError, match="without the active gripper"):
        _device(dhd).start()
    lib.dhdClose.assert_called_once_with(0)  # closed again
    lib.dhdEnableForce.assert_called_with(False, 0)
    lib.dhdOpen.return_value = -1
    with pytest.raises(DeviceError, match="no Force Dimension device"):
        _device(dhd).start()


def test_axes_and_units_from_the_device_to_the_robot(sdk: tuple[Any, Any]) -> None:
    dhd, fake = sdk
    dev = _device(dhd, scale=2.0, grip_scale=2.5, grip_offset="1 mm")  # yaw: 180 deg
    dev.start()
    st = np.zeros(N_DSTATE)
    dev.read(0, st)
    # the operator behind the robot: device x (towards them) is robot -x, device y (their right)
    # is robot -y, z is z; positions about the origin, scaled
    np.testing.assert_allclose(st[DeviceState.P:DeviceState.P + 3],
                               [0.45 - 0.02, 0.0 - 0.04, 0.35 + 0.06], atol=1e-12)
    np.testing.assert_allclose(st[DeviceState.V:DeviceState.V + 3], [-0.2, 0.4, 0.6],
                               atol=1e-12)
    assert st[DeviceState.W] == pytest.approx(0.001 + 2.5 * 0.02)
    assert st[DeviceState.WDOT] == pytest.approx(2.5 * -0.01)
    # the acceleration: the velocity's derivative, low-passed (a step of 1 m/s^2 along device x
    # over one tick reads as robot -x, smaller than the step and of its sign)
    fake.v = [0.1 + 1e-3, -0.2, 0.3]
    dev.read(1, st)
    a = st[DeviceState.A:DeviceState.A + 3]
    assert -1.0 < a[0] < -0.05 and abs(a[1]) < 1e-9 and abs(a[2]) < 1e-9


def test_forces_are_rotated_back_and_clamped_to_the_limits(sdk: tuple[Any, Any]) -> None:
    dhd, fake = sdk
    dev = _device(dhd)
    dev.start()
    cmd = np.zeros(N_DCMD)
    cmd[DeviceCommand.F_HAND:DeviceCommand.F_HAND + 3] = [1.0, 2.0, 3.0]
    cmd[DeviceCommand.F_FINGER] = 1.5
    dev.write(0, cmd)
    np.testing.assert_allclose(fake.forces[-1], [-1.0, -2.0, 3.0, 1.5], atol=1e-12)
    cmd[DeviceCommand.F_HAND:DeviceCommand.F_HAND + 3] = [30.0, 0.0, 40.0]  # 50 N
    cmd[DeviceCommand.F_FINGER] = -20.0
    dev.write(1, cmd)
    fx, fy, fz, fg = fake.forces[-1]
    assert math.hypot(fx, fy, fz) == pytest.approx(12.0)  # the hand limit, direction kept
    assert fz / fx == pytest.approx(-40.0 / 30.0)
    assert fg == -8.0  # the grip limit
    cmd[:] = np.nan
    dev.write(2, cmd)
    assert fake.forces[-1] == (0.0, 0.0, 0.0, 0.0)  # a non-finite force renders nothing


def test_a_failed_read_keeps_the_last_good_state(sdk: tuple[Any, Any]) -> None:
    dhd, fake = sdk
    dev = _device(dhd)
    dev.start()
    good, st = np.zeros(N_DSTATE), np.zeros(N_DSTATE)
    dev.read(0, good)
    fake.fail_position = True
    fake.p = [9.0, 9.0, 9.0]
    dev.read(1, st)
    np.testing.assert_array_equal(st, good)
    fake.fail_position, fake.gap = False, math.nan
    dev.read(2, st)
    np.testing.assert_array_equal(st, good)
    assert dev.bad_reads == 2


def test_the_operator_side_ticks_on_the_device(sdk: tuple[Any, Any]) -> None:
    """The live operator side on the faked device: its record holds what the device read, the
    command frames carry it, and with no parameters yet it renders no force."""
    from mmtele.channel.packets import CommandPacket
    from mmtele.record import Col
    from mmtele.runtime.sides import LiveOperatorSide
    from mmtele.runtime.wire import decode

    _dhd, fake = sdk
    sc = load_scenario("live", ["duration=1", "operator_side.device.backend=omega",
                                "operator.motion=[]", "operator.grip=[]"])
    op = LiveOperatorSide(sc, 200)
    op.agree(1)
    op.backend.start()
    frames = [op.tick(k, k * sc.dt, [], wall=k * sc.dt) for k in range(200)]
    op.backend.stop()
    rec = op.rows(0, 200)
    np.testing.assert_allclose(rec[:, Col.P_HAND_X_DEV], 0.45 - 0.01)
    np.testing.assert_allclose(rec[:, Col.W_GRIP_DEV], 2.0 * 0.02)
    last = frames[-1]
    assert last is not None
    assert decode(last).row[CommandPacket.P + 1] == pytest.approx(-0.02)
    started = [f for f in fake.forces[1:-1]]  # between the start's zero and the stop's
    assert len(started) == 200 and all(f == (0.0, 0.0, 0.0, 0.0) for f in started)


def test_a_missing_sdk_is_named_in_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib

    def missing(name: str) -> Any:
        raise ModuleNotFoundError(name)

    def no_library(name: str) -> Any:
        raise ImportError("There were problems loading libdrd")

    for fake, says in ((missing, "pip install 'mmtele[omega]'"), (no_library, "libdrd")):
        monkeypatch.setattr(importlib, "import_module", fake)
        with pytest.raises(MissingExtraError) as e:
            load_dhd()
        assert says in str(e.value) and "\n" not in str(e.value)

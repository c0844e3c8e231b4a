"""The plant's energy behaviour under the robot side's controller, the gripper's limits, slip,
and the sensors."""

from __future__ import annotations

import numpy as np

from blocks import SensorBank
from mmtele.physics.plant import Truth, X, plant_energy, plant_init, plant_measure, plant_step
from mmtele.robot.controller import controller_step
from mmtele.scenario import scenario_from_dict
from mmtele.seam import N_RCMD, N_RMEAS
from mmtele.simulation.builder import controller_params, plant_params

H = 1e-3
_SC = scenario_from_dict({"name": "t"})
CP = controller_params(_SC)
KP = CP.kp


def _params(**changes: float):  # type: ignore[no-untyped-def]
    return plant_params(_SC)._replace(**changes)


def _init(pp, p0: np.ndarray, w: float) -> np.ndarray:  # type: ignore[no-untyped-def]
    return plant_init(pp, p0, w, KP)


def _step(x: np.ndarray, p_cmd: np.ndarray, w_cmd: float, pp, truth: np.ndarray,  # type: ignore[no-untyped-def]
          cp=CP) -> None:  # type: ignore[no-untyped-def]
    """One tick of the controller on the plant, as the robot side drives its backend."""
    meas, cmd = np.zeros(N_RMEAS), np.zeros(N_RCMD)
    plant_measure(x, pp, 0.0, meas)
    controller_step(cp, p_cmd, np.zeros(3), w_cmd, meas, cmd)
    plant_step(x, cmd, pp, H, truth)


def _simulate(pp, x: np.ndarray, p_cmd: np.ndarray, w_cmd: float, n: int, cp=CP):  # type: ignore[no-untyped-def]
    truth = np.zeros(int(Truth.N_TRUTH))
    energy = np.empty(n)
    log = np.empty((n, int(Truth.N_TRUTH)))
    for k in range(n):
        energy[k] = plant_energy(x, p_cmd, cp.kp, pp)
        _step(x, p_cmd, w_cmd, pp, truth, cp)
        log[k] = truth
    return energy, log


def _perturbed(pp):  # type: ignore[no-untyped-def]
    p0 = np.array([0.45, 0.0, 0.35])
    x = _init(pp, p0, 0.054)
    e_eq = plant_energy(x, p0, KP, pp)
    x[X.P_O + 1] += 2e-4  # the object shifted 0.2 mm between the fingers
    x[X.V_EE] += 0.05  # and the end effector moving at 5 cm/s
    x[X.V_O] += 0.05
    x[X.V_O + 2] += 0.01
    return x, p0, e_eq


def test_energy_is_conserved_with_damping_off() -> None:
    pp = _params(B=0.0, c_t=0.0)
    x, p0, e_eq = _perturbed(pp)
    energy, log = _simulate(pp, x, p0, 0.054, 10_000, CP._replace(kd=0.0))
    excess = energy[0] - e_eq
    assert excess > 1e-4
    # symplectic Euler: bounded O(h) oscillation, no secular drift
    assert np.max(np.abs(energy - energy[0])) < 0.02 * excess
    drift = abs(energy[-1000:].mean() - energy[:1000].mean())
    assert drift < 0.002 * excess
    assert not log[:, Truth.SLIP].any()


def test_energy_only_decreases_with_damping_on() -> None:
    pp = _params()
    x, p0, e_eq = _perturbed(pp)
    energy, _ = _simulate(pp, x, p0, 0.054, 10_000)
    excess = energy[0] - e_eq
    peaks = energy.reshape(-1, 50).max(axis=1)  # envelope over 50 ms
    assert np.all(np.diff(peaks) <= 1e-3 * excess)
    assert energy[-1] - e_eq < 0.01 * excess


def test_explicit_euler_would_gain_energy() -> None:
    """The reason for the integrator: the same oscillator under explicit Euler grows."""
    k, m = 1.3e4, 0.305
    q, v = 2e-4, 0.0
    e0 = 0.5 * k * q * q
    for _ in range(10_000):
        q, v = q + H * v, v - H * k / m * q  # explicit: both from the old state
    assert 0.5 * k * q * q + 0.5 * m * v * v > 10 * e0


def test_rigid_object_does_not_shift() -> None:
    pp = _params(shift_free=0.0)
    p0 = np.array([0.45, 0.0, 0.35])
    x = _init(pp, p0, 0.054)
    _, log = _simulate(pp, x, p0 + np.array([0.0, 0.02, 0.0]), 0.054, 2000)
    assert np.all(log[:, Truth.S] == 0.0)
    np.testing.assert_allclose(log[:, Truth.F1], log[:, Truth.F2])


def test_object_slips_when_friction_cannot_carry_its_weight() -> None:
    pp = _params(mu=0.05)  # mu (F1 + F2) = 1.3 N < m g = 3.0 N
    p0 = np.array([0.45, 0.0, 0.35])
    x = _init(pp, p0, 0.054)
    _, log = _simulate(pp, x, p0, 0.054, 500)
    assert log[:, Truth.SLIP].mean() > 0.9
    assert x[X.P_O + 2] < p0[2] - 0.01  # it slid down between the fingers
    tangential = np.hypot(log[:, Truth.F_WRIST], log[:, Truth.F_WRIST + 2])
    assert np.all(tangential <= 0.05 * (log[:, Truth.F1] + log[:, Truth.F2]) + 1e-9)


def test_gripper_respects_its_speed_and_force_limits() -> None:
    pp = _params()
    cp = CP._replace(grip_speed_max=0.05, grip_force_max=30.0)
    p0 = np.array([0.45, 0.0, 0.35])
    x = _init(pp, p0, 0.058)
    widths = []
    truth = np.zeros(int(Truth.N_TRUTH))
    for _ in range(3000):
        _step(x, p0, 0.030, pp, truth, cp)  # squeeze hard
        widths.append(x[X.W])
    rate = np.abs(np.diff(widths)) / H
    assert rate.max() <= 0.05 + 1e-12
    mean_force = 0.5 * (truth[Truth.F1] + truth[Truth.F2])
    assert 29.0 < mean_force < 31.0  # stalled at the limit, not crushing to 30 mm
    assert widths[-1] > 0.045


def test_sensor_bank_latency_rate_bias_quantisation_saturation() -> None:
    bank = SensorBank(
        names=("a", "b"), decim=np.array([1, 4]), latency=np.array([3, 0]),
        sigma=np.zeros(2), bias=np.array([0.5, 0.0]), resolution=np.array([0.25, 0.0]),
        lo=np.array([-10.0, -1.0]), hi=np.array([10.0, 1.0]))
    out = np.array([bank.step(k, np.array([float(k), 0.3 * k]), np.zeros(2))
                    for k in range(12)])
    # channel a: 3 ticks late, +0.5 bias, on a 0.25 grid (the first samples repeat u[0])
    np.testing.assert_allclose(out[3:, 0], np.arange(0, 9) + 0.5)
    np.testing.assert_allclose(out[:3, 0], 0.5)
    # channel b: every 4th tick, held between, clipped to +-1
    np.testing.assert_allclose(out[:, 1], [0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1])
    assert bank.saturated.tolist() == [0, 2]

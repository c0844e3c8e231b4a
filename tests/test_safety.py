"""Link-loss fade and passivity observer."""

from __future__ import annotations

import numpy as np
import pytest

from mmtele.operator.safety import fade_step, po_step, smooth_gain


def test_passivity_observer_against_a_hand_computed_energy() -> None:
    # a 2 kg mass on a 300 N/m spring released from 1 cm: the spring port gives back exactly the
    # energy it stored, 0.5 k x0^2 = 15 mJ, by the time the mass passes x = 0
    k, m, h = 300.0, 2.0, 1e-5
    x, v = 0.01, 0.0
    energy = np.zeros(1)
    t_quarter = 0.5 * np.pi * np.sqrt(m / k)
    for _ in range(int(round(t_quarter / h))):
        f = -k * x
        v_mid = v + 0.5 * h * f / m
        po_step(energy, 0, np.array([f]), np.array([v_mid]), h)
        v += h * f / m
        x += h * v
    assert energy[0] == pytest.approx(0.5 * k * 0.01**2, rel=1e-3)


def test_passivity_observer_of_a_damper_only_absorbs() -> None:
    rng = np.random.default_rng(0)
    energy = np.zeros(1)
    for _ in range(1000):
        v = rng.standard_normal(3)
        po_step(energy, 0, -5.0 * v, v, 1e-3)  # f = -b v: the port takes energy, never gives
    assert energy[0] < 0.0
    assert np.all(np.diff([smooth_gain(a) for a in np.linspace(0, 1, 101)]) >= 0.0)


def test_fade_out_and_in_is_smooth_and_complete() -> None:
    alpha = np.ones(1)
    h, gains = 1e-3, []
    for k in range(3000):  # healthy 0.5 s, lost 2 s, healthy again
        age = 0.05 if (k < 500 or k >= 2500) else 0.05 + (k - 500) * h
        gains.append(fade_step(alpha, age, 0.25, 0.5, h))
    g = np.array(gains)
    assert g[:500].min() == 1.0
    assert g[1300:2500].max() == 0.0  # fully faded within timeout + fade_time
    assert g[-1] == 1.0  # back
    assert np.max(np.abs(np.diff(g))) < 2.0 * h / 0.5 * 1.875  # no jump: slope of s <= 1.875
    with np.errstate(all="raise"):
        assert fade_step(np.zeros(1), float("nan"), 0.25, 0.5, h) == 0.0


def test_a_stale_model_replaced_at_once_moves_the_device_by_at_most_the_slew_per_tick() -> None:
    # a loop that stalled and then takes a packet ten times stiffer: the open-loop render would
    # step the gripper force by newtons; the device is told at most the slew limit per tick
    from mmtele.channel.packets import ParamPacket
    from mmtele.models.contact import CONTACT_HUNT_CROSSLEY
    from mmtele.operator.side import operator_step
    from mmtele.scenario import load_scenario
    from mmtele.seam import DeviceCommand, DeviceState
    from mmtele.simulation.builder import build_operator_side

    sc = load_scenario("paper")
    op = build_operator_side(sc)
    op.fade[0] = 1.0  # a healthy link, faded in
    op.have[0] = 1
    p = op.params
    p[ParamPacket.K], p[ParamPacket.B], p[ParamPacket.N_EXP] = 2.0e3, 0.0, 1.0
    p[ParamPacket.W0] = 0.06
    p[ParamPacket.M:ParamPacket.M + 3] = 0.3
    p[ParamPacket.CONTACT] = CONTACT_HUNT_CROSSLEY
    op.ds[DeviceState.W] = 0.055  # 2.5 mm into the object each side
    forces = []
    for k in range(400):
        if k == 200:
            p[ParamPacket.K] = 2.0e4
        operator_step(op, 0.01)
        forces.append(op.force[DeviceCommand.F_FINGER])
    f = np.abs(np.array(forces))
    step = sc.operator_side.grip_force_rate_max * sc.dt
    assert np.max(np.abs(np.diff(f))) <= step + 1e-12
    assert f[199] == pytest.approx(2.0e3 * 0.0025 / sc.operator_side.grip_force_scale)  # settled
    assert f[-1] == pytest.approx(min(2.0e4 * 0.0025 / sc.operator_side.grip_force_scale,
                                      sc.operator_side.grip_force_limit))  # and gets there, in time
    assert op.slewed[0] > 0  # and counts the ticks it held the force back


def test_a_slew_limit_that_would_stretch_the_fade_is_refused_in_one_line() -> None:
    from mmtele.scenario import ScenarioError, load_scenario

    with pytest.raises(ScenarioError) as err:
        load_scenario("paper", ["operator_side.fade_time=10 ms"])
    msg = str(err.value)
    assert "grip_force_rate_max" in msg and "1500 N/s" in msg and "\n" not in msg.strip()

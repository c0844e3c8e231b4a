"""The operator side in closed loop: proxy rendering of the inertial load, bounded update energy,
and a passive hand port."""

from __future__ import annotations

import numpy as np
import pytest

from mmtele.master.device import (
    Dev,
    HandParams,
    coupled_render,
    device_init,
    hand_device_step,
    kinetic_and_coupling_energy,
    rendered_params_step,
)

G = np.array([0.0, 0.0, -9.81])
HP = HandParams(handle_mass=0.3, K_h=400.0, B_h=5.0, grip_mass=0.02, K_g=300.0, B_g=2.0,
                I_h=2000.0, I_g=5000.0, k_c=300.0, b_c=19.0, rate=1.0)


def _run(m_schedule, n=20000, h=1e-3, f=0.5, A=0.05):  # type: ignore[no-untyped-def]
    dev = device_init(np.array([0.4, 0.0, 0.3]), 0.054)
    f_hand = np.zeros(3)
    out = []
    for k in range(n):
        t = k * h
        w = 2 * np.pi * f
        p_i = np.array([0.4 + A * np.sin(w * t), 0.0, 0.3])
        v_i = np.array([A * w * np.cos(w * t), 0.0, 0.0])
        rendered_params_step(dev, 8e4, 2.4e4, 1.5, 0.06, m_schedule(t), 0.003, HP, h)
        F_f = coupled_render(dev, G, HP, 2.0, 1.0, h, f_hand)
        hand_device_step(dev, p_i, v_i, 0.054, 0.0, f_hand, F_f, HP, h)
        out.append((t, f_hand.copy(), dev[Dev.V:Dev.V + 3].copy(), dev.copy()))
    return out


def test_proxy_renders_the_inertial_load_without_differentiating() -> None:
    out = _run(lambda t: 0.305)
    t = np.array([o[0] for o in out])
    fh = np.array([o[1] for o in out])
    v = np.array([o[2] for o in out])
    a = np.gradient(v[:, 0], 1e-3)  # only to check the result, never inside the rendering
    steady = t > 5.0
    expected = -0.305 * a
    err = np.mean(np.abs(fh[steady, 0] - expected[steady])) / np.sqrt(np.mean(expected[steady]**2))
    assert err < 0.05  # the coupling's own dynamics lag at 0.5 Hz by a few percent
    assert fh[steady, 2].mean() == pytest.approx(-0.305 * 9.81, rel=1e-3)  # the weight


def test_mass_updates_are_rate_limited_and_their_energy_bounded() -> None:
    out = _run(lambda t: 0.305 if t < 8.0 else 0.9, n=15000)
    m = np.array([o[3][Dev.M] for o in out])
    # each tick moves at most rate h of the larger of the old and the new value
    assert np.max(np.abs(np.diff(m))) <= HP.rate * 1e-3 * 0.9 + 1e-12
    assert m[-1] == pytest.approx(0.9) and m[7999] == pytest.approx(0.305)
    e_update = out[-1][3][Dev.E_UPDATE]
    v2max = max(float(np.sum(o[3][Dev.V_PROXY:Dev.V_PROXY + 3] ** 2)) for o in out)
    assert e_update <= 0.5 * (0.9 - 0.305) * v2max + 1e-9  # at most the mass change's kinetic


def test_hand_port_is_passive_at_rest() -> None:
    dev = device_init(np.array([0.4, 0.0, 0.3]), 0.054)
    dev[Dev.V] = 0.2  # a push, then the hand holds still
    f_hand = np.zeros(3)
    e0 = kinetic_and_coupling_energy(dev, HP)
    rendered_params_step(dev, 8e4, 2.4e4, 1.5, 0.06, 0.305, 0.003, HP, 1e-3)
    energies = []
    for _ in range(5000):
        F_f = coupled_render(dev, np.zeros(3), HP, 2.0, 1.0, 1e-3, f_hand)
        hand_device_step(dev, np.array([0.4, 0.0, 0.3]), np.zeros(3), 0.054, 0.0, f_hand, F_f,
                         HP, 1e-3)
        energies.append(kinetic_and_coupling_energy(dev, HP))
    assert max(energies) <= e0 * 1.01
    assert energies[-1] < 1e-3 * e0


@pytest.mark.parametrize("delay", ["0 ms", "1000 ms"])
def test_closed_loop_with_a_hand_is_passive_at_any_delay(delay: str) -> None:
    from mmtele.analysis.summary import compute_metrics
    from mmtele.experiment import build
    from mmtele.scenario import load_scenario

    sc = load_scenario("paper-squeeze", [
        "duration=40", "master.operator=hand",
        "operator.motion=[{start: 2, duration: 36, frequency: 0.5, amplitude: [0.05, 0.05], "
        "phase: [0, 1.5708]}]", "operator.grip=[{start: 2, duration: 36, frequency: 0.25, "
        "amplitude: 0.003}]", "analysis.inertial_windows={}", "analysis.flexible_windows={}",
        f"channel.forward.delay={delay}", f"channel.backward.delay={delay}",
        "estimation.flexible.method=gauss_newton", "estimation.inertial.method=mass_bias"])
    r = build(sc).run()
    m = compute_metrics(r.record, r.columns, sc, r.counters)
    # the energy the rendering gave the operator stays bounded, a few millijoules
    assert m["rendered"]["po_hand_J"]["max"] < 0.05
    assert m["rendered"]["po_finger_J"]["max"] < 0.05
    assert m["counters"]["update_energy_J"] < 0.1
    assert m["tracking"]["slip_fraction"] == 0.0
    assert m["rendered"]["max_step_finger_N"] < 0.1 and m["rendered"]["max_step_hand_N"] < 0.1

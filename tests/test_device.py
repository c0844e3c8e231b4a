"""The operator side in closed loop: proxy rendering of the inertial load, bounded update energy,
and a passive hand port."""

from __future__ import annotations

import numpy as np
import pytest

from mmtele.backends.sim_device import (
    Hand,
    HandParams,
    Script,
    SimDevice,
    device_state_init,
    sim_device_write,
)
from mmtele.channel.packets import ParamPacket
from mmtele.operator.coupling import (
    CouplingParams,
    Rendered,
    coupled_render,
    kinetic_and_coupling_energy,
    rendered_init,
    rendered_params_step,
)
from mmtele.operator.render import RenderParams
from mmtele.seam import DeviceState

HP = HandParams(handle_mass=0.3, K_h=400.0, B_h=5.0, grip_mass=0.02, K_g=300.0, B_g=2.0,
                I_h=2000.0, I_g=5000.0)
CP = CouplingParams(k_c=300.0, b_c=19.0, rate=1.0)
RP = RenderParams(grip_force_scale=2.0, hand_force_scale=1.0, grip_force_limit=8.0,
                  hand_force_limit=12.0, g_x=0.0, g_y=0.0, g_z=-9.81)
P0 = np.array([0.4, 0.0, 0.3])


def _params(m: float) -> np.ndarray:
    p = np.zeros(int(ParamPacket.N_FIELDS))
    p[ParamPacket.K], p[ParamPacket.B], p[ParamPacket.N_EXP], p[ParamPacket.W0] = \
        8e4, 2.4e4, 1.5, 0.06
    p[ParamPacket.M:ParamPacket.M + 3] = m
    return p


def _hand(p_i: np.ndarray, v_i: np.ndarray, h: float = 1e-3) -> SimDevice:
    """A hand on the device, following the intent ``p_i``, ``v_i`` (N, 3)."""
    n = p_i.shape[0]
    script = Script(p_i, v_i, np.zeros_like(p_i), np.full(n, 0.054), np.zeros(n), n)
    return SimDevice(state=device_state_init(p_i[0], 0.054), hand=np.zeros(int(Hand.N)), hp=HP,
                     script=script, hand_mode=1, h=h)


def _step(k: int, rs: np.ndarray, dev: SimDevice, m: float, rp: RenderParams = RP,
          h: float = 1e-3) -> np.ndarray:
    """Render through the proxy and move the device one tick; returns the force (4,)."""
    rendered_params_step(rs, _params(m), m, 0.003, CP, h)
    force = np.zeros(4)
    force[3] = coupled_render(rs, dev.state, CP, rp, h, force[0:3])
    sim_device_write(k, dev, force)
    return force


def _run(m_schedule, n=20000, h=1e-3, f=0.5, A=0.05):  # type: ignore[no-untyped-def]
    t = np.arange(n) * h
    w = 2 * np.pi * f
    p_i = np.tile(P0, (n, 1))
    p_i[:, 0] += A * np.sin(w * t)
    v_i = np.zeros((n, 3))
    v_i[:, 0] = A * w * np.cos(w * t)
    dev = _hand(p_i, v_i, h)
    rs = rendered_init(P0)
    out = []
    for k in range(n):
        force = _step(k, rs, dev, m_schedule(t[k]), h=h)
        out.append((t[k], force[0:3].copy(), dev.state[DeviceState.V:DeviceState.V + 3].copy(),
                    rs.copy()))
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
    m = np.array([o[3][Rendered.M] for o in out])
    # each tick moves at most rate h of the larger of the old and the new value
    assert np.max(np.abs(np.diff(m))) <= CP.rate * 1e-3 * 0.9 + 1e-12
    assert m[-1] == pytest.approx(0.9) and m[7999] == pytest.approx(0.305)
    e_update = out[-1][3][Rendered.E_UPDATE]
    v2max = max(float(np.sum(o[3][Rendered.V_PROXY:Rendered.V_PROXY + 3] ** 2)) for o in out)
    assert e_update <= 0.5 * (0.9 - 0.305) * v2max + 1e-9  # at most the mass change's kinetic


def test_hand_port_is_passive_at_rest() -> None:
    n = 5000
    dev = _hand(np.tile(P0, (n, 1)), np.zeros((n, 3)))
    dev.state[DeviceState.V] = 0.2  # a push, then the hand holds still
    rs = rendered_init(P0)
    rendered_params_step(rs, _params(0.305), 0.305, 0.003, CP, 1e-3)
    e0 = kinetic_and_coupling_energy(rs, dev.state, HP.handle_mass, CP)
    no_gravity = RP._replace(g_z=0.0)
    energies = []
    for k in range(n):
        _step(k, rs, dev, 0.305, no_gravity)
        energies.append(kinetic_and_coupling_energy(rs, dev.state, HP.handle_mass, CP))
    assert max(energies) <= e0 * 1.01
    assert energies[-1] < 1e-3 * e0


@pytest.mark.parametrize("delay", ["0 ms", "1000 ms"])
def test_closed_loop_with_a_hand_is_passive_at_any_delay(delay: str) -> None:
    from mmtele.analysis.summary import compute_metrics
    from mmtele.scenario import load_scenario
    from mmtele.simulation import build

    sc = load_scenario("paper-squeeze", [
        "duration=40", "operator_side.operator=hand",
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

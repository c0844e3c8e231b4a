"""The operator side renders the contact model the robot side estimated: the packet names it, and
with Kelvin-Voigt what is rendered is ``k x + b xdot`` at the device's state, open loop and
through the proxy alike."""

from __future__ import annotations

import numpy as np
import pytest

from mmtele.channel.packets import ParamPacket
from mmtele.models.contact import CONTACT_HUNT_CROSSLEY, CONTACT_KELVIN_VOIGT
from mmtele.operator.coupling import CouplingParams, Rendered, render_coupled, rendered_init
from mmtele.operator.render import Render, RenderParams, render_step
from mmtele.scenario import load_scenario
from mmtele.seam import DeviceState
from mmtele.simulation import build

RP = RenderParams(grip_force_scale=2.0, hand_force_scale=1.0, grip_force_limit=8.0,
                  hand_force_limit=12.0, g_x=0.0, g_y=0.0, g_z=-9.81)
CP = CouplingParams(k_c=300.0, b_c=19.0, rate=1.0)


def _packet(model: int, K: float, B: float, n: float, w0: float = 0.06) -> np.ndarray:
    p = np.zeros(int(ParamPacket.N_FIELDS))
    p[ParamPacket.K], p[ParamPacket.B], p[ParamPacket.N_EXP] = K, B, n
    p[ParamPacket.W0] = w0
    p[ParamPacket.M:ParamPacket.M + 3] = 0.3
    p[ParamPacket.FLAGS_FLEX] = p[ParamPacket.FLAGS_INERT] = -1.0
    p[ParamPacket.CONTACT] = model
    return p


@pytest.mark.parametrize(("w", "wdot"), [(0.054, 0.0), (0.055, -0.01), (0.056, 0.02)])
def test_kelvin_voigt_renders_k_x_plus_b_xdot(w: float, wdot: float) -> None:
    k, b = 4.0e3, 30.0
    x, xdot = 0.5 * (0.06 - w), -0.5 * wdot
    out = np.zeros(int(Render.N_OUT))
    u = np.zeros(13)
    render_step(_packet(CONTACT_KELVIN_VOIGT, k, b, 1.7), True, w, wdot, np.zeros(3), RP, out, u)
    assert out[Render.F_FINGER_RAW] == pytest.approx((k * x + b * xdot) / 2.0, rel=1e-12)
    # the same numbers as a Hunt-Crossley packet give K x^n + B x^n xdot
    render_step(_packet(CONTACT_HUNT_CROSSLEY, k, b, 1.7), True, w, wdot, np.zeros(3), RP, out, u)
    assert out[Render.F_FINGER_RAW] == pytest.approx(
        (k * x**1.7 + b * x**1.7 * xdot) / 2.0, rel=1e-12)


def test_the_proxy_renders_kelvin_voigt_too() -> None:
    k, b, w, wdot = 4.0e3, 30.0, 0.055, -0.01
    ds = np.zeros(int(DeviceState.N))
    ds[DeviceState.P:DeviceState.P + 3] = (0.4, 0.0, 0.3)
    ds[DeviceState.W], ds[DeviceState.WDOT] = w, wdot
    rs = rendered_init(ds[DeviceState.P:DeviceState.P + 3])
    out = np.zeros(int(Render.N_OUT))
    render_coupled(rs, ds, _packet(CONTACT_KELVIN_VOIGT, k, b, 1.5), True, CP, RP, 1e-3, out)
    assert rs[Rendered.CONTACT] == CONTACT_KELVIN_VOIGT
    x, xdot = 0.5 * (0.06 - w), -0.5 * wdot
    assert out[Render.F_FINGER_RAW] == pytest.approx((k * x + b * xdot) / 2.0, rel=1e-12)


def test_a_model_switch_waits_until_the_finger_is_out_of_contact() -> None:
    ds = np.zeros(int(DeviceState.N))
    ds[DeviceState.W] = 0.055  # 2.5 mm into the object
    rs = rendered_init(np.zeros(3))
    out = np.zeros(int(Render.N_OUT))
    hc = _packet(CONTACT_HUNT_CROSSLEY, 8e4, 2.4e4, 1.5)
    render_coupled(rs, ds, hc, True, CP, RP, 1e-3, out)
    before = out[Render.F_FINGER_RAW]
    render_coupled(rs, ds, _packet(CONTACT_KELVIN_VOIGT, 4e3, 30.0, 1.0), True, CP, RP, 1e-3,
                   out)
    assert rs[Rendered.CONTACT] == CONTACT_HUNT_CROSSLEY  # in contact: no jump in the force
    assert out[Render.F_FINGER_RAW] == pytest.approx(before, rel=1e-9)
    ds[DeviceState.W] = 0.065  # the gripper opens past the object
    render_coupled(rs, ds, _packet(CONTACT_KELVIN_VOIGT, 4e3, 30.0, 1.0), True, CP, RP, 1e-3,
                   out)
    assert rs[Rendered.CONTACT] == CONTACT_KELVIN_VOIGT and out[Render.F_FINGER_RAW] == 0.0


def test_hunt_crossley_becomes_relaxing_in_contact_through_the_branch_alone() -> None:
    """A grip that never opens must still get the class the robot side chose: Hunt-Crossley
    and the relaxing contact share their elastic branch, so a switch between them in contact
    moves only the branch's stiffness, at the bounded rate, with its energy counted; back to
    Hunt-Crossley the branch fades and is dropped once it carries nothing. (Held at the old
    class, a select run on the relaxing block rendered its first seconds' fit all run.)"""
    from mmtele.models.contact import CONTACT_RELAXING
    from mmtele.operator.coupling import KR_DROP

    h, k_r, u0 = 1e-3, 3000.0, 1e-3
    ds = np.zeros(int(DeviceState.N))
    ds[DeviceState.W] = 0.055  # 2.5 mm into the object, held
    rs = rendered_init(np.zeros(3))
    out = np.zeros(int(Render.N_OUT))
    hc = _packet(CONTACT_HUNT_CROSSLEY, 8e4, 2.4e4, 1.5)
    render_coupled(rs, ds, hc, True, CP, RP, h, out)
    rs[Rendered.U:Rendered.U + 13] = u0  # a squeeze's strain, on every time constant
    rel = hc.copy()
    rel[ParamPacket.CONTACT] = CONTACT_RELAXING
    rel[ParamPacket.K_R], rel[ParamPacket.TAU_R] = k_r, 2.0
    forces, e0 = [out[Render.F_FINGER_RAW]], rs[Rendered.E_UPDATE]
    for _ in range(1500):
        render_coupled(rs, ds, rel, True, CP, RP, h, out)
        forces.append(out[Render.F_FINGER_RAW])
    assert rs[Rendered.CONTACT] == CONTACT_RELAXING and rs[Rendered.K_R] == pytest.approx(k_r)
    steps = np.abs(np.diff(forces))
    # each tick the branch's stiffness moves by at most rate h k_r: its force by that times u
    assert steps.max() <= CP.rate * h * k_r * u0 / RP.grip_force_scale * 1.001
    assert rs[Rendered.E_UPDATE] > e0  # the branch's spring energy, k_r u^2 / 2, was counted
    for _ in range(20000):  # back to Hunt-Crossley: the branch fades, then goes
        render_coupled(rs, ds, hc, True, CP, RP, h, out)
        if rs[Rendered.CONTACT] == CONTACT_HUNT_CROSSLEY:
            break
    assert rs[Rendered.CONTACT] == CONTACT_HUNT_CROSSLEY and rs[Rendered.K_R] == 0.0
    assert KR_DROP > 0.0


def test_a_kelvin_voigt_run_renders_what_its_packets_say() -> None:
    sc = load_scenario("paper-squeeze", ["duration=40", "estimation.flexible.method=kelvin_voigt",
                                         "operator.motion=[]", "analysis.inertial_windows={}",
                                         "analysis.flexible_windows={}",
                                         "operator.grip=[{start: 2, duration: 36, "
                                         "frequency: 0.25, amplitude: 0.003}]"])
    r = build(sc).run()
    K, B = r.col("K_rx"), r.col("B_rx")
    x = 0.5 * (sc.object.width - r.col("w_grip_dev"))
    xdot = -0.5 * r.col("wdot_grip_dev")
    have = np.isfinite(K)
    assert have.mean() > 0.9
    expected = np.maximum(K * x + B * xdot, 0.0) / sc.operator_side.grip_force_scale
    np.testing.assert_allclose(r.col("F_finger_raw")[have], expected[have], rtol=1e-12,
                               atol=1e-12)
    assert r.col("F_finger_raw")[have].max() > 1.0  # the squeeze was felt


def test_symlog_ticks_keep_off_an_estimate_that_ran_to_infinity() -> None:
    import numpy as np

    from mmtele.analysis.report import _symlog_ticks

    ticks = _symlog_ticks(np.array([1.0, 50.0, np.inf, -np.inf, np.nan, -3e3]), 1.0)
    assert 0.0 in ticks and all(np.isfinite(ticks)) and max(ticks) <= 1e4


def test_a_nearly_massless_estimate_renders_a_bounded_force_and_nan_renders_nothing() -> None:
    """A 3 g estimate (an object not weighed yet, or a wrong one) once made the proxy's step
    diverge to an infinite handle force, and the clamp passed the NaN that followed to the
    device (seen on the Franka stand-in). The proxy is now at least the mass its step can carry
    (19 g here), and a force that is not finite renders as zero."""
    from mmtele.operator.coupling import stable_proxy_mass
    from mmtele.operator.render import clamp_to_device

    assert stable_proxy_mass(CP, 1e-3) == pytest.approx(0.5 * (300.0 * 1e-6 + 2 * 19.0 * 1e-3))
    ds = np.zeros(int(DeviceState.N))
    ds[DeviceState.P:DeviceState.P + 3] = (0.45, 0.0, 0.35)
    ds[DeviceState.W] = 0.07
    p = _packet(CONTACT_HUNT_CROSSLEY, 8e4, 2.4e4, 1.5)
    p[ParamPacket.M:ParamPacket.M + 3] = 0.003
    rs = rendered_init(ds[DeviceState.P:DeviceState.P + 3])
    out = np.zeros(int(Render.N_OUT))
    peak = 0.0
    for k in range(3000):
        ds[DeviceState.P + 2] = 0.35 + 0.01 * np.sin(2 * np.pi * k * 1e-3)  # the hand moves
        ds[DeviceState.V + 2] = 0.01 * 2 * np.pi * np.cos(2 * np.pi * k * 1e-3)
        render_coupled(rs, ds, p, True, CP, RP, 1e-3, out)
        peak = max(peak, float(np.abs(out[Render.F_HAND_RAW:Render.F_HAND_RAW + 3]).max()))
    assert np.isfinite(peak) and peak < 2.0, peak  # the raw force: not the clamp's doing
    for bad in (np.nan, np.inf):
        out[:] = 0.0
        out[Render.F_FINGER_RAW], out[Render.F_HAND_RAW + 2] = bad, bad
        clamp_to_device(RP, out)
        assert out[Render.F_FINGER] == 0.0
        assert np.all(out[Render.F_HAND:Render.F_HAND + 3] == 0.0)

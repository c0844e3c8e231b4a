"""The classic architectures beside MMT on the same closed loop: stability at zero delay, the
direct architecture's growth with delay, TDPA's energy bound, MMT's transparency under delay, loss
and jitter, and the operator side's trust in the packets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mmtele.analysis.teleop import E_BOUND
from mmtele.backends.sim_device import device_state_init
from mmtele.baselines.architectures import (
    ARCH_WAVE,
    ArchParams,
    OperatorEnd,
    operator_end_init,
)
from mmtele.channel.packets import CommandPacket, ParamPacket
from mmtele.errors import ScenarioError
from mmtele.operator.baselines import operator_command, operator_render
from mmtele.operator.coupling import packet_trust
from mmtele.operator.render import Render
from mmtele.scenario import load_scenario
from mmtele.seam import DeviceState
from mmtele.studies.delay import run_case


@pytest.mark.parametrize("arch", ["mmt", "dfr", "wave", "tdpa"])
def test_each_architecture_is_stable_at_zero_delay(arch: str) -> None:
    m = run_case(arch, 0.0, 0.0, 0.0)
    assert m["stable"], m["po"]
    assert m["po"]["hand"]["max_J"] <= E_BOUND and m["po"]["grip"]["max_J"] <= E_BOUND


def test_direct_force_reflection_goes_unstable_as_the_delay_grows() -> None:
    at_zero = run_case("dfr", 0.0, 0.0, 0.0)
    delayed = run_case("dfr", 10.0, 0.0, 0.0)
    # the energy the gripper port gives the operator grows by more than an order of magnitude
    # and past the bound once 10 ms of round trip sit in the loop
    assert delayed["po"]["grip"]["max_J"] > max(E_BOUND, 10.0 * at_zero["po"]["grip"]["max_J"])
    assert not delayed["stable"]


def test_tdpa_never_gives_the_operator_more_energy_than_it_took() -> None:
    m = run_case("tdpa", 500.0, 0.05, 0.2)
    assert m["po"]["hand"]["max_J"] < 1e-9 and m["po"]["grip"]["max_J"] < 1e-9
    assert m["pc_dissipated_J"] > 0.1  # the controller had work to do
    assert m["grip_error_pct"] > 20.0  # and the price is transparency


def test_wave_variables_stay_stable_at_a_long_delay_and_lose_transparency() -> None:
    at_zero = run_case("wave", 0.0, 0.0, 0.0)
    m = run_case("wave", 1000.0, 0.05, 0.2)
    assert m["stable"]
    assert m["grip_error_pct"] > 2.0 * at_zero["grip_error_pct"]


@pytest.mark.parametrize("rtt", [200.0, 2000.0])
def test_mmt_is_stable_and_transparent_with_loss_and_jitter(rtt: float) -> None:
    m = run_case("mmt", rtt, 0.05, 0.2)
    assert m["stable"]
    assert m["grip_error_pct"] <= 5.0
    assert m["hand_error_pct"] <= 10.0
    assert m["max_step_grip_N"] < 0.1 and m["max_step_hand_N"] < 0.1
    assert m["update_energy_J"] < 0.1
    assert m["slip_fraction"] < 1e-3  # 2 s with 5 % loss and 200 ms jitter: a few ticks of slip


def test_the_baselines_need_a_hand_on_the_device() -> None:
    with pytest.raises(ScenarioError, match="needs operator_side.operator: hand"):
        load_scenario("paper", ["operator_side.architecture=dfr"])


def test_the_wave_transform_keeps_the_power() -> None:
    b = 20.0
    ap = ArchParams(dfr_damping_hand=0.0, dfr_damping_grip=0.0, wave_b_hand=b, wave_b_grip=b,
                    reflect_alpha=1.0, grip_gain=40.0, wave_alpha=1.0, kp=1500.0, kd=100.0,
                    wave_d_grip=0.0, grip_force_scale=1.0, hand_force_scale=1.0)
    rng = np.random.default_rng(3)
    for _ in range(20):
        st = operator_end_init()
        dev = device_state_init(np.zeros(3), 0.05)
        dev[DeviceState.V:DeviceState.V + 3] = rng.normal(size=3)
        dev[DeviceState.WDOT] = rng.normal()
        rx = np.zeros(int(ParamPacket.N_FIELDS))
        rx[6:10] = rng.normal(size=4)  # the returning waves
        out = np.zeros(int(Render.N_OUT))
        operator_render(ARCH_WAVE, st, dev, rx, True, ap, 1e-3, out)
        cmd = np.zeros(int(CommandPacket.N_FIELDS))
        operator_command(ARCH_WAVE, st, dev, ap, cmd)
        for i in range(4):
            u = cmd[CommandPacket.WAVE + i]
            w = st[OperatorEnd.W_M + i]
            v = dev[DeviceState.V + i] if i < 3 else dev[DeviceState.WDOT]
            F_m = -(out[Render.F_HAND_RAW + i] if i < 3 else out[Render.F_FINGER_RAW])
            assert 0.5 * (u * u - w * w) == pytest.approx(F_m * v, rel=1e-9, abs=1e-12)


def _packet(flex_flags: float, std_k: float, inert_flags: float = 1.0) -> np.ndarray:
    p = np.zeros(int(ParamPacket.N_FIELDS))
    p[ParamPacket.K] = 8e4
    p[ParamPacket.M:ParamPacket.M + 3] = 0.3
    p[ParamPacket.STD_K] = std_k
    p[ParamPacket.STD_M] = 0.001
    p[ParamPacket.FLAGS_FLEX] = flex_flags
    p[ParamPacket.FLAGS_INERT] = inert_flags
    return p


def test_the_operator_side_follows_what_the_packet_vouches_for() -> None:
    assert packet_trust(_packet(-1.0, math.nan), 0, 0.2) == 1.0  # not assessed: as it comes
    assert packet_trust(_packet(0b111, 100.0), 0, 0.2) == 1.0
    assert packet_trust(_packet(0b010, 100.0), 0, 0.2) == 0.2  # K and n not identifiable
    assert packet_trust(_packet(0b111, 2e4), 0, 0.2) == 0.2  # 25 % standard deviation
    assert packet_trust(_packet(0b111, 100.0, inert_flags=0.0), 1, 0.2) == 0.2
    assert packet_trust(_packet(0b111, 100.0, inert_flags=1.0), 1, 0.2) == 1.0

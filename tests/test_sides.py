"""The live sides run the simulation's own steps: ticked in lockstep in one process, with frames
handed over directly and the channel's delays kept by the test, each side's record equals a
simulated run's to the bit, the operator side's as well as the robot side's. The deadband, the
parameter packets' sequence numbers and their age mean the same live and in simulation."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from mmtele.channel.packets import ParamPacket
from mmtele.record import COLUMNS
from mmtele.runtime.sides import LiveOperatorSide, LiveRobotSide, pair
from mmtele.runtime.wire import decode
from mmtele.scenario import load_scenario
from mmtele.simulation import build

BACK = 20  # the backward delay [ticks]: a parameter packet sent at tick k is used at k + BACK
MOTION = ["operator.motion=[{start: 1, duration: 4, frequency: 0.5, amplitude: [0.05, 0.05]}]",
          "operator.grip=[{start: 1, duration: 4, frequency: 0.25, amplitude: 0.003}]"]
CASES = {
    "position source": ["operator_side.operator=position"],
    "hand, Kelvin-Voigt, deadband": ["operator_side.operator=hand",
                                     "estimation.flexible.method=kelvin_voigt",
                                     "channel.deadband=0.02", "channel.keepalive=200 ms"],
}
# each side writes its own sequence numbers; t is the side's clock
NOT_COMPARED = {"t", "seq_cmd_tx", "seq_cmd_rx", "seq_param_tx", "seq_param_rx"}


def _lockstep(sc):  # type: ignore[no-untyped-def]
    """Both live sides ticked in one process on the simulation's clock (wall = k h): commands
    reach the robot side in their own tick, parameter frames the operator side BACK ticks
    later, as the simulated channel delivers them."""
    n, h = sc.n_ticks, sc.dt
    op, robot = pair(LiveOperatorSide(sc, n), LiveRobotSide(sc, n))
    in_flight: deque[tuple[int, bytes]] = deque()
    sent = []
    for k in range(n):
        t = k * h
        frames = []
        while in_flight and in_flight[0][0] <= k:
            frames.append((t, in_flight.popleft()[1]))
        cmd = op.tick(k, t, frames, wall=t)
        assert cmd is not None
        back = robot.tick(k, t, [(t, cmd)], wall=t)
        if back is not None:
            in_flight.append((k + BACK, back))
            sent.append((k, decode(back)))
    return op, robot, sent


@pytest.fixture(scope="module", params=list(CASES))
def case(request):  # type: ignore[no-untyped-def]
    sc = load_scenario("live", ["duration=6", f"channel.backward.delay={BACK} ms", *MOTION,
                                *CASES[request.param]])
    op, robot, sent = _lockstep(sc)
    return sc, op, robot, sent, build(sc).run().record


def _written(rec: np.ndarray) -> list[str]:
    return [c for i, c in enumerate(COLUMNS)
            if c not in NOT_COMPARED and not np.isnan(rec[:, i]).all()]


def test_the_robot_side_live_is_the_simulated_robot_side(case) -> None:  # type: ignore[no-untyped-def]
    _, _, robot, _, sim = case
    assert robot._tick.entry is not None  # the fast path was taken
    cols = _written(robot.rec)
    assert {"K_hat", "m_x_hat", "F1_true", "p_cmd_x_rx", "K_std_hat"} <= set(cols)
    for name in cols:
        i = COLUMNS.index(name)
        assert np.array_equal(robot.rec[:, i], sim[:, i], equal_nan=True), name


def test_the_operator_side_live_is_the_simulated_operator_side(case) -> None:  # type: ignore[no-untyped-def]
    _, op, _, _, sim = case
    cols = _written(op.rec)
    assert {"F_finger_render", "f_hand_x_render", "param_age_rx", "K_rx", "fade_gain_render",
            "E_hand_po", "p_hand_x_dev", "w_grip_dev"} <= set(cols)
    for name in cols:
        i = COLUMNS.index(name)
        assert np.array_equal(op.rec[:, i], sim[:, i], equal_nan=True), name


def test_live_and_simulation_send_the_same_parameter_packets(case) -> None:  # type: ignore[no-untyped-def]
    sc, _, _, sent, sim = case
    seq_tx = sim[:, COLUMNS.index("seq_param_tx")]
    ticks = np.flatnonzero(np.isfinite(seq_tx))
    assert [k for k, _ in sent] == ticks.tolist()  # the same ticks, deadband or not
    assert [f.seq for _, f in sent] == seq_tx[ticks].astype(int).tolist()
    for k, f in sent:  # and the same contents, the contact model included
        assert f.stamp == k * sc.dt
        assert f.row[ParamPacket.K] == sim[k, COLUMNS.index("K_hat")]
        assert f.row[ParamPacket.CONTACT] == (1.0 if "kelvin" in
                                              sc.estimation.flexible.method else 0.0)
    if sc.channel.deadband:
        period = sc.ticks(1.0 / sc.estimation.packet_rate)
        assert len(sent) < 0.8 * sc.n_ticks / period  # the deadband held some back


def test_the_parameter_age_is_the_time_since_the_sender_stamped_it(case) -> None:  # type: ignore[no-untyped-def]
    sc, op, _, _, sim = case
    age = op.rec[:, COLUMNS.index("param_age_rx")]
    used = op.rec[:, COLUMNS.index("seq_param_rx")]
    seq_tx = sim[:, COLUMNS.index("seq_param_tx")]
    sent_at = {int(s): k for k, s in enumerate(seq_tx) if np.isfinite(s)}
    k = np.flatnonzero(np.isfinite(age))
    assert k.size > 0.8 * sc.n_ticks
    expected = k * sc.dt - np.array([sent_at[int(s)] for s in used[k]]) * sc.dt
    assert np.array_equal(age[k], expected)  # now minus the stamp, not minus the arrival
    assert age[k].min() == pytest.approx(BACK * sc.dt)  # never younger than the delay


def test_each_live_side_builds_only_its_own_blocks(monkeypatch: pytest.MonkeyPatch) -> None:
    """An operator process builds no plant, sensors or estimators, and a robot process no
    device or rendering; the operator side's gravity is its own, not the robot side's."""
    from mmtele.simulation import builder

    def refuse(name: str):  # type: ignore[no-untyped-def]
        def f(*_args: object) -> None:
            raise AssertionError(f"{name} built")
        return f

    sc = load_scenario("live")
    with monkeypatch.context() as m:
        for name in ("build", "build_robot_side", "build_sim_robot", "build_channel"):
            m.setattr("mmtele.runtime.sides." + name, refuse(name), raising=False)
        op = LiveOperatorSide(sc, 1)
    with monkeypatch.context() as m:
        for name in ("build", "build_operator_side", "build_sim_device", "build_channel"):
            m.setattr("mmtele.runtime.sides." + name, refuse(name), raising=False)
        robot = LiveRobotSide(sc, 1)
    robot.side.est.g_W[:] = 0.0  # the robot side's estimator state is not what the operator uses
    assert (op.side.rp.g_x, op.side.rp.g_y, op.side.rp.g_z) == tuple(builder.GRAVITY_W)

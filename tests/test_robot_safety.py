"""The robot side's own safety: the reference limiter, the stop when the operator is lost, the
force reflexes. Simulated runs and the compiled steps alone; every bound is the documented one."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mmtele.record import COLUMNS
from mmtele.robot.limiter import (
    REF_N,
    REF_P,
    REF_U,
    LimiterParams,
    limiter_follow,
    limiter_stop,
    stop_distance,
)
from mmtele.robot.safety import SAFE_REFLEX, SAFE_REFLEX_T, SAFE_STOPPED
from mmtele.scenario import load_scenario
from mmtele.simulation import build

LP = LimiterParams(v_max=0.5, a_max=10.0, a_stop=3.0)
H = 1e-3


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0),
                          st.floats(-20.0, 20.0)), min_size=1, max_size=40),
       st.integers(1, 200))
def test_the_reference_never_exceeds_its_speed_or_acceleration(
        jumps: list[tuple[float, float, float, float]], hold: int) -> None:
    ref = np.zeros(REF_N)
    p, v = np.empty(3), np.empty(3)
    u_last = np.zeros(3)
    for x, y, z, speed in jumps:  # commands that jump anywhere, with any velocity field
        p_c, v_c = np.array([x, y, z]), np.array([speed, 0.0, 0.0])
        for _ in range(hold):
            p[:], v[:] = p_c, v_c
            limiter_follow(LP, H, ref, p, v, p, v)
            u = ref[REF_U:REF_U + 3]
            assert np.linalg.norm(u) <= LP.v_max * (1 + 1e-12)
            assert np.linalg.norm(u - u_last) <= LP.a_max * H * (1 + 1e-9)
            assert np.linalg.norm(v) <= LP.v_max * (1 + 1e-12)  # the feed-forward too
            u_last = u.copy()


def test_a_smooth_command_passes_unchanged_and_a_jump_is_reached() -> None:
    ref = np.zeros(REF_N)
    p, v = np.empty(3), np.empty(3)
    t = np.arange(2000) * H
    for k in range(2000):  # 2 cm at 1 Hz from rest: 0.13 m/s, 0.8 m/s^2
        p[:] = (0.02 * (1.0 - np.cos(2 * np.pi * t[k])), 0.0, 0.0)
        v[:] = (0.02 * 2 * np.pi * np.sin(2 * np.pi * t[k]), 0.0, 0.0)
        want = p.copy(), v.copy()
        assert limiter_follow(LP, H, ref, p, v, p, v)
        assert np.array_equal(p, want[0]) and np.array_equal(v, want[1])
    target = np.array([0.2, 0.1, 0.0])  # a jump of 22 cm
    for _ in range(3000):
        p[:], v[:] = target, 0.0
        limiter_follow(LP, H, ref, p, v, p, v)
    assert np.allclose(ref[REF_P:REF_P + 3], target, atol=1e-9)


@pytest.mark.parametrize("speed", [0.05, 0.2, 0.5])
def test_a_stop_ends_within_its_stated_distance(speed: float) -> None:
    ref = np.zeros(REF_N)
    ref[REF_U] = speed
    p, v = np.empty(3), np.empty(3)
    for _ in range(2000):
        limiter_stop(LP, H, ref, p, v)
    assert ref[REF_U] == 0.0
    assert 0.9 * speed**2 / (2 * LP.a_stop) <= ref[REF_P] <= stop_distance(speed, LP.a_stop, H)


def _col(name: str) -> int:
    return COLUMNS.index(name)


def test_the_arm_stops_near_where_it_was_when_the_operator_was_lost() -> None:
    """A 5 s outage of the operator-to-robot link while the operator moves: the robot side
    notices after the link timeout, brakes, and holds. Without the stop the arm kept the last
    velocity feed-forward and settled centimetres away."""
    sc = load_scenario("teleop", ["channel.forward.outage={start: 10, duration: 5}"])
    sim = build(sc)
    sim.advance(sc.n_ticks)
    rec = sim.record
    t = rec[:, _col("t")]
    seq = rec[:, _col("seq_cmd_rx")]
    changed = np.flatnonzero((np.diff(seq) != 0) & (t[1:] < 14.9)) + 1
    heard = t[changed[-1]]  # the last command taken before the outage
    lost = int(np.searchsorted(t, heard + sc.link_timeout, side="right"))
    p = rec[:, [_col(f"p_ee_{a}_true") for a in "xyz"]]
    ref = rec[:, [_col(f"p_cmd_{a}_rx") for a in "xyz"]]
    u = np.linalg.norm(ref[lost] - ref[lost - 1]) / sc.dt  # the reference's speed at detection
    during = slice(lost, int(np.searchsorted(t, 14.9)))
    moved = np.max(np.linalg.norm(p[during] - p[lost], axis=1))
    bound = stop_distance(u, sc.safety.stop_deceleration, sc.dt) + 2e-3  # + the impedance's lag
    assert moved <= bound, (moved, bound, u)
    settled = np.linalg.norm(p[int(np.searchsorted(t, 14.9))] - p[lost])
    assert settled <= bound
    assert sim.robot_side.control.safe[SAFE_STOPPED] > 4000  # stopping or stopped: the outage
    # the reference holds once stopped, and the arm follows the operator again afterwards
    still = ref[int(np.searchsorted(t, 11.0)):int(np.searchsorted(t, 14.9))]
    assert np.ptp(still, axis=0).max() == 0.0
    back = int(np.searchsorted(t, 16.0))
    assert np.linalg.norm(ref[back] - rec[back, [_col(f"p_cmd_{a}_tx") for a in "xyz"]]) < 0.01


def test_a_squeeze_past_the_finger_limit_trips_the_reflex_and_releases() -> None:
    sc = load_scenario("paper-squeeze", ["safety.finger_force_max=18 N"])  # it squeezes to 24 N
    sim = build(sc)
    sim.advance(sc.n_ticks)
    rec = sim.record
    safe = sim.robot_side.control.safe
    assert safe[SAFE_REFLEX] == 1.0  # the finger-force reflex, latched
    k = int(np.searchsorted(rec[:, _col("t")], safe[SAFE_REFLEX_T]))
    f = rec[:, _col("F1_true")]
    # it trips as the grasp force (the fingers' mean, a tick old) passes the limit
    assert k > 1000 and np.max(f[:k - 2]) <= 18.0 + 0.1 and np.max(f[k - 2:k + 2]) > 17.9
    # within a quarter second the gripper has opened to its last safe width, and holds there
    assert np.max(f[k + 250:]) <= 18.0
    ref = rec[k + 250:, [_col(f"p_cmd_{a}_rx") for a in "xyz"]]
    assert np.ptp(ref, axis=0).max() == 0.0

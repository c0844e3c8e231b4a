"""A streamed run is the run held whole, to the bit, and holds a piece whatever its length."""

from __future__ import annotations

import numpy as np
import pytest

from mmtele.scenario import load_scenario
from mmtele.simulation import build
from mmtele.simulation.tapes import PIECE, RING

# a link with every random impairment, an object that steps, and a run longer than the tapes
IMPAIRED = ["duration=40", "channel.forward={delay: 20 ms, jitter: 3 ms, loss: 0.05, "
            "duplicate: 0.02}", "channel.backward={delay: 30 ms, jitter: 5 ms, loss: 0.1}"]


@pytest.mark.parametrize(("scenario", "overrides"), [
    ("paper-stiffness-step", []),
    ("live", IMPAIRED),
    ("teleop", []),
])
def test_a_streamed_run_is_the_whole_run_to_the_bit(scenario: str, overrides: list[str]) -> None:
    sc = load_scenario(scenario, overrides)
    assert sc.n_ticks > RING  # the tapes wrap
    whole = build(sc).run().record
    sim = build(sc, keep=False)
    pieces: list[np.ndarray] = []
    sim.run(chunk_ticks=777, sink=lambda rows: pieces.append(rows.copy()))
    streamed = np.concatenate(pieces)
    assert sim.record.shape[0] == PIECE  # a piece in memory, not the run
    assert streamed.shape == whole.shape
    assert np.array_equal(streamed, whole, equal_nan=True)


def test_the_memory_a_streamed_run_holds_does_not_grow_with_its_length() -> None:
    sizes = []
    for duration in (150, 1200):
        sim = build(load_scenario("paper", [f"duration={duration}"]), keep=False)
        arrays = [sim.record, sim.robot.sensors.noise, sim.device.script.p,
                  sim.channel.fwd.draws, sim.channel.bwd.draws]
        sizes.append(sum(a.nbytes for a in arrays))
    assert sizes[0] == sizes[1]

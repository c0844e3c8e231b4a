"""Shared fixtures. Seeds are fixed in every test that draws random numbers."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"


OWN_CORES = frozenset({
    "test_dds_pinning", "test_ros2",  # DDS participants on loopback
    "test_default_key", "test_live", "test_security", "test_run_progress",  # sides at 1 kHz
    "test_franka",  # the arm's 1 kHz loop against franky-sim
    "test_liveview",  # a side publishing as it ticks
    "test_loops",  # two compiled loops at 1 kHz, in threads
    "test_netns",  # the sides in network namespaces
    "test_playback",  # a live robot side on a recording
})
"""The test files that keep the machine's cores to themselves: each runs a side's real-time loop
(or a DDS participant), so ``tests/suite.py`` runs them one at a time after
the rest, which it spreads over worker processes. They are marked ``own_cores``."""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.path.stem in OWN_CORES:
            item.add_marker(pytest.mark.own_cores)


@pytest.fixture
def short_scenario_path() -> Path:
    """A 12 s scenario on top of ``paper``: both bands, short."""
    return DATA / "short.yaml"


@pytest.fixture(autouse=True, scope="session")
def _own_config_folder(tmp_path_factory: pytest.TempPathFactory) -> None:
    """The suite's own configuration folder (the per-user link key goes there), for this
    process and every side it starts: the user's own is never touched."""
    import os

    os.environ["XDG_CONFIG_HOME"] = str(tmp_path_factory.mktemp("config"))

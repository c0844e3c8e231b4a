"""Shared fixtures. Seeds are fixed in every test that draws random numbers."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"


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

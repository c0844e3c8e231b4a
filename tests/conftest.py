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

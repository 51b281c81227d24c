"""Shared fixtures: where the shared reference data lives, and skipping without it."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]


def shared_data_dir() -> Path:
    """``../shared/data`` beside the checkout, or ``$FOOTFALL_SHARED_DATA``."""
    override = os.environ.get("FOOTFALL_SHARED_DATA")
    return Path(override) if override else REPO_ROOT.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The shared data folder; tests that need it skip where it is absent."""
    path = shared_data_dir()
    if not path.is_dir():
        pytest.skip(f"shared reference data not found at {path} (set FOOTFALL_SHARED_DATA)")
    return path


@pytest.fixture
def processes(tmp_path):
    """``footfall`` subprocesses of one test, logged under ``tmp_path``, all stopped after it."""
    from network_helpers import Processes

    with Processes(tmp_path) as group:
        yield group

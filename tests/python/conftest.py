"""Shared fixtures: where the real data lives (``HIG_ENV_SHARED_DATA`` or ``../shared/data``)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def shared_data_dir() -> Path:
    """The folder of real data files: ``$HIG_ENV_SHARED_DATA`` or ``<repo>/../shared/data``."""
    env = os.environ.get("HIG_ENV_SHARED_DATA")
    return Path(env) if env else REPO.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    path = shared_data_dir()
    if not path.is_dir():
        pytest.skip(f"real data folder {path} is absent (set HIG_ENV_SHARED_DATA)")
    return path

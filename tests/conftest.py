"""Fixtures shared by the report and viewer tests (an example plan without the optimizer, and
the screenshot folder). Test modules that define their own `station` or `plan` fixture override
these."""
import os
from pathlib import Path

import pytest

ARTIFACTS = Path(os.environ.get("ROBOCELL_ARTIFACTS", Path(__file__).resolve().parent / "artifacts"))


@pytest.fixture(scope="session")
def artifacts() -> Path:
    """Where the browser tests leave their screenshots (tests/artifacts/, ignored by git)."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    (ARTIFACTS / ".gitignore").write_text("*\n")
    return ARTIFACTS


@pytest.fixture(scope="session")
def station():
    from robocell.report.fixture import example_station
    return example_station()


@pytest.fixture(scope="session")
def plan(station):
    from robocell.report.fixture import example_plan
    return example_plan(station, robustness_runs=100)

"""Shared pytest fixtures: the bundled robot, a sample plan, the repo and reference data."""

from pathlib import Path

import pytest
from _sample_plan import sample_plan

import dualasm

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


@pytest.fixture(scope="session")
def reference_dir() -> Path:
    """The public Nextage Open reference description, <repo>/../shared/reference/nextage."""
    ref = REPO.parent / "shared" / "reference" / "nextage"
    if not (ref / "urdf" / "NextageOpen.urdf").is_file():
        pytest.skip(f"reference data not found: {ref}/urdf/NextageOpen.urdf is absent")
    return ref


@pytest.fixture(scope="module")
def robot():
    """The bundled Nextage with its Robotiq hands (one per test module)."""
    return dualasm.Robot.nextage()


@pytest.fixture(scope="module")
def plan(robot):
    """A small successful plan built without planning (tests/python/_sample_plan.py)."""
    return sample_plan(robot)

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
def db(tmp_path_factory):
    """A grasp DB (SQLite) in a temporary folder, one per test module."""
    from dualasm.grasps.db import GraspDB

    with GraspDB(tmp_path_factory.mktemp("grasps") / "grasps.sqlite") as d:
        yield d


@pytest.fixture(scope="module")
def plan(robot):
    """A small successful plan built without planning (tests/python/_sample_plan.py)."""
    return sample_plan(robot)


@pytest.fixture(scope="session")
def postgres():
    """A real PostgreSQL server of Debian's package, started for this session in its own
    folder (tests/python/pg_server.py) and stopped afterwards. Skips where the package is
    absent, unless DUALASM_REQUIRE_POSTGRES=1 (scripts/test.sh sets it: CI must run these)."""
    import os

    from pg_server import LocalPostgres, server_bin

    if server_bin() is None:
        if os.environ.get("DUALASM_REQUIRE_POSTGRES") == "1":
            pytest.fail("DUALASM_REQUIRE_POSTGRES=1 but no PostgreSQL server is installed")
        pytest.skip("no PostgreSQL server here (apt-get install postgresql)")
    with LocalPostgres() as pg:
        yield pg


@pytest.fixture
def pg_url(postgres, request):
    """The URL of a new, empty database on the session's server (one per test)."""
    import re

    name = re.sub(r"[^a-z0-9_]", "_", request.node.name.lower())[:40]
    return postgres.create_database(f"t_{name}_{id(request) % 100000}")

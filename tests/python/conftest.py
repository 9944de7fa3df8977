"""Shared fixtures: where the eots binaries and the third-party test data are."""
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _shared_data():
    d = pathlib.Path(os.environ.get("EOTS_SHARED_DATA", ROOT.parent / "shared" / "data"))
    return d if (d / "README.md").is_file() else None


@pytest.fixture(scope="session")
def eots_bin():
    p = pathlib.Path(os.environ.get("EOTS_BIN", ROOT / "target" / "debug" / "eots"))
    if not p.is_file():
        pytest.fail(f"eots binary not found at {p}: run tests/run (it builds it)")
    return p


@pytest.fixture(scope="session")
def welch_bin():
    p = pathlib.Path(
        os.environ.get("EOTS_WELCH_BIN", ROOT / "target" / "debug" / "examples" / "welch_file")
    )
    if not p.is_file():
        pytest.fail(f"welch_file example not found at {p}: run tests/run (it builds it)")
    return p


@pytest.fixture(scope="session")
def shared_data():
    d = _shared_data()
    if d is None:
        if os.environ.get("EOTS_REQUIRE_SHARED_DATA") == "1":
            pytest.fail("EOTS_REQUIRE_SHARED_DATA=1 but ../shared/data is missing")
        sys.stderr.write("\n!!!! SKIPPED: third-party test data (../shared/data) not found !!!!\n")
        pytest.skip("third-party test data (../shared/data) not found")
    return d


def run(cmd, **kw):
    """Run a command, return CompletedProcess; text mode."""
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)


def pytest_configure(config):
    # Registers the marker of the node tests (they still run by default: CI runs everything).
    config.addinivalue_line("markers", "slow: starts real node processes; takes seconds")


@pytest.fixture
def ros_domain_id():
    """A ROS_DOMAIN_ID of this test alone, so tests cannot see each other's nodes."""
    from nodes_helpers import next_domain_id

    return next_domain_id()


@pytest.fixture
def isolated_netns():
    """Fails unless this process is in a private network namespace with only `lo`: every
    process that opens DDS must be (tests/run and /work/shared/tools/isolated arrange it)."""
    from nodes_helpers import require_isolated_netns

    require_isolated_netns()

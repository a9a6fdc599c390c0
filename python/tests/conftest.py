"""Shared fixtures of the Python tests (run by ctest: python/CMakeLists.txt).

ctest sets PYTHONPATH to <build>/python, COTRANS_CLI to the built command-line tool and
COTRANS_SOURCE to the source tree. A session that collects no test fails (pytest's exit
status 5 is not success for ctest, and the message says why).
"""
import os
import pathlib
import subprocess

import pytest

SOURCE = pathlib.Path(os.environ.get("COTRANS_SOURCE", pathlib.Path(__file__).parents[2]))


@pytest.fixture(scope="session")
def cli():
    """Path of the `cotrans` executable of the same build."""
    path = os.environ.get("COTRANS_CLI")
    if not path or not os.path.exists(path):
        pytest.fail("COTRANS_CLI does not name the built cotrans tool (run through ctest)")
    return path


@pytest.fixture(scope="session")
def source():
    return SOURCE


@pytest.fixture
def short_scenario(source):
    """scenarios/test-short.yaml: a short flight for tests."""
    return source / "scenarios" / "test-short.yaml"


def run_cli(cli, *args, **kw):
    return subprocess.run([cli, *map(str, args)], capture_output=True, text=True, timeout=300, **kw)


def pytest_sessionfinish(session, exitstatus):
    if session.testscollected == 0:
        session.exitstatus = 5
        print("\nno test collected: a Python test file lost its tests (this is a failure)")

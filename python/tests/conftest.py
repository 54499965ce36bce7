"""Fixtures of the Python package's tests: the repository's folders, the `maglev` binary (to
compare with the command line), and scratch folders."""

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(os.environ.get("MAGLEV_ROOT", pathlib.Path(__file__).resolve().parents[2]))


@pytest.fixture
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture
def cli():
    """Runs the `maglev` binary (MAGLEV) and returns its stdout; fails on a nonzero exit."""
    binary = os.environ.get("MAGLEV")
    if not binary:
        pytest.fail("MAGLEV must name the maglev binary (maglev-cli/tests/python.rs sets it)")

    def run(*args, check=True):
        done = subprocess.run([binary, *map(str, args)], capture_output=True, text=True)
        if check and done.returncode != 0:
            raise AssertionError(f"maglev {' '.join(map(str, args))}: {done.stderr}")
        return done

    return run


def load_json(path):
    with open(path) as f:
        return json.load(f)

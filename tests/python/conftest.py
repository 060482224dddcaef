"""Shared fixtures of the Python tests: the built CLI (ADAPTUNE_BINARY, set by ctest) to compare
against, and the paper case's config."""
import csv
import json
import os
import subprocess

import pytest

import adaptune


@pytest.fixture(scope="session")
def cli():
    """Runs `adaptune ARGS... --out DIR` and returns DIR (pathlib.Path)."""
    binary = os.environ.get("ADAPTUNE_BINARY")
    if not binary or not os.path.exists(binary):
        pytest.fail("ADAPTUNE_BINARY must name the built adaptune executable (ctest sets it)")

    def run(tmp_path, *args):
        out = tmp_path / "out"
        subprocess.run([binary, *args, "--config", adaptune.paper_config_path(), "--out",
                        str(out)], check=True, stdout=subprocess.DEVNULL)
        return out

    return run


@pytest.fixture(scope="session")
def paper():
    return adaptune.load_config()


def read_csv(path):
    """The columns of a CSV file as lists of strings, by header name."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return {name: [r[i] for r in rows[1:]] for i, name in enumerate(rows[0])}


def read_json(path):
    with open(path) as f:
        return json.load(f)

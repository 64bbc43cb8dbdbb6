"""Fixtures of gyrocal's Python tests: the program beside the module, and the files both read.

Every "same result" test runs the gyrocal program (GYROCAL, set by ctest) on the same input and
compares what it wrote with what the module returns.
"""
import json
import os
import pathlib
import subprocess

import numpy as np
import pytest

SOURCE = pathlib.Path(os.environ.get("GYROCAL_SOURCE", pathlib.Path(__file__).resolve().parents[2]))
REAL = SOURCE / "tests" / "data" / "mpu6050-hand"


def program():
    path = os.environ.get("GYROCAL")
    if not path:
        pytest.fail("GYROCAL (the gyrocal program) is not set: run the tests through ctest")
    return path


def run(*args, cwd=None):
    """Runs the program; fails the test with its message when it exits non-zero."""
    r = subprocess.run([program(), *map(str, args)], cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        pytest.fail(f"gyrocal {' '.join(map(str, args))}: exit {r.returncode}\n{r.stderr}")
    return r


def read_csv(path):
    """A CSV the program wrote: its header's names and its numbers (comment lines skipped)."""
    with open(path) as f:
        lines = [line for line in f if not line.startswith("#")]
    names = lines[0].strip().split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    return {name: data[:, i] for i, name in enumerate(names)}


def read_json(path):
    with open(path) as f:
        return json.load(f)


@pytest.fixture(scope="session")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("gyrocal")


@pytest.fixture(scope="session")
def rate_table(work):
    """A simulated rate-table session of the paper's gyro: its plan, log and the program's means and model."""
    d = work / "table"
    d.mkdir()
    run("plan", "--max-dps", 100, "--hold-s", 15, "--out", d / "plan.json")
    run("simulate", "--plan", d / "plan.json", "--seed", 3, "--out", d / "log.csv")
    run("segment", "--log", d / "log.csv", "--out", d / "means.csv")
    run("fit", "--means", d / "means.csv", "--out", d / "linear.json")
    return d


@pytest.fixture(scope="session")
def thermal(work):
    """A simulated chamber cycle and the program's thermal model of it (with its lag)."""
    d = work / "thermal"
    d.mkdir()
    run("plan", "--thermal", "--cycle", "--from-c", -10, "--to-c", 40, "--ramp-c-per-min", 2, "--soak-min", 10,
        "--out", d / "cycle.json")
    run("simulate", "--plan", d / "cycle.json", "--device", "mpu6050", "--seed", 1, "--out", d / "cycle.csv")
    run("fit", "--thermal", "--log", d / "cycle.csv", "--hysteresis", "lag", "--out", d / "thermal.json")
    return d

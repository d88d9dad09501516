"""Shared fixtures: seeded data, the real surveys in tests/data, an artefacts folder, a loopback
Dask cluster."""

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from _helpers import ARTIFACTS, free_port

from processing import Survey


@pytest.fixture
def artifacts():
    ARTIFACTS.mkdir(exist_ok=True)
    return ARTIFACTS


@pytest.fixture
def small_survey():
    """A short zig-zag track with two rows lacking a fix and some carried columns."""
    rng = np.random.default_rng(7)
    n = 40
    east = 500000.0 + 0.05 * np.arange(n) + rng.normal(scale=0.01, size=n)
    north = 4000000.0 + rng.normal(scale=0.01, size=n)
    has_fix = np.ones(n, bool)
    has_fix[[5, 17]] = False
    east_in = np.where(has_fix, east, np.nan)
    north_in = np.where(has_fix, north, np.nan)
    table = pd.DataFrame(
        {
            "Easting": east_in,
            "Northing": north_in,
            "EM61": rng.normal(size=n),
            "Operator": ["ann" if i % 2 else "bob" for i in range(n)],
            "Count": np.arange(n, dtype=np.int64),
        }
    )
    fixes = pd.DataFrame({"easting": east_in, "northing": north_in, "has_fix": has_fix})
    return Survey(
        fixes, table=table, crs="EPSG:32616", roles={"easting": "Easting", "northing": "Northing"}
    )


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """`dask scheduler` and two one-thread `dask worker` processes, on 127.0.0.1 only."""
    logs = tmp_path_factory.mktemp("dask")
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "TQDM_DISABLE": "1"}
    dask = Path(sys.executable).parent / "dask"
    common = ["--host", "127.0.0.1", "--no-dashboard"]
    commands = [[dask, "scheduler", "--port", str(port), *common]]
    commands += [[dask, "worker", address, "--nthreads", "1", "--nworkers", "1", *common,
                  "--name", f"w{i}"] for i in range(2)]  # fmt: skip
    files = [open(logs / f"{k}.log", "w") for k in range(3)]
    procs = [
        subprocess.Popen(c, stdout=f, stderr=subprocess.STDOUT, env=env)
        for c, f in zip(commands, files, strict=True)
    ]
    from distributed import Client

    deadline = time.monotonic() + 60
    try:
        while True:
            try:
                with Client(address, timeout="5s") as client:
                    if len(client.scheduler_info()["workers"]) == 2:
                        break
            except OSError:
                pass
            if time.monotonic() > deadline:
                pytest.fail("the loopback Dask cluster did not come up in 60 s")
            time.sleep(0.5)
        yield address
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
        for f in files:
            f.close()

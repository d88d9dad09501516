"""Studies on Dask: the local scheduler and a real dask.distributed cluster on loopback."""

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from _helpers import free_port

from processing.studies import gps_filter_study, motion_study

BIN = Path(sys.executable).parent


def tasks_seen_by(address, prefix):
    from distributed import Client

    with Client(address, timeout="10s") as client:
        return client.run_on_scheduler(
            lambda dask_scheduler: sum(
                len(tp.all_durations) > 0 or sum(tp.state_counts.values()) > 0
                for name, tp in dask_scheduler.task_prefixes.items()
                if name.startswith(prefix)
            )
        )


@pytest.mark.slow
def test_cli_study_on_a_cluster_equals_the_local_run(cluster, tmp_path):
    env = {**os.environ, "TQDM_DISABLE": "1"}
    base = [
        sys.executable,
        "-m",
        "processing.cli",
        "study",
        "gps-filters",
        "--realizations",
        "6",
        "--seed",
        "3",
    ]
    remote = subprocess.run(
        [*base, "--scheduler", cluster, "--out", tmp_path / "remote.csv"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert remote.returncode == 0, remote.stderr
    local = subprocess.run(
        [*base, "--out", tmp_path / "local.csv"], capture_output=True, text=True, env=env
    )
    assert local.returncode == 0, local.stderr
    for stem in ("", "_by_measurement", "_best_order"):
        pd.testing.assert_frame_equal(
            pd.read_csv(tmp_path / f"remote{stem}.csv"), pd.read_csv(tmp_path / f"local{stem}.csv")
        )
    assert tasks_seen_by(cluster, "run_filter_task") >= 1


def test_motion_study_is_scheduler_independent(cluster):
    kw = dict(realizations=2, variances=[1e-5, 1e-3], seed=7, progress=False)
    on_cluster = motion_study(scheduler=cluster, **kw)
    here = motion_study(scheduler="sync", **kw)
    pd.testing.assert_frame_equal(on_cluster.realizations, here.realizations)


@pytest.mark.parametrize("scheduler", [None, "threads", "sync"])
def test_local_schedulers_agree(scheduler):
    kw = dict(
        realizations=3,
        paths=["line", "arc-1/2"],
        variances=[0.1],
        correlations=[0.5],
        orders=[2, 6],
        progress=False,
        seed=1,
    )
    reference = gps_filter_study(scheduler="sync", **kw).summary
    pd.testing.assert_frame_equal(gps_filter_study(scheduler=scheduler, **kw).summary, reference)


@pytest.mark.slow
def test_unreachable_scheduler_is_a_clear_error():
    from processing import SurveyError

    port = free_port()  # nothing listens there
    with pytest.raises(SurveyError, match="cannot reach the Dask scheduler"):
        gps_filter_study(
            realizations=2,
            paths=["line"],
            variances=[0.1],
            correlations=[0.0],
            orders=[2],
            progress=False,
            scheduler=f"tcp://127.0.0.1:{port}",
        )


def test_campaign_on_the_cluster(cluster, tmp_path):
    """`cartgps process FOLDER --scheduler tcp://...` sends one task per survey there."""
    from processing.simulation import realistic_survey

    src = tmp_path / "in"
    src.mkdir()
    for seed in (1, 2):
        realistic_survey(seed=seed, origin=(5e5 + 20 * seed, 4.4e6)).data.to_csv(
            src / f"s{seed}.csv", index=False
        )
    env = {**os.environ, "TQDM_DISABLE": "1"}
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "processing.cli",
            "process",
            str(src),
            "--crs",
            "EPSG:32616",
            "--scheduler",
            cluster,
            "--out",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        env=env,
    )
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "out" / "s1.gpkg").exists() and (tmp_path / "out" / "s2.gpkg").exists()
    assert tasks_seen_by(cluster, "run_survey_task") >= 1

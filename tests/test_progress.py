"""The one ``progress=`` convention (docs/conventions.md, Progress): None, True or a callable.

The callable form is checked on the real work (a survey read, a study and ``map_tasks``
on Dask's local multiprocessing scheduler); the bar form through the real ``cartgps``
command, whose stderr must hold a bar unless ``TQDM_DISABLE=1``.
"""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from _helpers import ROOT

from processing import SurveyError, as_progress, read_survey
from processing.studies import motion_study
from processing.workflow import map_tasks

CARTGPS = str(Path(sys.executable).with_name("cartgps"))
EXAMPLE = ROOT / "example_surveys" / "realistic_survey.csv"
#: A tqdm bar line: "label:  40%|████      | 4/10 ..."
BAR = re.compile(r"\d+%\|")


class Recorder:
    """A ``progress(fraction, message)`` callable that keeps every call."""

    def __init__(self):
        self.calls = []

    def __call__(self, fraction, message):
        self.calls.append((fraction, message))

    def check(self):
        """Fractions are floats in [0, 1], never decrease, end at 1.0; messages are text."""
        assert self.calls, "the callable was never called"
        fractions = [f for f, _ in self.calls]
        assert all(isinstance(f, float) and 0.0 <= f <= 1.0 for f in fractions), fractions
        assert fractions == sorted(fractions), fractions
        assert fractions[-1] == 1.0
        assert all(isinstance(m, str) for _, m in self.calls)
        return fractions


def _negate(x):
    return -x


def test_read_survey_reports_fraction_and_message():
    record = Recorder()
    survey = read_survey(EXAMPLE, progress=record)
    assert len(survey) > 100
    fractions = record.check()
    assert len(fractions) >= 3  # the format, the parse, the end
    assert any(message for _, message in record.calls)


def test_map_tasks_reports_each_finished_task_on_the_local_dask_scheduler():
    record = Recorder()
    tasks = list(range(7))
    # None is Dask's local multiprocessing scheduler: the callable runs in this process
    assert map_tasks(_negate, tasks, None, record, desc="negate") == [-t for t in tasks]
    fractions = record.check()
    assert fractions == pytest.approx([(k + 1) / 7 for k in range(7)])
    assert record.calls[-1][1] == "negate: 7 of 7"


def test_map_tasks_without_tasks_still_ends_at_one():
    record = Recorder()
    assert map_tasks(_negate, [], None, record) == []
    assert record.check() == [1.0]


def test_a_study_reports_to_a_callable():
    record = Recorder()
    study = motion_study(realizations=2, variances=[1e-5], progress=record)
    assert len(study.realizations)
    fractions = record.check()
    assert len(fractions) == 2  # one per task: 2 realizations of one variance


def test_none_and_false_are_silent_and_bad_values_are_refused(capsys):
    assert map_tasks(_negate, [1, 2], "sync", None) == [-1, -2]
    assert map_tasks(_negate, [1, 2], "sync", False) == [-1, -2]
    assert capsys.readouterr().err == ""
    with pytest.raises(SurveyError, match=r"progress must be None, True or False.*got 'yes'"):
        as_progress("yes")


def test_true_draws_a_bar_that_ends_at_the_total(capsys):
    if os.environ.get("TQDM_DISABLE"):
        pytest.skip("TQDM_DISABLE is set for this test run")
    map_tasks(_negate, [1, 2, 3], "sync", True, desc="negate")
    err = capsys.readouterr().err
    assert "negate" in err and "3/3" in err


def test_a_callable_sees_fractions_that_never_go_back():
    record = Recorder()
    report = as_progress(record)
    for fraction in (0.2, 0.1, 0.5, 1.5, 0.7):
        report(fraction, "step")
    # clipped to [0, 1], never back, and nothing after the end
    assert [f for f, _ in record.calls] == [0.2, 0.2, 0.5, 1.0]


def _cartgps(*args, quiet, cwd):
    env = {k: v for k, v in os.environ.items() if k != "TQDM_DISABLE"}
    if quiet:
        env["TQDM_DISABLE"] = "1"
    done = subprocess.run(
        [CARTGPS, *map(str, args)], capture_output=True, text=True, env=env, cwd=cwd
    )
    assert done.returncode == 0, done.stderr
    return done.stderr


@pytest.mark.slow
@pytest.mark.parametrize("quiet", [True, False])
def test_cartgps_study_bar_honours_tqdm_disable(tmp_path, quiet):
    err = _cartgps(
        "study", "motion", "--realizations", "1", "--out", tmp_path / "motion.csv",
        quiet=quiet, cwd=tmp_path,
    )  # fmt: skip
    if quiet:
        assert not BAR.search(err), err
    else:
        assert BAR.search(err) and "motion study" in err, err


@pytest.mark.slow
@pytest.mark.parametrize("quiet", [True, False])
def test_cartgps_campaign_bar_honours_tqdm_disable(tmp_path, quiet):
    for name in ("a.csv", "b.csv"):
        shutil.copy(EXAMPLE, tmp_path / name)
    err = _cartgps(
        "process", tmp_path / "a.csv", tmp_path / "b.csv", "--out", tmp_path / "out",
        quiet=quiet, cwd=tmp_path,
    )  # fmt: skip
    if quiet:
        assert not BAR.search(err), err
    else:
        assert BAR.search(err) and "campaign" in err, err

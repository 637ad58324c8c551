"""The report's tables without ROS: a NaN never reaches the machine-readable table, and runs of one controller
are told apart by their labels (reports of real recordings: tests/test_report.py, tests/test_review.py)."""
from __future__ import annotations

from pathlib import Path

import pytest

from acls_report import RunData
from acls_report.load import label_runs
from acls_report.table import touchdown_json


def test_a_nan_never_reaches_touchdown_json():
    with pytest.raises(ValueError):
        touchdown_json([{"vertical_error": float("nan")}])


def test_runs_of_one_controller_in_one_folder_are_numbered():
    runs = [RunData(path=Path("/r/a/run.mcap"), controller="lqti"), RunData(path=Path("/r/a/run.mcap"),
                                                                             controller="lqti"),
            RunData(path=Path("/r/b/run.mcap"), controller="lqti+mpc", complete=False)]
    label_runs(runs)
    assert [r.label for r in runs] == ["LQTI only #1", "LQTI only #2", "LQTI+MPC [INCOMPLETE]"]

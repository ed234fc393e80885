"""tools/repeat_integration.py: the run table is parsed from run_integration.sh's own summary lines."""
from __future__ import annotations

import os
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tools"))

import repeat_integration as ri  # noqa: E402

LOG = """[integration] roslaunch file checks, install space (pytest)
48 passed in 71.72s (0:01:11)
[integration] ok   active_perception.test: 5 test cases in 5 test nodes (77 s)
[integration] FAIL nav_server.test (rc=1, 94 s); last lines of /x/nav_server.log:
    [social_active_perception.rosunit-nav_server_goals/test_7][FAILURE]
[integration] ok   tiago_launch.test: 4 test cases in 4 test nodes (19 s)
[integration] failed: nav_server.test
integration: 109 passed, 1 failed
"""
PYTEST_LOG = """[integration] roslaunch file checks, install space (pytest)
FAILED test/integration/test_install_space.py::test_dr_spaam_node_from_the_install_space_publishes
1 failed, 60 passed in 164.43s (0:02:44)
[integration] failed: launch file checks
integration: 128 passed, 1 failed
"""


def test_parse_log_counts_and_failed_files():
    assert ri.parse_log(LOG) == {"cases_passed": 109, "cases_failed": 1, "failed_files": ["nav_server.test"],
                                 "summary_found": True}
    assert ri.parse_log(PYTEST_LOG)["failed_files"] == [
        "test_install_space.py::test_dr_spaam_node_from_the_install_space_publishes"]
    # a run killed before its summary line counts nothing and says so
    assert ri.parse_log("[integration] ok   a.test: 1 test cases in 1 test nodes (3 s)\n")["summary_found"] is False


def test_markdown_table_has_a_row_per_run_and_the_pass_count():
    runs = [{"run": 1, "passed": True, "rc": 0, "cases_passed": 110, "cases_failed": 0, "failed_files": [],
             "wall_s": 600.4, "load_1min_before": 7.5},
            {"run": 2, "passed": False, "rc": 1, "cases_passed": 109, "cases_failed": 1,
             "failed_files": ["nav_server.test"], "wall_s": 610.0, "load_1min_before": 9.25}]
    text = ri.markdown(runs, ["--runs", "2"])
    assert text.startswith(ri.TITLE + "\n")
    assert "`python tools/repeat_integration.py --runs 2`" in text
    assert "| 1 | pass | 110 | 0 | - | 600 | 7.50 |" in text
    assert "| 2 | FAIL (rc 1) | 109 | 1 | nav_server.test | 610 | 9.25 |" in text
    assert text.rstrip().endswith("1 of 2 runs passed.")


def test_runs_must_be_positive(capsys):
    assert ri.main(["--runs", "0", "--no-write"]) == 2
    assert "--runs must be >= 1" in capsys.readouterr().err

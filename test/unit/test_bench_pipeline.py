"""benchmarks/bench_pipeline.py: which pipelines it measures (read from the perception config) and its verdict."""
from __future__ import annotations

import importlib.util
import os
import sys

from social_active_perception.io_utils import package_path


def _bench():
    spec = importlib.util.spec_from_file_location("bench_pipeline", package_path("benchmarks", "bench_pipeline.py"))
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclass looks its module up
    spec.loader.exec_module(mod)
    return mod


def _config(tmp_path, default):
    path = os.path.join(str(tmp_path), "perception.yaml")
    with open(path, "w", encoding="utf-8") as f:
        f.write("default: %s\ndefaults: {}\npipelines: {}\n" % default)
    return path


def test_pipelines_follow_the_configs_default(tmp_path):
    bench = _bench()
    assert bench.pipeline_names(_config(tmp_path, "dr_spaam")) == ["dr_spaam", "geometric", "dr_spaam+track"]
    # a default that already tracks is measured once, modifiers kept
    assert bench.pipeline_names(_config(tmp_path, "dr_spaam+track+map")) == ["dr_spaam+track+map", "geometric"]
    assert bench.pipeline_names(_config(tmp_path, "geometric")) == ["geometric", "geometric+track"]
    assert bench.pipeline_names(package_path("config", "perception.yaml"))[1] == "geometric"


def test_verdict_and_table_name_the_slowest_scan_set_against_30_per_s():
    bench = _bench()
    rows = [{"pipeline": "p", "scans": "tiago626", "beams": 626, "cpu_ms": 10.0, "wall_ms": 20.0, "per_s": 100.0,
             "wall_per_s": 50.0},
            {"pipeline": "p", "scans": "real768", "beams": 768, "cpu_ms": 40.0, "wall_ms": 80.0, "per_s": 25.0,
             "wall_per_s": 12.5},
            {"pipeline": "q", "scans": "real768", "beams": 768, "cpu_ms": 1.0, "wall_ms": 2.0, "per_s": 1000.0,
             "wall_per_s": 500.0}]
    text = bench.verdict(rows, "p")
    assert "does NOT meet" in text and "slowest real768 (25.0 scans/s = 0.83x the goal" in text
    assert "meets the 30 scans/s goal" in bench.verdict(rows[:1], "p")
    lines = bench.table(rows).splitlines()
    assert lines[2] == "| `p` | tiago626 | 626 | 10.00 | 100.0 | 3.33 | yes | 20.00 | 50.0 |"
    assert lines[3] == "| `p` | real768 | 768 | 40.00 | 25.0 | 0.83 | **no** | 80.00 | 12.5 |"
    row = bench.goal_row(rows, "p")
    assert row["met"] is False and row["issue"] == 15
    assert row["value"].startswith("slowest real768: 25.0 scans/s = 0.83x the goal")
    assert bench.goal_row(rows[:1], "p")["met"] is True


def test_goal_file_follows_the_goals_table_schema(tmp_path):
    from social_active_perception.goals_table import load_goal_files

    bench = _bench()
    rows = [{"pipeline": "p", "scans": "tiago626", "beams": 626, "cpu_ms": 10.0, "wall_ms": 20.0, "per_s": 100.0,
             "wall_per_s": 50.0}]
    bench.write_goal(rows, "p", os.path.join(str(tmp_path), "pipeline_speed.json"))
    files = load_goal_files(str(tmp_path))
    assert [f["name"] for f in files] == ["pipeline_speed"] and files[0]["rows"][0]["met"] is True

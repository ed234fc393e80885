"""FaultLog: throttling per fault kind, with a count of what was suppressed (fake clock, no ROS)."""
from __future__ import annotations

import pytest

pytest.importorskip("rospy")

from social_active_perception.ros.throttle import FaultLog, fault_kind


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def make():
    clock, lines = Clock(), []
    return FaultLog(period=10.0, clock=clock, log=lambda level, text: lines.append((level, text)), prefix="/n: "), \
        clock, lines


def test_each_kind_has_its_own_window():
    faults, clock, lines = make()
    assert faults.warn("nan_origin", "map origin is NaN")
    assert faults.warn("bad_resolution", "resolution 0")  # another kind in the same window: printed
    assert not faults.warn("nan_origin", "map origin is NaN")
    assert lines == [("warn", "/n: map origin is NaN"), ("warn", "/n: resolution 0")]
    assert faults.suppressed("nan_origin") == 1 and faults.suppressed("bad_resolution") == 0


def test_the_first_line_after_the_window_counts_the_suppressed():
    faults, clock, lines = make()
    faults.error("too_many_beams", "scan has 100000 beams > max_beams 4096: skipped")
    for dt in (1.0, 2.0, 9.9):
        clock.t = 100.0 + dt
        assert not faults.error("too_many_beams", "scan has 100000 beams > max_beams 4096: skipped")
    clock.t = 110.0
    assert faults.error("too_many_beams", "scan has 99999 beams > max_beams 4096: skipped")
    assert lines[-1] == ("error", "/n: scan has 99999 beams > max_beams 4096: skipped "
                                  "(3 more 'too_many_beams' in the last 10 s)")
    assert faults.suppressed("too_many_beams") == 0
    clock.t = 125.0  # nothing suppressed since: no count
    faults.error("too_many_beams", "again")
    assert lines[-1] == ("error", "/n: again")


def test_per_call_period_and_bad_period():
    faults, clock, lines = make()
    faults.warn("blocked", "obstacle ahead", period=2.0)
    clock.t += 2.0
    assert faults.warn("blocked", "obstacle ahead", period=2.0)
    assert len(lines) == 2
    with pytest.raises(ValueError):
        FaultLog(period=0.0)


def test_fault_kind_ignores_numbers():
    assert fault_kind("scan has 100000 beams > max_beams 4096: skipped") == fault_kind(
        "scan has 7000 beams > max_beams 4096: skipped")
    assert fault_kind("wrong length: 5 ranges but 6 angles") != fault_kind("empty scan")
    assert fault_kind("value 1.5e-3 and nan") == "value # and #"
